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
option(SHAPEDB_BUILD_PYTHON "Build the Python bindings under python/ (skipped without pybind11)" ON)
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
find_package(OpenMesh REQUIRED CONFIG)  # half-edge meshes and the Decimater (engine/simplify)
find_package(assimp CONFIG REQUIRED)    # glTF, 3MF, COLLADA and FBX import (engine/mesh/read_assimp.cc)
# hnswlib (header-only, no CMake config): the HNSW graph of approximate lists (index/approximate_lists.h).
find_path(HNSWLIB_INCLUDE_DIR hnswlib/hnswlib.h REQUIRED)

# Warnings for our own targets only (generated Cap'n Proto code is not ours to fix).
set(SHAPEDB_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wconversion -Wno-sign-conversion
  -Wno-missing-field-initializers  # designated initializers of Options structs rely on defaults
  $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)  # GCC 12: false positives inside Eigen's AVX-512 code

# ---- the library ----------------------------------------------------------
# Four layers, each an object library compiled once and linked into libshapedb, whose link
# dependencies are the only arrows allowed between them (tests/layering_test.py checks the
# includes follow them):
#   shapedb_engine   pure computation                     -> nothing
#   shapedb_storage  RocksDB, Cap'n Proto schemas, codecs  -> engine
#   shapedb_index    in-memory indexes                     -> engine
#   shapedb_api      the Database facade, the shard seam   -> engine, storage, index
# The rocksdb shared library: Debian's static archive is not built for linking into a .so.
if(TARGET RocksDB::rocksdb-shared AND BUILD_SHARED_LIBS)
  set(SHAPEDB_ROCKSDB RocksDB::rocksdb-shared)
else()
  set(SHAPEDB_ROCKSDB RocksDB::rocksdb)
