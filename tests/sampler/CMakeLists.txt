# The runtime sampler: bit-exact power-of-two lookups against the
# stored texels, interpolation inside a quad, the baked shader against the
# live one, threads, the cache cap, damaged input, and the CLI.
find_package(cJSON CONFIG REQUIRED)
find_package(TIFF REQUIRED)

pb_add_test_program(sampler_core test_sampler.c)
target_include_directories(sampler_core PRIVATE ${CJSON_INCLUDE_DIRS} ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(sampler_core PRIVATE ${CJSON_LIBRARIES} TIFF::TIFF)
target_compile_definitions(sampler_core PRIVATE PB_CLI_PATH="$<TARGET_FILE:paintbake_cli>")
add_dependencies(sampler_core paintbake_cli)
pb_add_cases(sampler_core ${CMAKE_CURRENT_SOURCE_DIR}/test_sampler.c)

# The tile cache is private to the library: its sources are compiled into the
# test program (hidden visibility keeps the library's copy out of the way).
pb_add_test_program(sampler_tile_cache test_tile_cache.c ${PROJECT_SOURCE_DIR}/src/sampler/tile_cache.c
                    ${PROJECT_SOURCE_DIR}/src/sampler/epoch.c)
pb_add_cases(sampler_tile_cache ${CMAKE_CURRENT_SOURCE_DIR}/test_tile_cache.c)

# A miss's tile reads against libtiff's, level after level.
pb_add_test_program(sampler_tile_reads test_tile_reads.c)
target_link_libraries(sampler_tile_reads PRIVATE TIFF::TIFF)
pb_add_cases(sampler_tile_reads ${CMAKE_CURRENT_SOURCE_DIR}/test_tile_reads.c)

# A rebake and files changed in place under an open sampler, and the
# readers' small contracts.
pb_add_test_program(sampler_readers test_sampler_readers.c)
target_include_directories(sampler_readers PRIVATE ${CJSON_INCLUDE_DIRS} ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(sampler_readers PRIVATE ${CJSON_LIBRARIES} TIFF::TIFF)
pb_add_cases(sampler_readers ${CMAKE_CURRENT_SOURCE_DIR}/test_sampler_readers.c)

# Out of memory is said as that, never as a damaged file: every allocation
# of `info` and `sample` on a per-quad bake fails in turn (fail_alloc.c).
# Not under a sanitizer, whose allocator the shim would replace.
if(NOT PB_SANITIZE)
  add_library(pb_fail_alloc MODULE fail_alloc.c)
  foreach(format tiff exr)
    add_test(NAME sampler_readers.out_of_memory_not_corruption_${format}
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/oom_sweep.sh $<TARGET_FILE:paintbake_cli>
                     $<TARGET_FILE:pb_fail_alloc> ${PROJECT_SOURCE_DIR}/tests/errors/inputs ${format})
    add_test(NAME hardening.atlas_out_of_memory_not_corruption_${format}
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/oom_sweep.sh $<TARGET_FILE:paintbake_cli>
                     $<TARGET_FILE:pb_fail_alloc> ${PROJECT_SOURCE_DIR}/tests/errors/inputs ${format}
                     atlas)
  endforeach()
  # The same for a bake whose paint images are TIFF files (one in strips,
  # one in tiles) into TIFF textures: libtiff's reader and writer run out.
  add_test(NAME hardening.tiff_paint_out_of_memory_not_corrupt
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/oom_sweep.sh $<TARGET_FILE:paintbake_cli>
                   $<TARGET_FILE:pb_fail_alloc> ${PROJECT_SOURCE_DIR}/tests/errors/inputs tiff atlas
                   ${CMAKE_CURRENT_SOURCE_DIR}/tiff_paint/tiff_paint.json)
endif()
