# bench_paint: live projection paint speed, ns per micropolygon per pose-view
# pair, one thread and T threads side by side (built, never run as a test;
# see BENCHMARKS.md).
add_executable(bench_paint bench_paint.c)
target_compile_options(bench_paint PRIVATE ${PB_WARNINGS})
target_link_libraries(bench_paint PRIVATE pb_bench_common paintbake::paintbake Threads::Threads m)

# bench_depth: the live shader's depth maps against a plain triangle
# z-buffer on the same triangles (built, never run as a test).
add_executable(bench_depth bench_depth.c)
target_compile_options(bench_depth PRIVATE ${PB_WARNINGS})
target_link_libraries(bench_depth PRIVATE pb_bench_common paintbake::paintbake m)

# bench_paint_assets: depth maps and per-point shading cost of an asset cut
# into 1, 4 and 16 subdivs (BENCHMARKS.md, "Assets: occlusion across subdivs").
add_executable(bench_paint_assets bench_assets.c)
target_compile_options(bench_paint_assets PRIVATE ${PB_WARNINGS})
target_link_libraries(bench_paint_assets PRIVATE pb_bench_common paintbake::paintbake m)
