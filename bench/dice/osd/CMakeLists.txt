# The OpenSubdiv side of bench_dice as a static library, built as its own
# project when the parent build has not enabled C++ (see ../CMakeLists.txt).
cmake_minimum_required(VERSION 3.20)
project(bench_dice_osd LANGUAGES CXX)
add_library(osd_reference STATIC ${CMAKE_CURRENT_SOURCE_DIR}/../osd_reference.cpp)
set_target_properties(osd_reference PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON
                      CXX_EXTENSIONS OFF POSITION_INDEPENDENT_CODE ON)
target_include_directories(osd_reference PRIVATE ${PB_INCLUDE_DIR})
target_include_directories(osd_reference SYSTEM PRIVATE ${PB_OSD_INCLUDE_DIR})
target_compile_options(osd_reference PRIVATE -Wall -Wextra -Wpedantic -Wshadow)
if(PB_WERROR)
  target_compile_options(osd_reference PRIVATE -Werror)
endif()
