# Checks of the repository itself, not of the library: it stands alone
# (repo.standalone, and repo.standalone_selftest for the check's own rules)
# and the include graph of src/ follows the room table of src/LAYERS
# (repo.layers; scripts/check-layers.sh).  The standalone checks need a git
# checkout and report themselves skipped (exit 77) in a tarball.
add_test(NAME repo.standalone COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/standalone.sh ${PROJECT_SOURCE_DIR})
add_test(NAME repo.standalone_selftest COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/standalone_selftest.sh)
set_tests_properties(repo.standalone repo.standalone_selftest PROPERTIES SKIP_RETURN_CODE 77)
# The known violations listed in scripts/layers-pending.txt are reported as
# pending and do not fail; any other violation does.
add_test(NAME repo.layers
         COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check-layers.sh
                 --pending ${PROJECT_SOURCE_DIR}/scripts/layers-pending.txt)
# The size rule (scripts/check-sizes.sh): no file over 800 lines, no
# function over 150, unless the file says why; the findings listed in
# scripts/sizes-pending.txt are reported as pending and do not fail.
add_test(NAME repo.sizes
         COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check-sizes.sh
                 --pending ${PROJECT_SOURCE_DIR}/scripts/sizes-pending.txt)
