# Texture files (src/texture, docs/texture-files.md).  test_texture: C cases
# (round trips, metadata, the OpenEXRCore work-arounds, atomicity, corrupt
# files, threads) plus iinfo / oiiotool agreement, skipped (exit 77) when
# openimageio-tools is absent.  oiio_texture: a C++ program that reads our
# files through OpenImageIO's ImageInput and TextureSystem, built only when
# libopenimageio-dev is found.
find_package(TIFF REQUIRED)

set(PB_TEXTURE_TEST_DIR ${CMAKE_CURRENT_BINARY_DIR}/test_textures)
file(MAKE_DIRECTORY ${PB_TEXTURE_TEST_DIR})

pb_add_test_program(test_texture test_texture.c)
target_link_libraries(test_texture PRIVATE TIFF::TIFF Threads::Threads)
target_compile_definitions(test_texture PRIVATE PB_TEXTURE_TEST_DIR="${PB_TEXTURE_TEST_DIR}")
pb_add_cases(test_texture ${CMAKE_CURRENT_SOURCE_DIR}/test_texture.c)
set_tests_properties(test_texture.oiio_iinfo_mip_levels test_texture.oiio_iinfo_subimages
                     PROPERTIES SKIP_RETURN_CODE 77)

# Tiles copied from an older file: byte-identical to the file encoded whole.
pb_add_test_program(test_texture_copy test_texture_copy.c)
target_compile_definitions(test_texture_copy PRIVATE PB_TEXTURE_TEST_DIR="${PB_TEXTURE_TEST_DIR}")
pb_add_cases(test_texture_copy ${CMAKE_CURRENT_SOURCE_DIR}/test_texture_copy.c)

# Tiles encoded apart: byte-identical to the file encoded whole.
pb_add_test_program(test_texture_encode test_texture_encode.c)
target_compile_definitions(test_texture_encode PRIVATE PB_TEXTURE_TEST_DIR="${PB_TEXTURE_TEST_DIR}")
pb_add_cases(test_texture_encode ${CMAKE_CURRENT_SOURCE_DIR}/test_texture_encode.c)

# The TIFF reader's handle pool is private to the library: the texture stage
# and its file helpers (core/*_io.c, core/atomic_file.c) are compiled into the test program (hidden visibility
# keeps the library's copies out of the way).
find_package(OpenEXR CONFIG REQUIRED)
find_package(cJSON CONFIG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBDEFLATE REQUIRED libdeflate)
file(GLOB PB_TEXTURE_STAGE_SOURCES ${PROJECT_SOURCE_DIR}/src/texture/*.c ${PROJECT_SOURCE_DIR}/src/core/*_io.c
     ${PROJECT_SOURCE_DIR}/src/core/struct_size.c ${PROJECT_SOURCE_DIR}/src/core/atomic_file.c
     ${PROJECT_SOURCE_DIR}/src/core/json.c ${PROJECT_SOURCE_DIR}/src/core/open_beneath.c)
pb_add_test_program(test_tiff_pool test_tiff_pool.c ${PB_TEXTURE_STAGE_SOURCES})
target_include_directories(test_tiff_pool PRIVATE ${CJSON_INCLUDE_DIRS})
target_link_libraries(test_tiff_pool PRIVATE TIFF::TIFF OpenEXR::OpenEXRCore ZLIB::ZLIB ${CJSON_LIBRARIES}
                      ${LIBDEFLATE_LINK_LIBRARIES})
target_compile_definitions(test_tiff_pool PRIVATE PB_TEXTURE_TEST_DIR="${PB_TEXTURE_TEST_DIR}")
pb_add_cases(test_tiff_pool ${CMAKE_CURRENT_SOURCE_DIR}/test_tiff_pool.c)

# The TIFF reader's deflate decoder against libtiff's (private, like the pool).
pb_add_test_program(test_tiff_inflate test_tiff_inflate.c ${PB_TEXTURE_STAGE_SOURCES})
target_include_directories(test_tiff_inflate PRIVATE ${CJSON_INCLUDE_DIRS})
target_link_libraries(test_tiff_inflate PRIVATE TIFF::TIFF OpenEXR::OpenEXRCore ZLIB::ZLIB
                      ${CJSON_LIBRARIES} ${LIBDEFLATE_LINK_LIBRARIES})
target_compile_definitions(test_tiff_inflate PRIVATE PB_TEXTURE_TEST_DIR="${PB_TEXTURE_TEST_DIR}")
pb_add_cases(test_tiff_inflate ${CMAKE_CURRENT_SOURCE_DIR}/test_tiff_inflate.c)

# The OpenImageIO reader test (C++).  Debian's libopenimageio-dev ships a
# CMake config, but it pulls in its dependencies' configs; the headers and
# the two libraries are all this program needs.
find_path(PB_OIIO_INCLUDE_DIR OpenImageIO/texture.h)
find_library(PB_OIIO_LIBRARY NAMES OpenImageIO)
find_library(PB_OIIO_UTIL_LIBRARY NAMES OpenImageIO_Util)
if(NOT PB_OIIO_INCLUDE_DIR OR NOT PB_OIIO_LIBRARY OR NOT PB_OIIO_UTIL_LIBRARY OR NOT CMAKE_CXX_COMPILER)
  message(STATUS "OpenImageIO (libopenimageio-dev) or a C++ compiler not found: oiio_texture is "
                 "not built")
  return()
endif()
add_executable(oiio_texture oiio_texture.cpp)
target_compile_options(oiio_texture PRIVATE ${PB_CXX_WARNINGS})
target_include_directories(oiio_texture SYSTEM PRIVATE ${PB_OIIO_INCLUDE_DIR})
target_link_libraries(oiio_texture PRIVATE paintbake::paintbake ${PB_OIIO_LIBRARY}
                      ${PB_OIIO_UTIL_LIBRARY})
set(PB_OIIO_TEST_DIR ${PB_TEXTURE_TEST_DIR}/oiio)
file(MAKE_DIRECTORY ${PB_OIIO_TEST_DIR})
add_test(NAME oiio_texture.mipmaps COMMAND oiio_texture mipmaps ${PB_OIIO_TEST_DIR})
add_test(NAME oiio_texture.tiny COMMAND oiio_texture tiny ${PB_OIIO_TEST_DIR})
add_test(NAME oiio_texture.subimages COMMAND oiio_texture subimages ${PB_OIIO_TEST_DIR})
if(PB_SANITIZE MATCHES "address")
  # OpenImageIO 2.4's TextureSystem::destroy deletes through a base type of
  # another size (its own bug, reported by ASan as new-delete-type-mismatch).
  set_tests_properties(oiio_texture.mipmaps oiio_texture.tiny oiio_texture.subimages PROPERTIES
                       ENVIRONMENT_MODIFICATION "ASAN_OPTIONS=string_append::new_delete_type_mismatch=0")
endif()
