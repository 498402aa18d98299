# bench_bake: bake throughput (micropolygons shaded per second, file bytes
# per texel) on 1 and T threads, and the share of bake time spent outside
# paint evaluation (built, never run as a test; see BENCHMARKS.md, "Bake").
add_executable(bench_bake bench_bake.c)
target_compile_options(bench_bake PRIVATE ${PB_WARNINGS})
target_link_libraries(bench_bake PRIVATE pb_bench_common paintbake::paintbake Threads::Threads m)

# bench_incremental: a 16x16-pixel stroke on one view, re-baked with
# --incremental: quads re-shaded and time against a full bake
# (BENCHMARKS.md, "Incremental bakes").
add_executable(bench_incremental bench_incremental.c)
target_compile_options(bench_incremental PRIVATE ${PB_WARNINGS})
target_link_libraries(bench_incremental PRIVATE pb_bench_common paintbake::paintbake m)

# bench_scale_scene: writes the generated sphere scene of the bake floor's
# scale run, for `paintbake bench bake` (BENCHMARKS.md, "A floor for the bake").
add_executable(bench_scale_scene bench_scale_scene.c)
target_compile_options(bench_scale_scene PRIVATE ${PB_WARNINGS})
target_link_libraries(bench_scale_scene PRIVATE pb_bench_common paintbake::paintbake m)
