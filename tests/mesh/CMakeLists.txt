# Control meshes: pb_mesh_create validation, the OBJ reader, the topology comparison.
pb_add_test_program(mesh_create test_mesh_create.c)
pb_add_cases(mesh_create ${CMAKE_CURRENT_SOURCE_DIR}/test_mesh_create.c)

pb_add_test_program(mesh_obj test_mesh_obj.c)
pb_add_cases(mesh_obj ${CMAKE_CURRENT_SOURCE_DIR}/test_mesh_obj.c)

pb_add_test_program(mesh_topology test_mesh_topology.c)
pb_add_cases(mesh_topology ${CMAKE_CURRENT_SOURCE_DIR}/test_mesh_topology.c)
