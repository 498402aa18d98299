# Paint images and mip pyramids.  The tests write their own images into the
# build tree (test_images/), some directly with libpng/libtiff as an
# independent writer, and check files we write with OpenImageIO's oiiotool
# when it is installed (those cases exit 77 = skipped when it is absent).
find_package(PNG REQUIRED)
find_package(TIFF REQUIRED)

set(PB_IMAGE_TEST_DIR ${CMAKE_CURRENT_BINARY_DIR}/test_images)
file(MAKE_DIRECTORY ${PB_IMAGE_TEST_DIR})

pb_add_test_program(test_image test_image.c)
target_link_libraries(test_image PRIVATE PNG::PNG TIFF::TIFF)
target_compile_definitions(test_image PRIVATE PB_IMAGE_TEST_DIR="${PB_IMAGE_TEST_DIR}")
pb_add_cases(test_image ${CMAKE_CURRENT_SOURCE_DIR}/test_image.c)

pb_add_test_program(test_mip test_mip.c)
target_link_libraries(test_mip PRIVATE Threads::Threads)
pb_add_cases(test_mip ${CMAKE_CURRENT_SOURCE_DIR}/test_mip.c)

# Cases that need oiiotool exit 77 when it is missing.
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/test_image.c pb_image_cases REGEX "^PB_TEST\\(")
foreach(line ${pb_image_cases})
  string(REGEX REPLACE "^PB_TEST\\(([A-Za-z0-9_]+)\\).*" "\\1" case ${line})
  set_tests_properties(test_image.${case} PROPERTIES SKIP_RETURN_CODE 77)
endforeach()

# hardening.exr_read_error_*: an OpenEXR read failing with EIO is PB_ERR_IO
# with the system's reason (the program replaces pread; test_read_errors.c).
pb_add_test_program(hardening test_read_errors.c)
pb_add_cases(hardening ${CMAKE_CURRENT_SOURCE_DIR}/test_read_errors.c)
