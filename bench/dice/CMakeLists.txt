# bench_dice: dicing throughput, side by side with OpenSubdiv when libosd-dev
# is present (built, never run as a test; see BENCHMARKS.md).
#
# The harness is C; the OpenSubdiv side (osd_reference.cpp) is C++17.
# - Debian's OpenSubdivConfig.cmake references static libraries the package
#   does not ship, so find_package(OpenSubdiv) fails there: the header and
#   libosdCPU are looked up directly.
# - C++ cannot be enabled from this directory alone: libpaintbake links
#   OpenEXR, whose imported targets carry cxx_std_11, and CMake then fails to
#   generate src/ ("No known features for CXX compiler").  If C++ is usable
#   here (enabled at the top level, or by tests/osd, which publishes its
#   variables), osd_reference.cpp is compiled here; otherwise it is built as
#   its own small project (osd/) through ExternalProject.
add_executable(bench_dice bench_dice.c)
target_compile_options(bench_dice PRIVATE "$<$<COMPILE_LANGUAGE:C>:${PB_WARNINGS}>")
target_link_libraries(bench_dice PRIVATE paintbake::paintbake Threads::Threads m)

option(PB_BENCH_WITH_OSD "Compare bench_dice with OpenSubdiv when it is installed" ON)
if(NOT PB_BENCH_WITH_OSD)
  message(STATUS "bench_dice: OpenSubdiv comparison disabled (PB_BENCH_WITH_OSD=OFF), ours only")
  return()
endif()
find_path(PB_OSD_INCLUDE_DIR opensubdiv/far/topologyRefiner.h)
find_library(PB_OSD_CPU_LIBRARY osdCPU)
include(CheckLanguage)
check_language(CXX)
get_property(pb_bench_languages GLOBAL PROPERTY ENABLED_LANGUAGES)

if(NOT PB_OSD_INCLUDE_DIR OR NOT PB_OSD_CPU_LIBRARY OR NOT CMAKE_CXX_COMPILER)
  message(STATUS "bench_dice: OpenSubdiv or a C++ compiler not found, ours only")
  return()
endif()

target_compile_definitions(bench_dice PRIVATE PB_BENCH_HAVE_OSD)
# C++ counts as usable here only if its compile rule is visible in this scope:
# tests/osd enables C++ in its own folder and publishes the language variables
# in the cache; without them a C++ source here would have no rule.
if("CXX" IN_LIST pb_bench_languages AND DEFINED CMAKE_CXX_COMPILE_OBJECT)
  target_sources(bench_dice PRIVATE osd_reference.cpp)
  target_compile_options(bench_dice PRIVATE
    "$<$<COMPILE_LANGUAGE:CXX>:-Wall;-Wextra;-Wpedantic;-Wshadow$<$<BOOL:${PB_WERROR}>:;-Werror>>")
  target_include_directories(bench_dice SYSTEM PRIVATE ${PB_OSD_INCLUDE_DIR})
  set_target_properties(bench_dice PROPERTIES LINKER_LANGUAGE CXX CXX_STANDARD 17
                        CXX_STANDARD_REQUIRED ON CXX_EXTENSIONS OFF)
  target_link_libraries(bench_dice PRIVATE ${PB_OSD_CPU_LIBRARY})
  message(STATUS "bench_dice: comparing with OpenSubdiv (${PB_OSD_CPU_LIBRARY})")
else()
  include(ExternalProject)
  set(pb_osd_dir ${CMAKE_CURRENT_BINARY_DIR}/osd_reference)
  set(pb_osd_lib ${pb_osd_dir}/${CMAKE_STATIC_LIBRARY_PREFIX}osd_reference${CMAKE_STATIC_LIBRARY_SUFFIX})
  ExternalProject_Add(bench_dice_osd
    SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/osd
    BINARY_DIR ${pb_osd_dir}
    CMAKE_ARGS -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER}
               -DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE}
               -DPB_INCLUDE_DIR=${PROJECT_SOURCE_DIR}/include
               -DPB_OSD_INCLUDE_DIR=${PB_OSD_INCLUDE_DIR}
               -DPB_WERROR=${PB_WERROR}
    INSTALL_COMMAND ""
    BUILD_ALWAYS ON
    BUILD_BYPRODUCTS ${pb_osd_lib})
  add_dependencies(bench_dice bench_dice_osd)
  target_link_libraries(bench_dice PRIVATE ${pb_osd_lib} ${PB_OSD_CPU_LIBRARY} stdc++)
  message(STATUS "bench_dice: comparing with OpenSubdiv (${PB_OSD_CPU_LIBRARY}, C++ side built "
                 "as an external project)")
endif()
