function(shapedb_bench name)
  add_executable(${name} ${ARGN})
  target_compile_options(${name} PRIVATE ${SHAPEDB_WARNINGS})
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE shapedb)
endfunction()

shapedb_bench(bench_import import_bench.cc)
shapedb_bench(bench_describe describe_bench.cc)
