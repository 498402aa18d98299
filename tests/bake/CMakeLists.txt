# The baker: resolution choice, values of every level against the
# live shader in both sample modes and layouts, formats, the manifest,
# determinism across thread counts, incremental rebakes, atomic output
# (a killed bake) and OpenImageIO's view of the files.
find_package(cJSON CONFIG REQUIRED)

pb_add_test_program(bake_core test_bake.c)
target_include_directories(bake_core PRIVATE ${CJSON_INCLUDE_DIRS})
target_link_libraries(bake_core PRIVATE ${CJSON_LIBRARIES})
target_compile_definitions(bake_core PRIVATE PB_CLI_PATH="$<TARGET_FILE:paintbake_cli>")
add_dependencies(bake_core paintbake_cli)
pb_add_cases(bake_core ${CMAKE_CURRENT_SOURCE_DIR}/test_bake.c)

# OpenImageIO's view of the files: `iinfo -v` (openimageio-tools) for the
# level sizes, and a tiny C++ reader (oiio_dump.cpp, libopenimageio-dev) for
# the values.  The reader is compiled by a custom command, outside the
# suite's compile options, so a sanitizer build never instruments it: it is a
# reference tool, and under TSan OpenImageIO's uninstrumented threads would
# be reported falsely.  Without a C++ compiler or OpenImageIO headers the
# value comparison is skipped with a message, the size check still runs.
find_program(PB_IINFO iinfo)
find_program(PB_BAKE_CXX NAMES c++ g++ clang++)
find_path(PB_OIIO_INCLUDE_DIR OpenImageIO/imageio.h)
find_library(PB_OIIO_LIBRARY OpenImageIO)
find_library(PB_OIIO_UTIL_LIBRARY OpenImageIO_Util)
set(PB_OIIO_DUMP "")
if(PB_BAKE_CXX AND PB_OIIO_INCLUDE_DIR AND PB_OIIO_LIBRARY AND PB_OIIO_UTIL_LIBRARY)
  set(PB_OIIO_DUMP ${CMAKE_CURRENT_BINARY_DIR}/oiio_dump)
  add_custom_command(OUTPUT ${PB_OIIO_DUMP}
    COMMAND ${PB_BAKE_CXX} -std=c++17 -O1 -I${PB_OIIO_INCLUDE_DIR} -o ${PB_OIIO_DUMP}
            ${CMAKE_CURRENT_SOURCE_DIR}/oiio_dump.cpp ${PB_OIIO_LIBRARY} ${PB_OIIO_UTIL_LIBRARY}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/oiio_dump.cpp
    COMMENT "Building the OpenImageIO reader of the baker tests")
  add_custom_target(bake_oiio_dump DEPENDS ${PB_OIIO_DUMP})
  add_dependencies(bake_core bake_oiio_dump)
else()
  message(STATUS "libopenimageio-dev or a C++ compiler not found: bake_core.oiio_agrees checks "
                 "level sizes only")
endif()
if(NOT PB_IINFO)
  set(PB_IINFO "")
endif()
target_compile_definitions(bake_core PRIVATE PB_IINFO="${PB_IINFO}" PB_OIIO_DUMP="${PB_OIIO_DUMP}")

# Incremental bakes: each kind of input change against a full bake.
pb_add_test_program(bake_incremental test_incremental.c)
target_include_directories(bake_incremental PRIVATE ${CJSON_INCLUDE_DIRS})
target_link_libraries(bake_incremental PRIVATE ${CJSON_LIBRARIES})
pb_add_cases(bake_incremental ${CMAKE_CURRENT_SOURCE_DIR}/test_incremental.c)

# Incremental bakes that copy the old files' unchanged tiles, against full bakes.
pb_add_test_program(bake_incremental_copy test_incremental_copy.c)
target_include_directories(bake_incremental_copy PRIVATE ${CJSON_INCLUDE_DIRS})
target_link_libraries(bake_incremental_copy PRIVATE ${CJSON_LIBRARIES})
pb_add_cases(bake_incremental_copy ${CMAKE_CURRENT_SOURCE_DIR}/test_incremental_copy.c)

# Atlas files written by bands, against the writer of whole levels.
pb_add_test_program(bake_bands test_bands.c)
target_include_directories(bake_bands PRIVATE ${CJSON_INCLUDE_DIRS})
target_link_libraries(bake_bands PRIVATE ${CJSON_LIBRARIES})
pb_add_cases(bake_bands ${CMAKE_CURRENT_SOURCE_DIR}/test_bands.c)

# The output directory as a transaction: refusals, the lock, leftovers of
# killed bakes, the commit without RENAME_EXCHANGE and its recovery.
pb_add_test_program(bake_output test_output_dir.c)
target_include_directories(bake_output PRIVATE ${CJSON_INCLUDE_DIRS})
target_link_libraries(bake_output PRIVATE ${CJSON_LIBRARIES})
target_compile_definitions(bake_output PRIVATE PB_CLI_PATH="$<TARGET_FILE:paintbake_cli>")
add_dependencies(bake_output paintbake_cli)
pb_add_cases(bake_output ${CMAKE_CURRENT_SOURCE_DIR}/test_output_dir.c)

# An occluder_only subdiv: not baked, still hiding the others.
pb_add_test_program(bake_occluder test_occluder.c)
target_include_directories(bake_occluder PRIVATE ${CJSON_INCLUDE_DIRS})
target_link_libraries(bake_occluder PRIVATE ${CJSON_LIBRARIES})
pb_add_cases(bake_occluder ${CMAKE_CURRENT_SOURCE_DIR}/test_occluder.c)

# Progress by phase: the depth maps' count in the library's reports, and
# the lines `paintbake bake` prints (its bake_progress.c, compiled in).
set(PB_CLI_DIR ${PROJECT_SOURCE_DIR}/tools/paintbake)
pb_add_test_program(bake_progress test_progress.c ${PB_CLI_DIR}/bake_progress.c
                    ${PB_CLI_DIR}/cli_args.c ${PB_CLI_DIR}/cli_library.c
                    ${PB_CLI_DIR}/cli_text.c)
target_include_directories(bake_progress PRIVATE ${CJSON_INCLUDE_DIRS} ${PB_CLI_DIR})
target_link_libraries(bake_progress PRIVATE ${CJSON_LIBRARIES})
pb_add_cases(bake_progress ${CMAKE_CURRENT_SOURCE_DIR}/test_progress.c)

# The coverage report: analytic shares, incremental against full, older
# bakes without it, bad records, and the lines of `bake` and `info`.
pb_add_test_program(bake_coverage test_coverage.c)
target_include_directories(bake_coverage PRIVATE ${CJSON_INCLUDE_DIRS})
target_link_libraries(bake_coverage PRIVATE ${CJSON_LIBRARIES})
target_compile_definitions(bake_coverage PRIVATE PB_CLI_PATH="$<TARGET_FILE:paintbake_cli>")
add_dependencies(bake_coverage paintbake_cli)
pb_add_cases(bake_coverage ${CMAKE_CURRENT_SOURCE_DIR}/test_coverage.c)
# The status of a bake against its scene: the changes named, and the quads
# to re-shade against what an incremental bake shades.
pb_add_test_program(bake_status test_status.c)
target_include_directories(bake_status PRIVATE ${CJSON_INCLUDE_DIRS})
target_link_libraries(bake_status PRIVATE ${CJSON_LIBRARIES})
pb_add_cases(bake_status ${CMAKE_CURRENT_SOURCE_DIR}/test_status.c)
