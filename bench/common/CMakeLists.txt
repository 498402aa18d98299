#pb_bench_common : what the bench programs share(bench_util.h : clocks,
#fatal errors, scratch directories; bench_scene.h : bench_bake's sphere
#scene, which bench_sampler bakes too), one static library each links.
#Targets in folders added before this one(bench / bake) may name it : CMake
#resolves link names when it generates, not when it reads.
add_library(pb_bench_common STATIC bench_util.c bench_scene.c)
    target_compile_options(pb_bench_common PRIVATE ${PB_WARNINGS})
        target_include_directories(pb_bench_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
            target_link_libraries(pb_bench_common PUBLIC paintbake::paintbake m)
