# shapedb-mpi (issue 22): the sharded database under MPI, built when MPI is found.
add_library(shapedb_mpi STATIC shards.cc sharded_build.cc sharded_database.cc sharded_query.cc sharded_candidates.cc shard_lists.cc sharded_commit.cc sharded_maintenance.cc sharded_server.cc)
target_compile_options(shapedb_mpi PRIVATE ${SHAPEDB_WARNINGS})
target_include_directories(shapedb_mpi PUBLIC ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(shapedb_mpi PUBLIC shapedb shapedb_frontend MPI::MPI_CXX nlohmann_json::nlohmann_json ${SHAPEDB_ROCKSDB}
                      CapnProto::capnp TBB::tbb PRIVATE PkgConfig::HTTPLIB Threads::Threads)

add_executable(shapedb_mpi_cli main.cc)
set_target_properties(shapedb_mpi_cli PROPERTIES OUTPUT_NAME shapedb-mpi RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
target_compile_options(shapedb_mpi_cli PRIVATE ${SHAPEDB_WARNINGS})
target_link_libraries(shapedb_mpi_cli PRIVATE shapedb_mpi CLI11::CLI11)
