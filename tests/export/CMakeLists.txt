# The Ptex export (src/export, docs/ptex-export.md).
# test_export: always built; files read back by its own minimal reader of
# the Ptex layout, hand-derived adjacency, refusals, the command.
# ptex_ref.*: each exported file opened with libPtex and checked against
# the bake and OpenSubdiv's Far::PtexIndices (ptex_check.cpp), and printed
# by ptxinfo.  They need the reference Ptex library: configure with
# -DPB_PTEX_PREFIX=DIR (or set PB_PTEX_PREFIX in the environment, which
# every gate of `make test` passes on); without it they are reported as
# skipped with the reason.
find_package(ZLIB REQUIRED)
find_package(cJSON CONFIG REQUIRED)
pb_add_test_program(test_export test_export.c)
target_include_directories(test_export PRIVATE ${CJSON_INCLUDE_DIRS} ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_export PRIVATE ZLIB::ZLIB ${CJSON_LIBRARIES})
target_compile_definitions(test_export PRIVATE PB_CLI_PATH="$<TARGET_FILE:paintbake_cli>")
add_dependencies(test_export paintbake_cli)
pb_add_cases(test_export ${CMAKE_CURRENT_SOURCE_DIR}/test_export.c)

set(PB_PTEX_VARIANTS holes_half holes_uint8 holes_uint16 grid_float grid_uniform grid_tiled demo)
# PB_PTEX_PREFIX and what it gives (PB_PTEX_WHY, PB_PTEX_INCLUDE_DIR,
# PB_PTEX_LIBRARY) are read once, in cmake/PbPtex.cmake.
if(NOT PB_PTEX_WHY)
  find_program(PB_PTXINFO ptxinfo PATHS ${PB_PTEX_DIR}/bin NO_DEFAULT_PATH)
  find_path(PB_OSD_FAR_INCLUDE_DIR opensubdiv/far/ptexIndices.h)
  find_library(PB_OSD_CPU_LIB NAMES osdCPU)
  if(NOT PB_PTXINFO)
    set(PB_PTEX_WHY "no ptxinfo under PB_PTEX_PREFIX=${PB_PTEX_DIR}")
  endif()
endif()

if(PB_PTEX_WHY)
  message(STATUS "ptex_ref.* tests skipped: ${PB_PTEX_WHY}")
  foreach(v ${PB_PTEX_VARIANTS})
    add_test(NAME ptex_ref.${v} COMMAND sh -c "echo 'skipped: ${PB_PTEX_WHY}'; exit 77")
    set_tests_properties(ptex_ref.${v} PROPERTIES SKIP_RETURN_CODE 77)
  endforeach()
  return()
endif()

add_executable(ptex_check ptex_check.cpp)
target_compile_options(ptex_check PRIVATE ${PB_CXX_WARNINGS})
target_include_directories(ptex_check SYSTEM PRIVATE ${PB_PTEX_INCLUDE_DIR})
target_include_directories(ptex_check PRIVATE ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(ptex_check PRIVATE paintbake::paintbake ${PB_PTEX_LIBRARY} ZLIB::ZLIB
                      Threads::Threads)
if(PB_OSD_FAR_INCLUDE_DIR AND PB_OSD_CPU_LIB)
  target_compile_definitions(ptex_check PRIVATE PB_HAVE_OSD=1)
  target_include_directories(ptex_check SYSTEM PRIVATE ${PB_OSD_FAR_INCLUDE_DIR})
  target_link_libraries(ptex_check PRIVATE ${PB_OSD_CPU_LIB})
endif()

set(PB_PTEX_TEST_DIR ${CMAKE_CURRENT_BINARY_DIR}/ptex_ref)
foreach(v ${PB_PTEX_VARIANTS})
  set(dir ${PB_PTEX_TEST_DIR}/${v})
  if(v STREQUAL "demo")
    # the demo's character: triangles, a pentagon, valence 3 and 5
    set(make "rm -rf '${dir}' && mkdir -p '${dir}' && '${PB_CLI}' demo --fast '${dir}/demo' >/dev/null && '${PB_CLI}' export ptex '${dir}/demo/bake' -o '${dir}/ptex' --scene '${dir}/demo/scene.json' --quiet >/dev/null")
    set(scene ${dir}/demo/scene.json)
    set(bake ${dir}/demo/bake)
  else()
    set(make "rm -rf '${dir}' && mkdir -p '${dir}' && '$<TARGET_FILE:test_export>' make ${v} '${dir}'")
    set(scene ${dir}/scene.json)
    set(bake ${dir}/bake)
  endif()
  add_test(NAME ptex_ref.${v}
           COMMAND sh -c "${make} && '$<TARGET_FILE:ptex_check>' '${bake}' '${dir}/ptex' '${scene}' '${PB_PTXINFO}'")
endforeach()
