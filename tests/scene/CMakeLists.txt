# Scene files and cameras: the JSON reader's values, defaults and errors;
# camera projections against hand-computed pixels.
pb_add_test_program(scene_camera test_camera.c)
pb_add_cases(scene_camera ${CMAKE_CURRENT_SOURCE_DIR}/test_camera.c)

pb_add_test_program(scene_read test_scene.c ${CMAKE_CURRENT_SOURCE_DIR}/../errors/hostile.c)
pb_add_cases(scene_read ${CMAKE_CURRENT_SOURCE_DIR}/test_scene.c)
target_compile_definitions(scene_read PRIVATE PB_DOCS_DIR="${PROJECT_SOURCE_DIR}/docs")

pb_add_test_program(scene_camera_lens test_camera_lens.c)
pb_add_cases(scene_camera_lens ${CMAKE_CURRENT_SOURCE_DIR}/test_camera_lens.c)

pb_add_test_program(scene_cameras test_scene_cameras.c)
pb_add_cases(scene_cameras ${CMAKE_CURRENT_SOURCE_DIR}/test_scene_cameras.c)
