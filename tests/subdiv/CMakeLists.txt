# Subdivision cost at hubs (test_subdiv_hubs.c says why the timeouts are what they are).
pb_add_test_program(test_subdiv_hubs test_subdiv_hubs.c)
add_test(NAME hardening.ngon_10000_linear COMMAND test_subdiv_hubs ngon_10000_linear)
set_tests_properties(hardening.ngon_10000_linear PROPERTIES TIMEOUT 30)
add_test(NAME hardening.valence_3000_linear COMMAND test_subdiv_hubs valence_3000_linear)
set_tests_properties(hardening.valence_3000_linear PROPERTIES TIMEOUT 6)
add_test(NAME hardening.cylinder_10000_gon_caps_linear
         COMMAND test_subdiv_hubs cylinder_10000_gon_caps_linear)
set_tests_properties(hardening.cylinder_10000_gon_caps_linear PROPERTIES TIMEOUT 25)
add_test(NAME hardening.chaikin_fan_3000_linear COMMAND test_subdiv_hubs chaikin_fan_3000_linear)
set_tests_properties(hardening.chaikin_fan_3000_linear PROPERTIES TIMEOUT 10)
add_test(NAME hardening.vertices_on_10000_valence_hub_linear
         COMMAND test_subdiv_hubs vertices_on_10000_valence_hub_linear)
set_tests_properties(hardening.vertices_on_10000_valence_hub_linear PROPERTIES TIMEOUT 20)
# The hub's levels shared by workspaces, threads among them: the same bits
# as one workspace alone.
add_test(NAME subdiv_hubs.shared_vertex_hub_same_bits
         COMMAND test_subdiv_hubs shared_vertex_hub_same_bits)
add_test(NAME subdiv_hubs.shared_ngon_hub_same_bits COMMAND test_subdiv_hubs shared_ngon_hub_same_bits)
add_test(NAME subdiv_hubs.shared_chaikin_hub_same_bits
         COMMAND test_subdiv_hubs shared_chaikin_hub_same_bits)
# Resident memory is the allocator's under a sanitizer.
if(NOT PB_SANITIZE)
  add_test(NAME hardening.big_gon_rate_8_memory COMMAND test_subdiv_hubs big_gon_rate_8_memory)
  set_tests_properties(hardening.big_gon_rate_8_memory PROPERTIES TIMEOUT 60)
endif()

# Limit masks at hubs (a vertex of 300 faces: smooth, creased or a corner; a
# 300-gon's face point) against
# OpenSubdiv, every ptex face having a grid vertex on the hub (tests/osd).
if(TARGET osd_compare)
  foreach(mesh hub_fan_300 hub_ngon_300 hub_crease_300 hub_corner_300)
    foreach(rate 1 2 3)
      add_test(NAME osd.${mesh}.${rate}.vertices
               COMMAND osd_compare ${CMAKE_CURRENT_SOURCE_DIR}/${mesh}.obj --rate ${rate} --vertices)
      # OpenSubdiv's reference for one of these peaks at 7-8 GB (the corner
      # and crease hubs): one at a time, so that ctest -j cannot run out.
      set_tests_properties(osd.${mesh}.${rate}.vertices PROPERTIES RESOURCE_LOCK osd_hub_300_memory)
    endforeach()
  endforeach()
endif()

# The adaptive evaluation, through kept and transient trees: the same bits
# as a plain evaluation (test_dice_cache.c), which calls the library's
# refinement, patches and limit masks, compiled in as they are not exported.
set(pb_subdiv_src ${PROJECT_SOURCE_DIR}/src/subdiv)
pb_add_test_program(subdiv_cache test_dice_cache.c ${pb_subdiv_src}/arena.c ${pb_subdiv_src}/dart.c
                    ${pb_subdiv_src}/level.c ${pb_subdiv_src}/limit.c ${pb_subdiv_src}/patch.c
                    ${pb_subdiv_src}/refine.c)
pb_add_cases(subdiv_cache ${CMAKE_CURRENT_SOURCE_DIR}/test_dice_cache.c)
