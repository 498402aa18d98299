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
