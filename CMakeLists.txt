cmake_minimum_required(VERSION 3.25)
# C is required: CapnProto's CMake config probes libatomic with a C compiler.
project(shapedb VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(BUILD_SHARED_LIBS "Build libshapedb as a shared library" ON)
option(SHAPEDB_BUILD_TESTS "Build the GoogleTest suites" ON)
option(SHAPEDB_BUILD_BENCH "Build the benchmarks under bench/" ON)
option(SHAPEDB_FUZZ "Build the libFuzzer harnesses (clang; instruments everything for coverage, ASan and UBSan)" OFF)
# Compile everything for the build machine's CPU. Off by default: Eigen matrices cross the
# public API and Eigen allocates them differently under AVX/AVX-512, so a consumer must then
# be compiled with the same -march. The hot sampling loop is dispatched to AVX2/FMA at run
# time either way.
option(SHAPEDB_NATIVE "Compile for the build machine's CPU (-march=native)" OFF)
set(SHAPEDB_SANITIZE "" CACHE STRING "Sanitizer: address, thread or undefined (empty for none)")

if(SHAPEDB_SANITIZE)
  if(NOT SHAPEDB_SANITIZE MATCHES "^(address|thread|undefined)$")
    message(FATAL_ERROR "SHAPEDB_SANITIZE must be address, thread or undefined, not '${SHAPEDB_SANITIZE}'")
  endif()
  add_compile_options(-fsanitize=${SHAPEDB_SANITIZE} -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=${SHAPEDB_SANITIZE})
  if(SHAPEDB_SANITIZE STREQUAL "undefined")
    add_compile_options(-fno-sanitize-recover=undefined)
  endif()
endif()

if(SHAPEDB_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "SHAPEDB_FUZZ needs clang (CC=clang CXX=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

include(CheckCXXCompilerFlag)
if(SHAPEDB_NATIVE)
  check_cxx_compiler_flag(-march=native SHAPEDB_HAS_MARCH_NATIVE)
  if(SHAPEDB_HAS_MARCH_NATIVE)
    add_compile_options(-march=native)
  endif()
endif()

include(GNUInstallDirs)

find_package(RocksDB 7 REQUIRED CONFIG)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(CapnProto REQUIRED CONFIG)
find_package(TBB REQUIRED CONFIG)
find_package(CLI11 REQUIRED CONFIG)
find_package(nlohmann_json REQUIRED CONFIG)
find_package(Threads REQUIRED)
find_package(PNG REQUIRED)

# Warnings for our own targets only (generated Cap'n Proto code is not ours to fix).
set(SHAPEDB_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wconversion -Wno-sign-conversion
  -Wno-missing-field-initializers  # designated initializers of Options structs rely on defaults
  $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)  # GCC 12: false positives inside Eigen's AVX-512 code

# ---- the library ----------------------------------------------------------
add_library(shapedb)
add_library(shapedb::shapedb ALIAS shapedb)
set_target_properties(shapedb PROPERTIES
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  OUTPUT_NAME shapedb)
target_compile_options(shapedb PRIVATE ${SHAPEDB_WARNINGS})
# Catch missing symbols when the library is linked, not when a consumer is.
if(BUILD_SHARED_LIBS AND NOT SHAPEDB_SANITIZE AND NOT SHAPEDB_FUZZ)
  target_link_options(shapedb PRIVATE -Wl,--no-undefined)
endif()
target_include_directories(shapedb
  PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/api/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE
    ${CMAKE_CURRENT_SOURCE_DIR}
    ${CMAKE_CURRENT_BINARY_DIR}/generated)
# The rocksdb shared library: Debian's static archive is not built for linking into a .so.
if(TARGET RocksDB::rocksdb-shared AND BUILD_SHARED_LIBS)
  set(SHAPEDB_ROCKSDB RocksDB::rocksdb-shared)
else()
  set(SHAPEDB_ROCKSDB RocksDB::rocksdb)
endif()
target_link_libraries(shapedb
  PUBLIC Eigen3::Eigen
  PRIVATE ${SHAPEDB_ROCKSDB} CapnProto::capnp TBB::tbb Threads::Threads PNG::PNG)

target_compile_definitions(shapedb PRIVATE SHAPEDB_VERSION_STRING="${PROJECT_VERSION}")
# Cap'n Proto code is generated here (custom commands must live in the target's directory)
# into the build tree, where only storage/ includes it.
set(CAPNPC_SRC_PREFIX ${CMAKE_CURRENT_SOURCE_DIR}/storage/schema)
set(CAPNPC_OUTPUT_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated/storage/schema)
file(MAKE_DIRECTORY ${CAPNPC_OUTPUT_DIR})
capnp_generate_cpp(SHAPEDB_CAPNP_SRCS SHAPEDB_CAPNP_HDRS storage/schema/records.capnp)
target_sources(shapedb PRIVATE ${SHAPEDB_CAPNP_SRCS})
add_subdirectory(api)
add_subdirectory(engine)
add_subdirectory(storage)
add_subdirectory(index)

# ---- the command line -----------------------------------------------------
add_executable(shapedb_cli)
set_target_properties(shapedb_cli PROPERTIES OUTPUT_NAME shapedb)
target_compile_options(shapedb_cli PRIVATE ${SHAPEDB_WARNINGS})
target_link_libraries(shapedb_cli PRIVATE shapedb CLI11::CLI11 nlohmann_json::nlohmann_json)
add_subdirectory(cli)

# ---- tests and benchmarks -------------------------------------------------
if(SHAPEDB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SHAPEDB_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# ---- installation: headers, library, CMake package and pkg-config ----------
include(CMakePackageConfigHelpers)
install(TARGETS shapedb shapedb_cli EXPORT shapedbTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY api/include/shapedb DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT shapedbTargets NAMESPACE shapedb::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/shapedb)
configure_package_config_file(cmake/shapedbConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/shapedbConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/shapedb)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/shapedbConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/shapedbConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/shapedbConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/shapedb)
file(RELATIVE_PATH SHAPEDB_PC_RELATIVE_PREFIX "${CMAKE_INSTALL_FULL_LIBDIR}/pkgconfig" "${CMAKE_INSTALL_PREFIX}")
configure_file(cmake/shapedb.pc.in ${CMAKE_CURRENT_BINARY_DIR}/shapedb.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/shapedb.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
