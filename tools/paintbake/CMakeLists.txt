# The `paintbake` command: main.c dispatches to one cmd_<subcommand>.c each.
file(GLOB PB_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
add_executable(paintbake_cli ${PB_CLI_SOURCES})
set_target_properties(paintbake_cli PROPERTIES OUTPUT_NAME paintbake)
target_compile_options(paintbake_cli PRIVATE ${PB_WARNINGS})
target_link_libraries(paintbake_cli PRIVATE paintbake::paintbake Threads::Threads m)