endif()
foreach(layer engine storage index api)
  add_library(shapedb_${layer} OBJECT)
  # Only the public API and the shard seam leave libshapedb (shapedb/export.h).
  set_target_properties(shapedb_${layer} PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  target_compile_options(shapedb_${layer} PRIVATE ${SHAPEDB_WARNINGS})
  target_include_directories(shapedb_${layer}
    PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/api/include>
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/generated)
  target_link_libraries(shapedb_${layer} PUBLIC Eigen3::Eigen)
endforeach()
target_link_libraries(shapedb_engine PRIVATE TBB::tbb Threads::Threads PNG::PNG OpenMeshTools OpenMeshCore assimp::assimp)
target_link_libraries(shapedb_storage PUBLIC shapedb_engine PRIVATE ${SHAPEDB_ROCKSDB} CapnProto::capnp)
target_link_libraries(shapedb_index PUBLIC shapedb_engine PRIVATE TBB::tbb)
target_include_directories(shapedb_index SYSTEM PRIVATE ${HNSWLIB_INCLUDE_DIR})
target_link_libraries(shapedb_api PUBLIC shapedb_engine shapedb_storage shapedb_index
                      PRIVATE ${SHAPEDB_ROCKSDB} CapnProto::capnp TBB::tbb Threads::Threads)
target_compile_definitions(shapedb_api PRIVATE SHAPEDB_VERSION_STRING="${PROJECT_VERSION}")

add_library(shapedb)
add_library(shapedb::shapedb ALIAS shapedb)
set_target_properties(shapedb PROPERTIES
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  OUTPUT_NAME shapedb)
# Catch missing symbols when the library is linked, not when a consumer is.
if(BUILD_SHARED_LIBS AND NOT SHAPEDB_SANITIZE AND NOT SHAPEDB_FUZZ)
  target_link_options(shapedb PRIVATE -Wl,--no-undefined)
endif()
target_include_directories(shapedb
  PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/api/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(shapedb
  PUBLIC Eigen3::Eigen
  PRIVATE shapedb_engine shapedb_storage shapedb_index shapedb_api
          ${SHAPEDB_ROCKSDB} CapnProto::capnp TBB::tbb Threads::Threads PNG::PNG OpenMeshTools OpenMeshCore
          assimp::assimp)
# The same objects as one static archive, internals visible: what the tests and benches link
# (they test the layers beneath the API), appended last to their link lines so that the static
# front ends before it resolve against it.
add_library(shapedb_internal STATIC)
target_include_directories(shapedb_internal INTERFACE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(shapedb_internal
  PUBLIC shapedb_engine shapedb_storage shapedb_index shapedb_api Eigen3::Eigen
         ${SHAPEDB_ROCKSDB} CapnProto::capnp TBB::tbb Threads::Threads PNG::PNG OpenMeshTools OpenMeshCore
         assimp::assimp)
# The public headers alone, for the static front ends: the program that links them chooses the
# library (libshapedb, or shapedb_internal in tests).
add_library(shapedb_headers INTERFACE)
target_include_directories(shapedb_headers INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/api/include)
target_link_libraries(shapedb_headers INTERFACE Eigen3::Eigen)
# Cap'n Proto code is generated here (custom commands must live in the target's directory)
# into the build tree, where only storage/ includes it.
set(CAPNPC_SRC_PREFIX ${CMAKE_CURRENT_SOURCE_DIR}/storage/schema)
set(CAPNPC_OUTPUT_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated/storage/schema)
file(MAKE_DIRECTORY ${CAPNPC_OUTPUT_DIR})
capnp_generate_cpp(SHAPEDB_CAPNP_SRCS SHAPEDB_CAPNP_HDRS storage/schema/records.capnp)
target_sources(shapedb_storage PRIVATE ${SHAPEDB_CAPNP_SRCS})
add_subdirectory(api)
add_subdirectory(engine)
add_subdirectory(storage)
add_subdirectory(index)

# ---- front ends: shared JSON, the server, the command line -----------------
# What the command line and the server print (JSON of the API's values), defined once.
add_library(shapedb_frontend STATIC frontend/json.cc frontend/params.cc)
target_compile_options(shapedb_frontend PRIVATE ${SHAPEDB_WARNINGS})
target_include_directories(shapedb_frontend PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(shapedb_frontend PUBLIC shapedb_headers nlohmann_json::nlohmann_json)

# shapedb serve: routes over the public API behind cpp-httplib (Debian builds it as a library).
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
# The connection layer is Boost.Beast on Boost.Asio (header-only; Debian libboost-dev): an event
# loop with per-connection deadlines and body limits, which cpp-httplib's blocking thread per
# connection has not (server/http_server.h). cpp-httplib stays the tests' and benches' client.
find_package(Boost 1.74 REQUIRED)
add_library(shapedb_server STATIC server/routes.cc server/http_request.cc server/http_server.cc)
target_compile_options(shapedb_server PRIVATE ${SHAPEDB_WARNINGS})
target_compile_definitions(shapedb_server PRIVATE BOOST_ASIO_NO_DEPRECATED BOOST_BEAST_USE_STD_STRING_VIEW)
target_link_libraries(shapedb_server PUBLIC shapedb_frontend PRIVATE Boost::headers Threads::Threads)

add_executable(shapedb_cli)
set_target_properties(shapedb_cli PROPERTIES OUTPUT_NAME shapedb)
target_compile_options(shapedb_cli PRIVATE ${SHAPEDB_WARNINGS})
set(SHAPEDB_WEB_DIR ${CMAKE_BINARY_DIR}/web)
add_subdirectory(cli)
target_link_libraries(shapedb_cli PRIVATE shapedb)

# shapedb-mpi: sharded databases under MPI (Debian: libopenmpi-dev, openmpi-bin); skipped
# without MPI, as are its tests.
option(SHAPEDB_BUILD_MPI "Build shapedb-mpi under mpi/ (skipped without MPI)" ON)
if(SHAPEDB_BUILD_MPI)
  find_package(MPI COMPONENTS CXX)
  if(MPI_CXX_FOUND)
    add_subdirectory(mpi)
  else()
    message(STATUS "MPI not found: shapedb-mpi and its tests are not built")
  endif()
endif()

# The web page of shapedb serve, with three.js from npm (package.json; `npm ci`) bundled next
# to it at build time: the page loads nothing from other sites.
set(SHAPEDB_THREE_DIR ${CMAKE_SOURCE_DIR}/node_modules/three)
file(GLOB SHAPEDB_WEB_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/server/web/*)
set(SHAPEDB_WEB_COMMANDS
  COMMAND ${CMAKE_COMMAND} -E make_directory ${SHAPEDB_WEB_DIR}
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${SHAPEDB_WEB_SOURCES} ${SHAPEDB_WEB_DIR})
if(EXISTS ${SHAPEDB_THREE_DIR}/build/three.module.js)
  set(SHAPEDB_THREE_ADDONS ${SHAPEDB_THREE_DIR}/examples/jsm)
  list(APPEND SHAPEDB_WEB_COMMANDS
    COMMAND ${CMAKE_COMMAND} -E make_directory ${SHAPEDB_WEB_DIR}/vendor/three/addons/controls
            ${SHAPEDB_WEB_DIR}/vendor/three/addons/loaders
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${SHAPEDB_THREE_DIR}/build/three.module.js
            ${SHAPEDB_THREE_DIR}/LICENSE ${SHAPEDB_WEB_DIR}/vendor/three/
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${SHAPEDB_THREE_ADDONS}/controls/OrbitControls.js
            ${SHAPEDB_WEB_DIR}/vendor/three/addons/controls/
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${SHAPEDB_THREE_ADDONS}/loaders/PLYLoader.js
            ${SHAPEDB_THREE_ADDONS}/loaders/STLLoader.js ${SHAPEDB_THREE_ADDONS}/loaders/OBJLoader.js
            ${SHAPEDB_WEB_DIR}/vendor/three/addons/loaders/)
else()
  message(STATUS "three.js is not in node_modules (run npm ci): the web page's 3D viewer will be off")
endif()
add_custom_target(shapedb_web ALL ${SHAPEDB_WEB_COMMANDS} COMMENT "Copying the web page")
add_dependencies(shapedb_cli shapedb_web)

# ---- Python bindings (python/README.md) -------------------------------------
if(SHAPEDB_BUILD_PYTHON)
  add_subdirectory(python)
endif()

# ---- tests and benchmarks -------------------------------------------------
if(SHAPEDB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SHAPEDB_BUILD_BENCH)
  add_subdirectory(bench)
endif()
# The tests and benches link the layers beneath the API (shapedb_internal), last on their link
# lines, so that the static front ends before it resolve against it.
get_property(SHAPEDB_INTERNAL_USERS GLOBAL PROPERTY SHAPEDB_INTERNAL_USERS)
foreach(user IN LISTS SHAPEDB_INTERNAL_USERS)
  target_link_libraries(${user} PRIVATE shapedb_internal)
endforeach()

# ---- installation: headers, library, programs, CMake package and pkg-config --
include(CMakePackageConfigHelpers)
# The installed programs find libshapedb relative to themselves, wherever the prefix is
# (`cmake --install --prefix P` moves both); the build tree's keep their build RPATH.
file(RELATIVE_PATH SHAPEDB_BIN_TO_LIB "${CMAKE_INSTALL_FULL_BINDIR}" "${CMAKE_INSTALL_FULL_LIBDIR}")
set(SHAPEDB_PROGRAM_INSTALL_RPATH "$ORIGIN/${SHAPEDB_BIN_TO_LIB}")
set_target_properties(shapedb_cli PROPERTIES INSTALL_RPATH "${SHAPEDB_PROGRAM_INSTALL_RPATH}")
if(TARGET shapedb_mpi_cli)
  set_target_properties(shapedb_mpi_cli PROPERTIES INSTALL_RPATH "${SHAPEDB_PROGRAM_INSTALL_RPATH}")
  install(TARGETS shapedb_mpi_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
install(TARGETS shapedb shapedb_cli EXPORT shapedbTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY api/include/shapedb DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${SHAPEDB_WEB_DIR}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/shapedb/web)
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
