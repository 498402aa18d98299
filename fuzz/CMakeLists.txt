# Fuzz targets: one per reader of untrusted input.  Each target
# file defines LLVMFuzzerTestOneInput() and is built
#   - with -DPB_FUZZ=ON (clang only) as a libFuzzer program fuzz/<target>,
#     the whole project instrumented with fuzzer-no-link + ASan + UBSan (see
#     the top-level CMakeLists.txt); scripts/check-fuzz.sh runs them;
#   - otherwise, with the ordinary compiler, linked to replay.c as
#     <target>_replay, and every file of fuzz/corpus/<target>/ is replayed as
#     the ctest fuzz.<target>.corpus (in the sanitizer builds too).
# A new reader adds its target name here, a <name>.c and corpus/<name>/
# (and optionally <name>.dict, passed to libFuzzer by check-fuzz.sh).
find_package(cJSON CONFIG REQUIRED) # fuzz_manifest builds the manifest reader in
set(PB_FUZZ_TARGETS fuzz_obj fuzz_scene fuzz_image fuzz_texture fuzz_manifest)

function(pb_fuzz_common target)
  target_compile_options(${target} PRIVATE ${PB_WARNINGS})
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${target} PRIVATE paintbake::paintbake Threads::Threads m)
  if(target MATCHES "^fuzz_manifest")
    # the lenient reading has no public entry point: the reader's own
    # sources are built in (the library's copies are hidden)
    target_sources(${target} PRIVATE ${PROJECT_SOURCE_DIR}/src/manifest/manifest.c
                                     ${PROJECT_SOURCE_DIR}/src/manifest/manifest_read.c
                                     ${PROJECT_SOURCE_DIR}/src/manifest/manifest_rows.c
                                     ${PROJECT_SOURCE_DIR}/src/manifest/manifest_validate.c
                                     ${PROJECT_SOURCE_DIR}/src/manifest/manifest_coverage.c
                                     ${PROJECT_SOURCE_DIR}/src/core/json.c)
    target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/src ${CJSON_INCLUDE_DIRS})
    target_link_libraries(${target} PRIVATE ${CJSON_LIBRARIES})
  endif()
endfunction()

if(PB_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "PB_FUZZ=ON needs clang (libFuzzer): configure with CC=clang")
  endif()
  foreach(target ${PB_FUZZ_TARGETS})
    add_executable(${target} ${target}.c fuzz_util.c)
    pb_fuzz_common(${target})
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  endforeach()
else()
  foreach(target ${PB_FUZZ_TARGETS})
    add_executable(${target}_replay ${target}.c fuzz_util.c replay.c)
    pb_fuzz_common(${target}_replay)
    add_test(NAME fuzz.${target}.corpus
             COMMAND ${target}_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target})
  endforeach()
endif()
