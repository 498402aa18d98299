# The Python module's tests (pytest), one ctest per test function
# (python.<file>.<function>; a parametrised function's cases run in its one
# ctest), through run_pytest.py: it skips (77) with the reason when numpy or
# pytest cannot be imported and fails when pytest collects nothing.  The
# demo scene and bake the tests read are made once by python.demo_setup, a
# ctest fixture.  Without the module (PB_PYTHON off) one ctest reports the
# skip and why.
if(NOT PB_PYTHON)
  add_test(NAME python.module COMMAND sh -c "echo 'SKIPPED: the Python module is not built: $0'; exit 77"
           "${PB_PYTHON_REASON}")
  set_tests_properties(python.module PROPERTIES SKIP_RETURN_CODE 77)
  return()
endif()

set(PB_PY_DEMO ${CMAKE_CURRENT_BINARY_DIR}/demo)
add_test(NAME python.demo_setup COMMAND ${PB_CLI} demo --fast --quiet ${PB_PY_DEMO})
set_tests_properties(python.demo_setup PROPERTIES FIXTURES_SETUP pb_python_demo)

set(PB_PY_ENV PYTHONPATH=${PB_PYTHON_PATH} PB_CLI=${PB_CLI} PB_PY_DEMO=${PB_PY_DEMO}
    PYTHONDONTWRITEBYTECODE=1)
# Under AddressSanitizer (gcc's runtimes) the interpreter is not
# instrumented, so the runtimes are preloaded into it, ahead of everything:
# the library's paths that only the module takes are checked too.  Leaks are
# not reported (CPython keeps its own objects at exit) and nothing is held
# in quarantine (the leak tests measure the resident size).  The programs
# the tests run (the CLI, the C references) are the project's own and get
# their leaks checked: conftest.py gives them PB_CHILD_ASAN_OPTIONS.
if(PB_SANITIZE MATCHES "address" AND CMAKE_C_COMPILER_ID STREQUAL "GNU")
  set(preload "")
  foreach(runtime asan ubsan)
    if(runtime STREQUAL "asan" OR PB_SANITIZE MATCHES "undefined")
      execute_process(COMMAND ${CMAKE_C_COMPILER} -print-file-name=lib${runtime}.so
                      OUTPUT_VARIABLE path OUTPUT_STRIP_TRAILING_WHITESPACE)
      string(APPEND preload "${path}:")
    endif()
  endforeach()
  set(PB_PY_SANITIZER_ENV "LD_PRELOAD=${preload}"
      "ASAN_OPTIONS=detect_leaks=0:halt_on_error=1:exitcode=86:quarantine_size_mb=0")
  list(APPEND PB_PY_ENV ${PB_PY_SANITIZER_ENV} "PB_CHILD_ASAN_OPTIONS=halt_on_error=1:exitcode=86")
endif()

# The C API's point lookups that point() is compared with: the benchmark's C
# loop (bench/python), or the same program built here without benchmarks.
if(PB_BUILD_BENCH)
  list(APPEND PB_PY_ENV PB_POINT_REF=$<TARGET_FILE:bench_point_c>)
else()
  add_executable(python_point_ref ${PROJECT_SOURCE_DIR}/bench/python/bench_point_c.c)
  target_compile_options(python_point_ref PRIVATE ${PB_WARNINGS})
  target_link_libraries(python_point_ref PRIVATE paintbake::paintbake m)
  list(APPEND PB_PY_ENV PB_POINT_REF=$<TARGET_FILE:python_point_ref>)
endif()

# The C API's dice, printed exactly, that Subdiv.dice is compared with.
add_executable(python_dice_ref dice_ref.c)
target_compile_options(python_dice_ref PRIVATE ${PB_WARNINGS})
target_link_libraries(python_dice_ref PRIVATE paintbake::paintbake)
list(APPEND PB_PY_ENV PB_DICE_REF=$<TARGET_FILE:python_dice_ref>)

file(GLOB PB_PY_TEST_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.py)
foreach(file ${PB_PY_TEST_FILES})
  get_filename_component(stem ${file} NAME_WE)
  string(REGEX REPLACE "^test_" "" short ${stem})
  file(STRINGS ${file} lines REGEX "^def test_")
  foreach(line ${lines})
    string(REGEX REPLACE "^def (test_[A-Za-z0-9_]+).*" "\\1" case ${line})
    string(REGEX REPLACE "^test_" "" case_short ${case})
    set(name python.${short}.${case_short})
    add_test(NAME ${name} COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/run_pytest.py
             ${file}::${case} WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties(${name} PROPERTIES ENVIRONMENT "${PB_PY_ENV}" SKIP_RETURN_CODE 77
                         FIXTURES_REQUIRED pb_python_demo)
  endforeach()
endforeach()

# pip's path (pyproject.toml, setup.py) into a scratch directory, linking the
# build's libpaintbake so that only the extension is compiled.
add_test(NAME python.pip_install
         COMMAND ${CMAKE_COMMAND} -E env PB_LIBRARY_DIR=$<TARGET_FILE_DIR:paintbake>
                 ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/pip_install_check.py
                 ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/pip_install)
set_tests_properties(python.pip_install PROPERTIES SKIP_RETURN_CODE 77
                     ENVIRONMENT "${PB_PY_SANITIZER_ENV}")
