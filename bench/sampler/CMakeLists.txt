# bench_sampler: one baked point lookup (pb_sampler_point) against the floor
# (the same texels in plain arrays, the same arithmetic inline) and against
# OpenImageIO's TextureSystem on the same atlas file, and Ptex on the same
# texels (built, never run as a test; see BENCHMARKS.md, "Sampler").
#
# The OpenImageIO side (oiio_lookup.cpp) is C++.  It is compiled by a custom
# command into an object file, so C++ need not be enabled as a CMake
# language in this folder (bench/dice/CMakeLists.txt explains what that
# costs); without libopenimageio-dev or a C++ compiler, oiio_none.c stands
# in and the program prints ours and the floor only.
find_package(cJSON CONFIG REQUIRED)
add_executable(bench_sampler bench_sampler.c)
target_compile_options(bench_sampler PRIVATE $<$<COMPILE_LANGUAGE:C>:${PB_WARNINGS}>
                       $<$<COMPILE_LANGUAGE:CXX>:${PB_CXX_WARNINGS}>)
target_include_directories(bench_sampler PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CJSON_INCLUDE_DIRS})
target_link_libraries(bench_sampler PRIVATE pb_bench_common paintbake::paintbake ${CJSON_LIBRARIES}
                      Threads::Threads m)

option(PB_BENCH_WITH_OIIO "Compare bench_sampler with OpenImageIO when it is installed" ON)
find_program(PB_BENCH_CXX NAMES c++ g++ clang++)
find_path(PB_OIIO_INCLUDE_DIR OpenImageIO/texture.h)
find_library(PB_OIIO_LIBRARY NAMES OpenImageIO)
find_library(PB_OIIO_UTIL_LIBRARY NAMES OpenImageIO_Util)
if(PB_BENCH_WITH_OIIO AND PB_BENCH_CXX AND PB_OIIO_INCLUDE_DIR AND PB_OIIO_LIBRARY
   AND PB_OIIO_UTIL_LIBRARY)
  set(pb_oiio_obj ${CMAKE_CURRENT_BINARY_DIR}/oiio_lookup.o)
  set(pb_oiio_flags -std=c++17 -O2 -fPIC -Wall -Wextra -Wpedantic -Wshadow)
  if(PB_WERROR)
    list(APPEND pb_oiio_flags -Werror)
  endif()
  add_custom_command(OUTPUT ${pb_oiio_obj}
    COMMAND ${PB_BENCH_CXX} ${pb_oiio_flags} -I${CMAKE_CURRENT_SOURCE_DIR}
            -I${PB_OIIO_INCLUDE_DIR} -c ${CMAKE_CURRENT_SOURCE_DIR}/oiio_lookup.cpp
            -o ${pb_oiio_obj}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/oiio_lookup.cpp ${CMAKE_CURRENT_SOURCE_DIR}/oiio_lookup.h
    COMMENT "Building bench_sampler's OpenImageIO side")
  set_source_files_properties(${pb_oiio_obj} PROPERTIES EXTERNAL_OBJECT TRUE GENERATED TRUE)
  target_sources(bench_sampler PRIVATE ${pb_oiio_obj})
  target_link_libraries(bench_sampler PRIVATE ${PB_OIIO_LIBRARY} ${PB_OIIO_UTIL_LIBRARY} stdc++)
  message(STATUS "bench_sampler: comparing with OpenImageIO (${PB_OIIO_LIBRARY})")
else()
  target_sources(bench_sampler PRIVATE oiio_none.c)
  message(STATUS "bench_sampler: OpenImageIO or a C++ compiler not found, ours and the floor only")
endif()

# The Ptex side (ptex_lookup.cpp, a plain C++ source: the top folder enables
# C++ when a compiler exists) where PB_PTEX_PREFIX names a Ptex install
# (cmake/PbPtex.cmake); ptex_none.c otherwise, and the program says Ptex is
# not configured.  The exported .ptx comes from the library's own writer
# (pb_export_ptex).
if(NOT PB_PTEX_WHY)
  find_package(ZLIB REQUIRED)
  target_sources(bench_sampler PRIVATE ptex_lookup.cpp)
  target_include_directories(bench_sampler SYSTEM PRIVATE ${PB_PTEX_INCLUDE_DIR})
  target_link_libraries(bench_sampler PRIVATE ${PB_PTEX_LIBRARY} ZLIB::ZLIB)
  message(STATUS "bench_sampler: comparing with Ptex (${PB_PTEX_LIBRARY})")
else()
  target_sources(bench_sampler PRIVATE ptex_none.c)
  message(STATUS "bench_sampler: no Ptex column: ${PB_PTEX_WHY}")
endif()

# bench_open: pb_sampler_open of synthetic per-quad bakes of 10k to 1M quads
# (linear in the bake; built, never run as a test).
add_executable(bench_open bench_open.c)
target_compile_options(bench_open PRIVATE ${PB_WARNINGS})
target_link_libraries(bench_open PRIVATE paintbake::paintbake)
