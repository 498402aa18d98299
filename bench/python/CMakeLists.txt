# bench_point_c: the C loop that bench_point.py times Sampler.point against
# (pb_sampler_point over the same lookups, read from one file), and the C API
# reference the Python tests compare point() with bit for bit.
add_executable(bench_point_c bench_point_c.c)
target_compile_options(bench_point_c PRIVATE ${PB_WARNINGS})
target_link_libraries(bench_point_c PRIVATE paintbake::paintbake m)
