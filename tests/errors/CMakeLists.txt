# The bad-input catalogue and the resource-limit tests.
#
# errors.<id>: one ctest per entry of catalogue.txt, run by run_case.sh with
# the real `paintbake` of this build (the sanitized one in build-asan):
# exact stderr, exit code, empty stdout, and no file in the scratch
# directory created, changed or removed.  errors.doc_in_sync checks that
# docs/errors.md is what gen_doc.sh makes of the catalogue.
#
# limits.<case>: test_limits.c, each case under `ulimit -v` (2 GiB) unless
# the build is sanitized (ASan reserves terabytes of address space; its
# allocator aborts on absurd requests instead).
set(PB_ERRORS_DIR ${CMAKE_CURRENT_SOURCE_DIR})
if(PB_SANITIZE)
  set(PB_ERRORS_VMEM_KB 0)
else()
  set(PB_ERRORS_VMEM_KB 2097152)
endif()

add_executable(errors_make_inputs make_inputs.c hostile.c)
target_compile_options(errors_make_inputs PRIVATE ${PB_WARNINGS})

# Entries that run out of memory preload tests/sampler's allocation-failure
# shim (built there unless sanitized: the sanitizer's runtime owns malloc).
if(NOT PB_SANITIZE)
  set(pb_errors_shim $<TARGET_FILE:pb_fail_alloc>)
else()
  set(pb_errors_shim "")
endif()
file(STRINGS ${PB_ERRORS_DIR}/catalogue.txt pb_error_ids REGEX "^\\[[a-z0-9_.-]+\\]$")
foreach(line ${pb_error_ids})
  string(REGEX REPLACE "^\\[(.*)\\]$" "\\1" id ${line})
  add_test(NAME errors.${id}
           COMMAND bash ${PB_ERRORS_DIR}/run_case.sh ${id} $<TARGET_FILE:paintbake_cli>
                   $<TARGET_FILE:errors_make_inputs> ${PB_ERRORS_VMEM_KB} "${pb_errors_shim}")
  set_tests_properties(errors.${id} PROPERTIES SKIP_RETURN_CODE 77)
endforeach()
add_test(NAME errors.doc_in_sync
         COMMAND bash ${PB_ERRORS_DIR}/gen_doc.sh --check ${PROJECT_SOURCE_DIR}/docs/errors.md)

pb_add_test_program(test_limits test_limits.c hostile.c)
file(STRINGS ${PB_ERRORS_DIR}/test_limits.c pb_limit_cases REGEX "^PB_TEST\\(")
foreach(line ${pb_limit_cases})
  string(REGEX REPLACE "^PB_TEST\\(([A-Za-z0-9_]+)\\).*" "\\1" case ${line})
  if(PB_ERRORS_VMEM_KB)
    add_test(NAME limits.${case}
             COMMAND bash -c "ulimit -v ${PB_ERRORS_VMEM_KB} && exec \"$0\" \"$1\""
                     $<TARGET_FILE:test_limits> ${case})
  else()
    add_test(NAME limits.${case} COMMAND test_limits ${case})
  endif()
endforeach()

# Sanitized builds: prove the sanitizer and its runtime options are live
# (sanitizer_canary.c; the expected exit codes are scripts/check-env.sh's).
if(PB_SANITIZE)
  add_executable(sanitizer_canary sanitizer_canary.c)
  target_link_libraries(sanitizer_canary PRIVATE Threads::Threads)
  set(pb_canaries "")
  if(PB_SANITIZE MATCHES "address")
    list(APPEND pb_canaries heap-overflow:86 leak:86)
  endif()
  if(PB_SANITIZE MATCHES "undefined")
    list(APPEND pb_canaries signed-overflow:87)
  endif()
  if(PB_SANITIZE MATCHES "thread")
    list(APPEND pb_canaries race:88)
  endif()
  foreach(canary ${pb_canaries})
    string(REPLACE ":" ";" parts ${canary})
    list(GET parts 0 mode)
    list(GET parts 1 code)
    add_test(NAME sanitizer.${mode}
             COMMAND bash -c "\"$0\" ${mode}; s=$?; [ $s = ${code} ] || { echo \"exit $s, expected ${code}: is the sanitizer (or ASAN/UBSAN/TSAN_OPTIONS from scripts/check-env.sh) missing?\"; exit 1; }"
                     $<TARGET_FILE:sanitizer_canary>)
  endforeach()
