find_package(GTest REQUIRED CONFIG)
find_package(OpenMesh REQUIRED CONFIG)
include(GoogleTest)

# The benchmark data folder, the one place outside the repository the tests read: $SHAPEDB_PSB
# at configure time (relative to the repository root), default ../shared/data/psb. Tests that
# need it skip when it is absent.
if(DEFINED ENV{SHAPEDB_PSB} AND NOT "$ENV{SHAPEDB_PSB}" STREQUAL "")
  set(SHAPEDB_PSB_DEFAULT "$ENV{SHAPEDB_PSB}")
else()
  set(SHAPEDB_PSB_DEFAULT "../shared/data/psb")
endif()
get_filename_component(SHAPEDB_PSB_DIR "${SHAPEDB_PSB_DEFAULT}" ABSOLUTE BASE_DIR "${CMAKE_SOURCE_DIR}")
set(SHAPEDB_TEST_DEFINES
  SHAPEDB_PSB_DIR="${SHAPEDB_PSB_DIR}"
  SHAPEDB_CLI_PATH="$<TARGET_FILE:shapedb_cli>"
  SHAPEDB_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

function(shapedb_test name)
  add_executable(${name} ${ARGN})
  # GCC 12 reports false -Wrestrict/-Wmaybe-uninitialized inside libstdc++ at -O2 in tests.
  target_compile_options(${name} PRIVATE ${SHAPEDB_WARNINGS} "$<$<CXX_COMPILER_ID:GNU>:-Wno-restrict;-Wno-maybe-uninitialized>")
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
  target_compile_definitions(${name} PRIVATE ${SHAPEDB_TEST_DEFINES})
  target_link_libraries(${name} PRIVATE GTest::gtest_main GTest::gmock ${SHAPEDB_ROCKSDB} CapnProto::capnp TBB::tbb)
  set_property(GLOBAL APPEND PROPERTY SHAPEDB_INTERNAL_USERS ${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

shapedb_test(engine_tests
  engine/mesh/text_scanner_test.cc
  engine/mesh/mesh_io_test.cc
  engine/mesh/mesh_errors_test.cc
  engine/mesh/mesh_stats_test.cc
  engine/mesh/assimp_reader_test.cc
  engine/classification/classification_test.cc
  engine/generator/procedural_test.cc
  engine/psb_mini_test.cc
  engine/openmesh_oracle_test.cc
  engine/descriptors/edt_test.cc
  engine/descriptors/spherical_harmonics_test.cc
  engine/descriptors/sampling_test.cc
  engine/descriptors/descriptors_test.cc
  engine/descriptors/pca_test.cc
  engine/eval/benchmark_test.cc
  engine/eval/eval_outputs_test.cc
  engine/eval/icon_test.cc
  engine/simplify/simplify_test.cc
  engine/distinction/distinction_test.cc
  engine/distinction/pseudo_classes_test.cc
  engine/pds/descriptor_distance_test.cc
  engine/pds/pds_test.cc
  engine/pds/ranking_test.cc
  engine/common/common_test.cc)
# Assimp's exporters write some of the scenes the Assimp reader tests read.
target_link_libraries(engine_tests PRIVATE OpenMeshTools OpenMeshCore assimp::assimp)
# They compute the bit-defined PDS descriptor distance as the engine does (engine/CMakeLists.txt).
set_source_files_properties(engine/pds/descriptor_distance_test.cc engine/pds/pds_test.cc engine/pds/ranking_test.cc PROPERTIES COMPILE_OPTIONS -ffp-contract=off)

shapedb_test(storage_tests
  storage/codec_test.cc
  storage/store_test.cc)

shapedb_test(api_tests
  api/status_test.cc
  api/database_test.cc
  api/database_model_test.cc
  api/database_concurrency_test.cc
  api/database_descriptors_test.cc
  api/database_distinction_test.cc
  api/database_query_test.cc
  api/database_maintenance_test.cc
  api/check_damage_test.cc
  api/checker_test.cc
  api/database_approximate_lists_test.cc
  api/eval_methods_test.cc
  api/feature_index_test.cc
  api/maintained_distinction_test.cc
  api/database_live_test.cc
  api/database_candidates_test.cc
  api/database_cross_validation_test.cc
  api/database_processes_test.cc
  api/applications_test.cc
  api/database_operations_test.cc
  api/import_bases_test.cc
  api/distinction_build_test.cc
  api/unsupervised_distinction_test.cc
  api/partly_labeled_test.cc
  tsan_environment.cc)
# The other processes of the many-processes tests.
add_executable(process_child api/process_child.cc)
target_include_directories(process_child PRIVATE ${CMAKE_SOURCE_DIR})
set_property(GLOBAL APPEND PROPERTY SHAPEDB_INTERNAL_USERS process_child)
target_compile_definitions(api_tests PRIVATE SHAPEDB_PROCESS_CHILD_PATH="$<TARGET_FILE:process_child>")
add_dependencies(api_tests process_child)
# Under ThreadSanitizer, the tests of readers beside a writer on their own (tests/run_reliability.sh
# tsan): compiling only these keeps the instrumented build short. Not registered with ctest:
# api_tests runs the same tests in the normal suite.
if(SHAPEDB_SANITIZE STREQUAL "thread")
  add_executable(concurrency_tests api/database_concurrency_test.cc api/database_query_test.cc
                 api/database_processes_test.cc tsan_environment.cc)
  target_include_directories(concurrency_tests PRIVATE ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
  target_compile_definitions(concurrency_tests PRIVATE ${SHAPEDB_TEST_DEFINES}
                             SHAPEDB_PROCESS_CHILD_PATH="$<TARGET_FILE:process_child>")
  set_property(GLOBAL APPEND PROPERTY SHAPEDB_INTERNAL_USERS concurrency_tests)
  target_link_libraries(concurrency_tests PRIVATE GTest::gtest_main GTest::gmock ${SHAPEDB_ROCKSDB}
                        CapnProto::capnp TBB::tbb)
  add_dependencies(concurrency_tests process_child)
endif()

shapedb_test(index_tests index/nearest_index_test.cc index/rlist_maintainer_test.cc index/candidate_index_test.cc
  index/approximate_lists_test.cc)

shapedb_test(fault_injection_tests api/fault_injection_test.cc storage/fault_fs.cc)

add_executable(crash_child crash/crash_child.cc)
target_include_directories(crash_child PRIVATE ${CMAKE_SOURCE_DIR})
set_property(GLOBAL APPEND PROPERTY SHAPEDB_INTERNAL_USERS crash_child)
shapedb_test(crash_tests crash/kill_test.cc)
target_compile_definitions(crash_tests PRIVATE SHAPEDB_CRASH_CHILD_PATH="$<TARGET_FILE:crash_child>")
add_dependencies(crash_tests crash_child)

shapedb_test(fuzz_corpus_tests fuzz/corpus_replay_test.cc fuzz/fuzz_targets.cc fuzz/server_fuzz_target.cc)
target_link_libraries(fuzz_corpus_tests PRIVATE shapedb_server)

shapedb_test(server_tests server/server_test.cc server/http_server_test.cc server/http_request_test.cc
             frontend/params_test.cc frontend/contract_test.cc)
target_link_libraries(server_tests PRIVATE shapedb_server PkgConfig::HTTPLIB CLI11::CLI11)

# The web page in headless Chromium (tests/web/page_test.mjs; skipped without node,
# puppeteer-core or chromium).
find_program(SHAPEDB_NODE node)
if(SHAPEDB_NODE)
  add_test(NAME web_page COMMAND ${SHAPEDB_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/web/page_test.mjs
           $<TARGET_FILE:shapedb_cli> ${CMAKE_BINARY_DIR}/web-test)
  set_tests_properties(web_page PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
endif()

shapedb_test(cli_tests cli/cli_test.cc)
add_dependencies(cli_tests shapedb_cli process_child)
target_compile_definitions(cli_tests PRIVATE SHAPEDB_PROCESS_CHILD_PATH="$<TARGET_FILE:process_child>")

# docs/cli.md is generated from the help (scripts/cli_reference.sh); this fails with a diff when
# the help has changed and the reference was not regenerated.
add_test(NAME cli_reference_up_to_date
  COMMAND bash ${CMAKE_SOURCE_DIR}/scripts/cli_reference.sh --check $<TARGET_FILE_DIR:shapedb_cli>)
set_tests_properties(cli_reference_up_to_date PROPERTIES TIMEOUT 60)

# Which folder may include which (engine/ below storage/ and index/, those below api/, the front
# ends on the public headers only, mpi/ on those and the shard seam): tests/layering_test.py.
find_program(SHAPEDB_PYTHON3 NAMES python3 REQUIRED)
add_test(NAME layering COMMAND ${SHAPEDB_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/layering_test.py)
set_tests_properties(layering PROPERTIES TIMEOUT 60)

# Installs the package into a scratch prefix and builds a consumer and examples/cpp against it,
# running both. Skipped in sanitizer builds, whose library needs the sanitizer runtime linked
# into every program.
if(NOT SHAPEDB_SANITIZE)
add_test(NAME install_consumer
  COMMAND ${CMAKE_COMMAND}
    -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DBINARY_DIR=${CMAKE_BINARY_DIR}
    -DWORK_DIR=${CMAKE_BINARY_DIR}/install-test -DMPIEXEC=${MPIEXEC_EXECUTABLE}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/install/run_install_test.cmake)
set_tests_properties(install_consumer PROPERTIES TIMEOUT 600)
endif()

# libFuzzer harnesses (clang only: configure with CC=clang CXX=clang++ -DSHAPEDB_FUZZ=ON, which
# also instruments the library; see tests/fuzz/run_fuzzers.sh).
if(SHAPEDB_FUZZ)
  # assimp_fuzzer is run only by the long form of tests/run_reliability.sh (see there).
  foreach(target mesh cla records assimp)
    add_executable(${target}_fuzzer fuzz/${target}_fuzzer.cc fuzz/fuzz_targets.cc)
    target_include_directories(${target}_fuzzer PRIVATE ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
    target_compile_options(${target}_fuzzer PRIVATE -fsanitize=fuzzer)
    target_link_options(${target}_fuzzer PRIVATE -fsanitize=fuzzer)
    target_link_libraries(${target}_fuzzer PRIVATE CapnProto::capnp)
    set_property(GLOBAL APPEND PROPERTY SHAPEDB_INTERNAL_USERS ${target}_fuzzer)
  endforeach()
  add_executable(server_fuzzer fuzz/server_fuzzer.cc fuzz/server_fuzz_target.cc)
  target_include_directories(server_fuzzer PRIVATE ${CMAKE_SOURCE_DIR})
  target_compile_options(server_fuzzer PRIVATE -fsanitize=fuzzer)
  target_link_options(server_fuzzer PRIVATE -fsanitize=fuzzer)
  target_link_libraries(server_fuzzer PRIVATE shapedb_server)
  set_property(GLOBAL APPEND PROPERTY SHAPEDB_INTERNAL_USERS server_fuzzer)
endif()

# The Python bindings (python/): their pytest suite, the example examples/python/tour.py and
# an install into a scratch prefix, each run by the interpreter the module was built for.
# Skipped (with a message) where the module, pytest or matplotlib is missing.
if(TARGET shapedb_python)
  set(SHAPEDB_PYTHON_TEST_ENV "PYTHONPATH=${CMAKE_BINARY_DIR}/python" "PYTHONDONTWRITEBYTECODE=1"
      "SHAPEDB_CLI=$<TARGET_FILE:shapedb_cli>")
  execute_process(COMMAND ${SHAPEDB_PYTHON_INTERPRETER} -c "import numpy, pytest"
                  RESULT_VARIABLE SHAPEDB_HAVE_PYTEST OUTPUT_QUIET ERROR_QUIET)
  if(SHAPEDB_HAVE_PYTEST EQUAL 0)
    add_test(NAME python_bindings
      COMMAND ${SHAPEDB_PYTHON_INTERPRETER} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python
      WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
    set_tests_properties(python_bindings PROPERTIES ENVIRONMENT "${SHAPEDB_PYTHON_TEST_ENV}" TIMEOUT 300)
  else()
    message(STATUS "Python bindings: ${SHAPEDB_PYTHON_INTERPRETER} lacks numpy or pytest; the python_bindings test is off")
  endif()
  execute_process(COMMAND ${SHAPEDB_PYTHON_INTERPRETER} -c "import numpy, matplotlib"
                  RESULT_VARIABLE SHAPEDB_HAVE_MATPLOTLIB OUTPUT_QUIET ERROR_QUIET)
  if(SHAPEDB_HAVE_MATPLOTLIB EQUAL 0)
    add_test(NAME python_tour
      COMMAND ${CMAKE_COMMAND} -DPYTHON=${SHAPEDB_PYTHON_INTERPRETER}
              -DSCRIPT=${CMAKE_SOURCE_DIR}/examples/python/tour.py -DOUT=${CMAKE_BINARY_DIR}/python-tour
              -P ${CMAKE_CURRENT_SOURCE_DIR}/python/run_tour.cmake)
    set_tests_properties(python_tour PROPERTIES ENVIRONMENT "${SHAPEDB_PYTHON_TEST_ENV}" TIMEOUT 300)
  else()
    message(STATUS "Python bindings: ${SHAPEDB_PYTHON_INTERPRETER} lacks numpy or matplotlib; the python_tour test is off")
  endif()
  if(NOT SHAPEDB_SANITIZE)
    add_test(NAME python_install
      COMMAND ${CMAKE_COMMAND} -DPYTHON=${SHAPEDB_PYTHON_INTERPRETER} -DBINARY_DIR=${CMAKE_BINARY_DIR}
              -DWORK_DIR=${CMAKE_BINARY_DIR}/python-install-test -DPYTHON_DIR=${SHAPEDB_PYTHON_INSTALL_DIR}
              -P ${CMAKE_CURRENT_SOURCE_DIR}/python/run_install_test.cmake)
    set_tests_properties(python_install PROPERTIES TIMEOUT 300)
    # The wheel and `pip install .` (pyproject.toml), from this build tree; where venv or
    # pip is missing (Debian's python3-venv, python3-pip) the test is off.
    execute_process(COMMAND ${SHAPEDB_PYTHON_INTERPRETER} -c "import venv, ensurepip, setuptools, wheel"
                    RESULT_VARIABLE SHAPEDB_HAVE_PIP OUTPUT_QUIET ERROR_QUIET)
    if(SHAPEDB_HAVE_PIP EQUAL 0 AND BUILD_SHARED_LIBS)
      add_test(NAME python_wheel
        COMMAND ${CMAKE_COMMAND} -DPYTHON=${SHAPEDB_PYTHON_INTERPRETER} -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
                -DBINARY_DIR=${CMAKE_BINARY_DIR} -DWORK_DIR=${CMAKE_BINARY_DIR}/python-wheel-test
                -P ${CMAKE_CURRENT_SOURCE_DIR}/python/run_wheel_test.cmake)
      set_tests_properties(python_wheel PROPERTIES TIMEOUT 300 DEPENDS python_install)
    else()
      message(STATUS "Python bindings: no venv/pip/setuptools/wheel for ${SHAPEDB_PYTHON_INTERPRETER}, or a static build: the python_wheel test is off")
    endif()
  endif()
endif()

# Sharded databases against one database (issue 35), built with shapedb-mpi only.
# mpi_shard_tests runs under mpirun (rank 0 runs the tests through the public Database
# interface, the other ranks serve its calls) on 1, 2 and 3 ranks: one suite whose every test
# must hold whatever the number of shards. mpi_cli_tests drives shapedb-mpi as a user would.
if(TARGET shapedb_mpi_cli)
  add_executable(mpi_shard_tests mpi/sharded_test.cc)
  add_executable(mpi_cli_tests mpi/sharded_cli_test.cc)
  foreach(t mpi_shard_tests mpi_cli_tests)
    target_compile_options(${t} PRIVATE ${SHAPEDB_WARNINGS} "$<$<CXX_COMPILER_ID:GNU>:-Wno-restrict;-Wno-maybe-uninitialized>")
    target_include_directories(${t} PRIVATE ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
    target_compile_definitions(${t} PRIVATE ${SHAPEDB_TEST_DEFINES} SHAPEDB_MPIEXEC="${MPIEXEC_EXECUTABLE}"
                               SHAPEDB_MPI_CLI_PATH="$<TARGET_FILE:shapedb_mpi_cli>")
    target_link_libraries(${t} PRIVATE shapedb_mpi GTest::gtest GTest::gmock ${SHAPEDB_ROCKSDB} CapnProto::capnp
                          TBB::tbb nlohmann_json::nlohmann_json)
    set_property(GLOBAL APPEND PROPERTY SHAPEDB_INTERNAL_USERS ${t})
  endforeach()
  target_link_libraries(mpi_cli_tests PRIVATE GTest::gtest_main PkgConfig::HTTPLIB)
  add_dependencies(mpi_cli_tests shapedb_mpi_cli shapedb_cli)
  foreach(ranks 1 2 3)
    add_test(NAME mpi_shards_${ranks}
             COMMAND ${CMAKE_COMMAND} -E env OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
                     ${MPIEXEC_EXECUTABLE} --oversubscribe -np ${ranks} $<TARGET_FILE:mpi_shard_tests>)
    set_tests_properties(mpi_shards_${ranks} PROPERTIES TIMEOUT 900)
  endforeach()
  gtest_discover_tests(mpi_cli_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endif()
