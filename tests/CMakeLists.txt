# Test suite.  Each subfolder of tests/ owns its CMakeLists.txt; this file
# gives them helpers and the data paths.  Every file a test reads is in
# tests/data: the suite needs nothing outside the checkout.
set(PB_TEST_DATA ${CMAKE_CURRENT_SOURCE_DIR}/data)
set(PB_TEST_MESHES ${PB_TEST_DATA}/meshes)
set(PB_CLI $<TARGET_FILE:paintbake_cli>)

include(${CMAKE_CURRENT_SOURCE_DIR}/PbTests.cmake)

# pb_add_test_program(NAME SOURCES...): a C test program linked with the library.
function(pb_add_test_program name)
  add_executable(${name} ${ARGN})
  target_compile_options(${name} PRIVATE ${PB_WARNINGS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_FUNCTION_LIST_DIR} ${PROJECT_SOURCE_DIR}/src)
  target_compile_definitions(${name} PRIVATE PB_TEST_DATA="${PB_TEST_DATA}"
                             PB_TEST_MESHES="${PB_TEST_MESHES}")
  target_link_libraries(${name} PRIVATE paintbake::paintbake Threads::Threads m)
endfunction()

file(GLOB PB_TEST_DIRS LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${PB_TEST_DIRS})
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
