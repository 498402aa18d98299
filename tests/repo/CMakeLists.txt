# Checks of the repository itself, not of the library: it stands alone
# (repo.standalone, and repo.standalone_selftest for the check's own rules).
# They need a git checkout and report themselves skipped (exit 77) in a
# tarball.
add_test(NAME repo.standalone COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/standalone.sh ${PROJECT_SOURCE_DIR})
add_test(NAME repo.standalone_selftest COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/standalone_selftest.sh)
set_tests_properties(repo.standalone repo.standalone_selftest PROPERTIES SKIP_RETURN_CODE 77)
