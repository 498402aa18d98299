# pb_add_cases(PROGRAM SOURCE): registers one ctest per PB_TEST(name) in SOURCE,
# named PROGRAM.name, so a failure says which case broke.
function(pb_add_cases program source)
  file(STRINGS ${source} lines REGEX "^PB_TEST\\(")
  foreach(line ${lines})
    string(REGEX REPLACE "^PB_TEST\\(([A-Za-z0-9_]+)\\).*" "\\1" case ${line})
    add_test(NAME ${program}.${case} COMMAND ${program} ${case})
  endforeach()
endfunction()
