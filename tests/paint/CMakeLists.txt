# Live projection paint: the shading interface, occlusion,
# feathering, compositing, and the
# `paintbake eval` / `paintbake views` commands.
pb_add_test_program(paint_live test_live.c)
pb_add_cases(paint_live ${CMAKE_CURRENT_SOURCE_DIR}/test_live.c)

pb_add_test_program(paint_cli test_eval_cli.c)
target_compile_definitions(paint_cli PRIVATE PB_CLI_PATH="$<TARGET_FILE:paintbake_cli>")
add_dependencies(paint_cli paintbake_cli)
pb_add_cases(paint_cli ${CMAKE_CURRENT_SOURCE_DIR}/test_eval_cli.c)

pb_add_test_program(paint_occlusion_multi test_occlusion_multi.c)
pb_add_cases(paint_occlusion_multi ${CMAKE_CURRENT_SOURCE_DIR}/test_occlusion_multi.c)

pb_add_test_program(paint_info_cli test_info_cli.c)
target_compile_definitions(paint_info_cli PRIVATE PB_CLI_PATH="$<TARGET_FILE:paintbake_cli>")
add_dependencies(paint_info_cli paintbake_cli)
pb_add_cases(paint_info_cli ${CMAKE_CURRENT_SOURCE_DIR}/test_info_cli.c)

pb_add_test_program(paint_view_reach test_view_reach.c)
target_compile_definitions(paint_view_reach PRIVATE PB_CLI_PATH="$<TARGET_FILE:paintbake_cli>")
add_dependencies(paint_view_reach paintbake_cli)
pb_add_cases(paint_view_reach ${CMAKE_CURRENT_SOURCE_DIR}/test_view_reach.c)

pb_add_test_program(paint_views_cli test_views_cli.c)
target_compile_definitions(paint_views_cli PRIVATE PB_CLI_PATH="$<TARGET_FILE:paintbake_cli>")
add_dependencies(paint_views_cli paintbake_cli)
pb_add_cases(paint_views_cli ${CMAKE_CURRENT_SOURCE_DIR}/test_views_cli.c)
