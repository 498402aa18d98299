# CLI tests: bash scripts (see lib.sh) run against the built `paintbake`.
# One ctest per script, named cli.<script>.
set(PB_CLI_TEST_SCRIPTS
  help usage_errors input_errors map dice_counts settings_header holes
  reference_values threads output_file demo status watch)
foreach(case ${PB_CLI_TEST_SCRIPTS})
  add_test(NAME cli.${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/${case}.sh $<TARGET_FILE:paintbake_cli>
                   ${PB_TEST_MESHES})
endforeach()
# The demo test bounds a timing ratio, which sanitizers distort: it skips that
# bound when PB_SANITIZE is set.
set_tests_properties(cli.demo PROPERTIES ENVIRONMENT "PB_SANITIZE=${PB_SANITIZE}")

# The helpers the subcommands share (tools/paintbake/cli_*.c), tested directly.
set(PB_CLI_HELPERS ${PROJECT_SOURCE_DIR}/tools/paintbake)
pb_add_test_program(cli_util test_cli_util.c ${PB_CLI_HELPERS}/cli_args.c ${PB_CLI_HELPERS}/cli_library.c
                    ${PB_CLI_HELPERS}/cli_text.c ${PB_CLI_HELPERS}/cli_ordered_writer.c)
target_include_directories(cli_util PRIVATE ${PROJECT_SOURCE_DIR}/tools/paintbake)
pb_add_cases(cli_util ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_util.c)