endif()

# A new catalogue entry or limits case re-runs CMake, so its ctest exists.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PB_ERRORS_DIR}/catalogue.txt
             ${PB_ERRORS_DIR}/test_limits.c ${PB_ERRORS_DIR}/test_oom_errno.c)

# write_errors.<case>: every writer under a file-size limit (test_write_errors.c);
# a writer that hangs on the error is killed by the case's own alarm.
pb_add_test_program(test_write_errors test_write_errors.c)
pb_add_cases(test_write_errors ${PB_ERRORS_DIR}/test_write_errors.c)

# Cases that finish in well under a second but took minutes when a step was
# quadratic in a count the file controls.
set_tests_properties(limits.scene_300k_names_duplicate_check PROPERTIES TIMEOUT 20)

# hardening.disk_full_names_output: a full file system (a small tmpfs, so
# root only; skipped elsewhere) names the user's OUT, never the staging path.
add_test(NAME hardening.disk_full_names_output
         COMMAND bash ${PB_ERRORS_DIR}/disk_full.sh $<TARGET_FILE:paintbake_cli> ${PB_ERRORS_DIR}/inputs)
set_tests_properties(hardening.disk_full_names_output PROPERTIES SKIP_RETURN_CODE 77)

# hardening.killed_*_leaves_no_temporary: a run killed while it writes its
# output leaves only the atomic file's temporary, and the next run removes it
# (killed_writer.sh; kill_on_write.c kills at the first write to it).
# Not under a sanitizer, whose runtime the shim's write would run inside.
if(NOT PB_SANITIZE)
  add_library(pb_kill_on_write MODULE ${PB_ERRORS_DIR}/kill_on_write.c)
  target_link_libraries(pb_kill_on_write PRIVATE ${CMAKE_DL_LIBS})
  foreach(case render_exr render_png sample)
    add_test(NAME hardening.killed_${case}_leaves_no_temporary
             COMMAND bash ${PB_ERRORS_DIR}/killed_writer.sh $<TARGET_FILE:paintbake_cli>
                     $<TARGET_FILE:pb_kill_on_write> ${PB_ERRORS_DIR}/inputs ${case})
  endforeach()
endif()

# hardening.{exr,tiff}_*_out_of_memory_not_corrupt: every allocation of a
# texture or OpenEXR paint image read fails in turn, in-process
# (test_oom_readers.c replaces malloc), and each says out of memory.  Not
# under a sanitizer, whose allocator the program's own would replace.
if(NOT PB_SANITIZE)
  pb_add_test_program(hardening_oom test_oom_readers.c oom_alloc.c)
  target_link_libraries(hardening_oom PRIVATE ${CMAKE_DL_LIBS})
  foreach(case exr_texture_mipmap exr_texture_subimages tiff_texture_mipmap
               tiff_texture_subimages exr_image)
    add_test(NAME hardening.${case}_out_of_memory_not_corrupt
             COMMAND hardening_oom ${case}_out_of_memory_not_corrupt)
  endforeach()
endif()

# hardening.*_out_of_memory_says_so: a failed open, fdopen, strndup or
# thread start for want of memory says out of memory, never an I/O error,
# and a bake that ran out leaves nothing behind (test_oom_errno.c: every
# allocation fails in turn, in-process, as above; the library's private
# atomic file and worker pool are compiled in).  Not under a sanitizer.
if(NOT PB_SANITIZE)
  pb_add_test_program(hardening_errno test_oom_errno.c oom_alloc.c
                      ${PROJECT_SOURCE_DIR}/src/core/atomic_file.c
                      ${PROJECT_SOURCE_DIR}/src/core/parallel.c)
  target_link_libraries(hardening_errno PRIVATE ${CMAKE_DL_LIBS})
  target_compile_definitions(hardening_errno PRIVATE PB_ERRORS_INPUTS="${PB_ERRORS_DIR}/inputs")
  file(STRINGS ${PB_ERRORS_DIR}/test_oom_errno.c pb_errno_cases REGEX "^PB_TEST\\(")
  foreach(line ${pb_errno_cases})
    string(REGEX REPLACE "^PB_TEST\\(([A-Za-z0-9_]+)\\).*" "\\1" case ${line})
    add_test(NAME hardening.${case} COMMAND hardening_errno ${case})
  endforeach()
endif()
