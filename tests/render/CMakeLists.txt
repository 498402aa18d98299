# The preview renderer: `pb_render_run` against the paint image,
# ray-cast coverage and the analytic head light; baked against live; thread
# count independence; rates; poses (Pref); back faces and the near plane;
# and `paintbake render` end to end (PNG/EXR files read back with the
# library and OpenImageIO's iinfo, usage and input errors).
pb_add_test_program(render_core test_render.c)
pb_add_cases(render_core ${CMAKE_CURRENT_SOURCE_DIR}/test_render.c)

find_program(PB_RENDER_IINFO iinfo)
if(NOT PB_RENDER_IINFO)
  set(PB_RENDER_IINFO "")
endif()
pb_add_test_program(render_cli test_render_cli.c)
target_compile_definitions(render_cli PRIVATE PB_CLI_PATH="$<TARGET_FILE:paintbake_cli>"
                           PB_IINFO="${PB_RENDER_IINFO}")
add_dependencies(render_cli paintbake_cli)
pb_add_cases(render_cli ${CMAKE_CURRENT_SOURCE_DIR}/test_render_cli.c)

# --view without --pose: found in the one pose that has it, or the poses listed.
pb_add_test_program(render_view_lookup test_render_view_lookup.c)
target_compile_definitions(render_view_lookup PRIVATE PB_CLI_PATH="$<TARGET_FILE:paintbake_cli>")
add_dependencies(render_view_lookup paintbake_cli)
pb_add_cases(render_view_lookup ${CMAKE_CURRENT_SOURCE_DIR}/test_render_view_lookup.c)
# --coverage: unpainted surface in magenta, live, baked and by the command.
pb_add_test_program(render_coverage test_render_coverage.c)
target_compile_definitions(render_coverage PRIVATE PB_CLI_PATH="$<TARGET_FILE:paintbake_cli>")
add_dependencies(render_coverage paintbake_cli)
pb_add_cases(render_coverage ${CMAKE_CURRENT_SOURCE_DIR}/test_render_coverage.c)
