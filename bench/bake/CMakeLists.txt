# bench_bake: bake throughput (micropolygons shaded per second, file bytes
# per texel) on 1 and T threads, and the share of bake time spent outside
# paint evaluation (built, never run as a test; see BENCHMARKS.md, "Bake").
add_executable(bench_bake bench_bake.c)
target_compile_options(bench_bake PRIVATE ${PB_WARNINGS})
target_link_libraries(bench_bake PRIVATE pb_bench_common paintbake::paintbake Threads::Threads m)
