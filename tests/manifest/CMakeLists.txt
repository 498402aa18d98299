# The manifest reader's two readings, row by row and as one tree, against
# each other: the same tables from the same text, whatever its layout, and
# the same error (file, line, JSON path, message) from every damaged text.
# The reader is private to the library: its sources are compiled into the
# test program (the library's copies are hidden).
find_package(cJSON CONFIG REQUIRED)

pb_add_test_program(manifest_rows test_manifest_rows.c
                    ${PROJECT_SOURCE_DIR}/src/manifest/manifest.c
                    ${PROJECT_SOURCE_DIR}/src/manifest/manifest_read.c
                    ${PROJECT_SOURCE_DIR}/src/manifest/manifest_rows.c
                    ${PROJECT_SOURCE_DIR}/src/manifest/manifest_validate.c
                    ${PROJECT_SOURCE_DIR}/src/manifest/manifest_coverage.c
                    ${PROJECT_SOURCE_DIR}/src/core/json.c)
target_include_directories(manifest_rows PRIVATE ${CJSON_INCLUDE_DIRS})
target_link_libraries(manifest_rows PRIVATE ${CJSON_LIBRARIES})
target_compile_definitions(manifest_rows PRIVATE PB_MANIFEST_CORPUS="${PROJECT_SOURCE_DIR}/fuzz/corpus/fuzz_manifest")
pb_add_cases(manifest_rows ${CMAKE_CURRENT_SOURCE_DIR}/test_manifest_rows.c)
