function(shapedb_bench name)
  add_executable(${name} ${ARGN})
  target_compile_options(${name} PRIVATE ${SHAPEDB_WARNINGS})
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE shapedb)
endfunction()

shapedb_bench(bench_import import_bench.cc)
shapedb_bench(bench_describe describe_bench.cc)
shapedb_bench(bench_global_baselines global_baselines_bench.cc)
shapedb_bench(bench_distinction_correlations distinction_correlations.cc)

# The index comparison needs FLANN (comparison only; shapedb itself does not link it).
find_package(flann CONFIG QUIET)
if(TARGET flann::flann_cpp)
  shapedb_bench(bench_index index_bench.cc)
  target_link_libraries(bench_index PRIVATE flann::flann_cpp)
endif()
shapedb_bench(bench_maintenance maintenance_bench.cc)
