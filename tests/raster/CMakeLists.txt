# The micropolygon rasteriser behind the occlusion depth maps, the views and
# the preview renderer (src/raster).
pb_add_test_program(raster test_raster.c)
target_link_libraries(raster PRIVATE Threads::Threads)
pb_add_cases(raster ${CMAKE_CURRENT_SOURCE_DIR}/test_raster.c)
