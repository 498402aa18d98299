cmake_minimum_required(VERSION 3.20)
project(paintbake VERSION 0.1.0 LANGUAGES C)

# The library and CLI are C11.  C++ is used only by the test and bench helpers
# that run OpenSubdiv / OpenImageIO as references.  It is enabled here, once,
# when a compiler exists: a language enabled in a subfolder keeps its rules in
# that folder's scope and breaks the others at generation time.  Folders that
# need C++ test CMAKE_CXX_COMPILER and skip their reference parts without it.
include(CheckLanguage)
check_language(CXX)
if(CMAKE_CXX_COMPILER)
  enable_language(CXX)
  set(CMAKE_CXX_STANDARD 17)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  set(CMAKE_CXX_EXTENSIONS OFF)
endif()
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)

option(BUILD_SHARED_LIBS "Build libpaintbake as a shared library" ON)
option(PB_WERROR "Treat warnings as errors" OFF)
option(PB_BUILD_TESTS "Build the test suite" ON)
option(PB_BUILD_BENCH "Build the benchmarks" ON)
set(PB_SANITIZE "" CACHE STRING "Sanitizers to build with: address,undefined or thread")
option(PB_FUZZ "Build the libFuzzer targets in fuzz/ (clang only; instruments everything)" OFF)

include(GNUInstallDirs)

set(PB_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wstrict-prototypes -Wmissing-prototypes -Wvla)
set(PB_CXX_WARNINGS -Wall -Wextra -Wpedantic -Wshadow)
if(PB_WERROR)
  list(APPEND PB_WARNINGS -Werror)
  list(APPEND PB_CXX_WARNINGS -Werror)
endif()
if(PB_FUZZ AND PB_SANITIZE)
  message(FATAL_ERROR "PB_FUZZ=ON brings its own sanitizers (address,undefined): leave PB_SANITIZE empty")
endif()
if(PB_SANITIZE)
  add_compile_options(-fsanitize=${PB_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${PB_SANITIZE})
endif()
if(PB_FUZZ)
  # Coverage instrumentation for libFuzzer everywhere; the fuzz targets add
  # -fsanitize=fuzzer (libFuzzer's main) at link time (fuzz/CMakeLists.txt).
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Threads REQUIRED)
# PB_PTEX_PREFIX: the optional Ptex reference (tests/export, bench/sampler).
include(cmake/PbPtex.cmake)

add_subdirectory(src)
add_subdirectory(tools/paintbake)
add_subdirectory(python)

if(PB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
# The fuzz targets: libFuzzer programs with PB_FUZZ, else corpus-replay tests.
if(PB_FUZZ OR PB_BUILD_TESTS)
  add_subdirectory(fuzz)
endif()
if(PB_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# Installation: library, headers, pkg-config file and CMake package config.
include(CMakePackageConfigHelpers)
install(DIRECTORY include/paintbake DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS paintbake EXPORT paintbakeTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS paintbake_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(EXPORT paintbakeTargets NAMESPACE paintbake:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/paintbake)
configure_package_config_file(cmake/paintbakeConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/paintbakeConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/paintbake)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/paintbakeConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/paintbakeConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/paintbakeConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/paintbake)
configure_file(cmake/paintbake.pc.in ${CMAKE_CURRENT_BINARY_DIR}/paintbake.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/paintbake.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
