# libpaintbake.  One folder per room of the pipeline (src/LAYERS: the rooms
# and what each may include); every .c file in a room folder is part of
# the library, so adding a file to a room needs no edit here.
file(GLOB PB_LIBRARY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*.c)
add_library(paintbake ${PB_LIBRARY_SOURCES})
add_library(paintbake::paintbake ALIAS paintbake)
target_include_directories(paintbake
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(paintbake PRIVATE ${PB_WARNINGS})
# Calls between the library's own exported functions (pb_sampler_point ->
# pb_sampler_ptex, ...) may then be inlined instead of going through the
# PLT; replacing a libpaintbake function by interposition is not supported.
include(CheckCCompilerFlag)
check_c_compiler_flag(-fno-semantic-interposition PB_HAVE_NO_SEMANTIC_INTERPOSITION)
if(PB_HAVE_NO_SEMANTIC_INTERPOSITION)
  target_compile_options(paintbake PRIVATE -fno-semantic-interposition)
endif()
target_compile_definitions(paintbake PRIVATE PB_BUILDING_LIBRARY PB_VERSION_STRING="${PROJECT_VERSION}")
set_target_properties(paintbake PROPERTIES C_VISIBILITY_PRESET hidden VERSION ${PROJECT_VERSION}
                      SOVERSION ${PROJECT_VERSION_MAJOR})

# The external libraries: libpng, libtiff, OpenEXRCore (C API only), cJSON, pthreads.
find_package(PNG REQUIRED)
find_package(TIFF REQUIRED)
find_package(OpenEXR CONFIG REQUIRED)
find_package(cJSON CONFIG REQUIRED)
find_package(ZLIB REQUIRED) # crc32 of the texture tiles (libpng and libtiff need it anyway)
# libdeflate: TIFF tiles are inflated with it (src/texture/texture_tiff_inflate.c).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBDEFLATE REQUIRED libdeflate)
target_link_libraries(paintbake PRIVATE Threads::Threads m PNG::PNG TIFF::TIFF OpenEXR::OpenEXRCore
                      ZLIB::ZLIB ${CJSON_LIBRARIES} ${LIBDEFLATE_LINK_LIBRARIES})
target_include_directories(paintbake PRIVATE ${CJSON_INCLUDE_DIRS})
target_include_directories(paintbake SYSTEM PRIVATE ${LIBDEFLATE_INCLUDE_DIRS})
