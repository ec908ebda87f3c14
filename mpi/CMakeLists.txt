# shapedb-mpi (issue 35): the shapedb command line over a sharded database, built when MPI is
# found. mpi/ is transport and protocol behind the database's shard seam (api/shards.h).
add_library(shapedb_mpi STATIC comm.cc sharded_database.cc)
target_compile_options(shapedb_mpi PRIVATE ${SHAPEDB_WARNINGS})
target_include_directories(shapedb_mpi PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(shapedb_mpi PUBLIC shapedb_headers MPI::MPI_CXX PRIVATE nlohmann_json::nlohmann_json)

add_executable(shapedb_mpi_cli main.cc)
set_target_properties(shapedb_mpi_cli PROPERTIES OUTPUT_NAME shapedb-mpi RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
target_compile_options(shapedb_mpi_cli PRIVATE ${SHAPEDB_WARNINGS})
target_link_libraries(shapedb_mpi_cli PRIVATE shapedb_mpi shapedb_cli_lib shapedb)
add_dependencies(shapedb_mpi_cli shapedb_web)
