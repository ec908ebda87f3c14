target_sources(shapedb_cli PRIVATE
  main.cc
  commands.cc
  cmd_applications.cc
  cmd_demo.cc
  cmd_describe.cc
  cmd_eval.cc
  cmd_query.cc
  cmd_serve.cc
)
target_include_directories(shapedb_cli PRIVATE ${CMAKE_SOURCE_DIR})
