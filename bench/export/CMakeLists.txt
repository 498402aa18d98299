# bench_export: the Ptex export of a bake against the bake's own files
# (seconds, bytes, bytes per texel, peak memory); built, never run as a test
# (BENCHMARKS.md, "Ptex export").
add_executable(bench_export bench_export.c)
target_compile_options(bench_export PRIVATE ${PB_WARNINGS})
target_link_libraries(bench_export PRIVATE pb_bench_common paintbake::paintbake m)
