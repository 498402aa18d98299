# `paintbake bench shade` : the command runs on a tiny
# scene, prints its '#' lines and the one summary line in the documented
# format with positive numbers, agrees with the live shader to the file's
# precision, cleans up its temporary bake, and rejects bad usage.  No
# timing is asserted (timing never goes in tests).
find_package(cJSON CONFIG REQUIRED)

pb_add_test_program(bench_cli test_bench_cli.c)
target_include_directories(bench_cli PRIVATE ${CJSON_INCLUDE_DIRS})
target_link_libraries(bench_cli PRIVATE ${CJSON_LIBRARIES})
target_compile_definitions(bench_cli PRIVATE PB_CLI_PATH="$<TARGET_FILE:paintbake_cli>")
add_dependencies(bench_cli paintbake_cli)
pb_add_cases(bench_cli ${CMAKE_CURRENT_SOURCE_DIR}/test_bench_cli.c)
