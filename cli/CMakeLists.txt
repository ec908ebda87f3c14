# The command line's commands, one library: the shapedb program and shapedb-mpi (mpi/) link it.
add_library(shapedb_cli_lib STATIC
  main.cc
  commands.cc
  cmd_applications.cc
  cmd_demo.cc
  cmd_describe.cc
  cmd_eval.cc
  cmd_query.cc
  cmd_serve.cc
)
target_compile_options(shapedb_cli_lib PRIVATE ${SHAPEDB_WARNINGS})
target_include_directories(shapedb_cli_lib PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(shapedb_cli_lib PUBLIC shapedb_headers shapedb_frontend shapedb_server CLI11::CLI11
                      nlohmann_json::nlohmann_json)
# The installed page relative to the installed program (so that `cmake --install --prefix P`
# finds it wherever P is), the build tree's copy, and the configured prefix's as the last resort.
file(RELATIVE_PATH SHAPEDB_WEB_DIR_FROM_BIN "${CMAKE_INSTALL_FULL_BINDIR}" "${CMAKE_INSTALL_FULL_DATADIR}/shapedb/web")
target_compile_definitions(shapedb_cli_lib PRIVATE SHAPEDB_BUILD_WEB_DIR="${SHAPEDB_WEB_DIR}"
                           SHAPEDB_WEB_DIR_FROM_BIN="${SHAPEDB_WEB_DIR_FROM_BIN}"
                           SHAPEDB_INSTALL_WEB_DIR="${CMAKE_INSTALL_FULL_DATADIR}/shapedb/web")
target_sources(shapedb_cli PRIVATE shapedb_main.cc)
target_link_libraries(shapedb_cli PRIVATE shapedb_cli_lib)
