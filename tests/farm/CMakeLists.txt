# Farm bakes (docs/farm.md): shards and their merge against a one-machine
# bake, byte for byte, on one machine (merge.sh), the checks a merge makes
# on its shards, `paintbake farm`'s scripts (farm_cli.sh), and a real
# one-node Slurm cluster (slurm.sh, scripts/slurm-local.sh), skipped when
# slurm-wlm and munge are not installed (scripts/install-deps.sh test).
set(PB_FARM_SCENE ${CMAKE_CURRENT_BINARY_DIR}/scene)

# One scene for every case: the demo's character, its paint and scene.json.
add_test(NAME farm.make_scene
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/make_scene.sh $<TARGET_FILE:paintbake_cli>
                 ${PB_FARM_SCENE})
set_tests_properties(farm.make_scene PROPERTIES FIXTURES_SETUP farm_scene)

set(PB_FARM_MERGE_CASES
  atlas_tiff_half perquad_tiff exr_atlas_centers exr_vertices vertices_uint8 float_no_compression
  shards_1_and_7 shard_idempotent missing_shard mismatched_shards
  incomplete_shard scene_changed)
foreach(case ${PB_FARM_MERGE_CASES})
  add_test(NAME farm.merge_${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/merge.sh $<TARGET_FILE:paintbake_cli>
                   ${PB_FARM_SCENE} ${case})
  set_tests_properties(farm.merge_${case} PROPERTIES FIXTURES_REQUIRED farm_scene)
endforeach()

set(PB_FARM_CLI_CASES dry_run scripts_without_slurm usage_errors)
foreach(case ${PB_FARM_CLI_CASES})
  add_test(NAME farm.cli_${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/farm_cli.sh $<TARGET_FILE:paintbake_cli>
                   ${PB_FARM_SCENE} ${case})
  set_tests_properties(farm.cli_${case} PROPERTIES FIXTURES_REQUIRED farm_scene)
endforeach()

# A real cluster: exit 77 (skipped) without Slurm's packages; one cluster at
# a time (each uses both cores).
set(PB_FARM_SLURM_CASES bake cancel_retry)
foreach(case ${PB_FARM_SLURM_CASES})
  add_test(NAME farm.slurm_${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm.sh $<TARGET_FILE:paintbake_cli>
                   ${PB_FARM_SCENE} ${case} ${PROJECT_SOURCE_DIR}/scripts/slurm-local.sh)
  set_tests_properties(farm.slurm_${case} PROPERTIES FIXTURES_REQUIRED farm_scene
                       SKIP_RETURN_CODE 77 RESOURCE_LOCK slurm_cluster TIMEOUT 600)
endforeach()

# The cost-balanced split of the quads: the library's private shard_split.c
# compiled in (its functions are not exported).
pb_add_test_program(farm_split test_split.c ${PROJECT_SOURCE_DIR}/src/bake/shard_split.c)
pb_add_cases(farm_split ${CMAKE_CURRENT_SOURCE_DIR}/test_split.c)
