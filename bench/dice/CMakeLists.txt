# bench_dice: dicing throughput, side by side with OpenSubdiv when libosd-dev
# is present (built, never run as a test; see BENCHMARKS.md).
#
# The harness is C; the OpenSubdiv side (osd_reference.cpp) is C++17, built
# when the top level found a C++ compiler.  Debian's OpenSubdivConfig.cmake
# references static libraries the package does not ship, so
# find_package(OpenSubdiv) fails there: the header and libosdCPU are looked
# up directly.
add_executable(bench_dice bench_dice.c)
target_compile_options(bench_dice PRIVATE "$<$<COMPILE_LANGUAGE:C>:${PB_WARNINGS}>")
target_link_libraries(bench_dice PRIVATE pb_bench_common paintbake::paintbake Threads::Threads m)

option(PB_BENCH_WITH_OSD "Compare bench_dice with OpenSubdiv when it is installed" ON)
if(NOT PB_BENCH_WITH_OSD)
  message(STATUS "bench_dice: OpenSubdiv comparison disabled (PB_BENCH_WITH_OSD=OFF), ours only")
  return()
endif()
find_path(PB_OSD_INCLUDE_DIR opensubdiv/far/topologyRefiner.h)
find_library(PB_OSD_CPU_LIBRARY osdCPU)
if(NOT PB_OSD_INCLUDE_DIR OR NOT PB_OSD_CPU_LIBRARY OR NOT CMAKE_CXX_COMPILER)
  message(STATUS "bench_dice: OpenSubdiv or a C++ compiler not found, ours only")
  return()
endif()

target_compile_definitions(bench_dice PRIVATE PB_BENCH_HAVE_OSD)
target_sources(bench_dice PRIVATE osd_reference.cpp)
target_compile_options(bench_dice PRIVATE "$<$<COMPILE_LANGUAGE:CXX>:${PB_CXX_WARNINGS}>")
target_include_directories(bench_dice SYSTEM PRIVATE ${PB_OSD_INCLUDE_DIR})
set_target_properties(bench_dice PROPERTIES LINKER_LANGUAGE CXX)
target_link_libraries(bench_dice PRIVATE ${PB_OSD_CPU_LIBRARY})
message(STATUS "bench_dice: comparing with OpenSubdiv (${PB_OSD_CPU_LIBRARY})")
