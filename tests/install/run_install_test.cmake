# Installs shapedb into a scratch prefix, then builds and runs a tiny consumer against it,
# once through find_package(shapedb) and once through pkg-config, and the C++ tour of
# examples/cpp (find_package) on a small collection; then the installed programs themselves
# (tests/install/installed_programs.sh).
file(REMOVE_RECURSE "${WORK_DIR}")
set(PREFIX "${WORK_DIR}/prefix")

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "command failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
endfunction()

run(${CMAKE_COMMAND} --install "${BINARY_DIR}" --prefix "${PREFIX}")
foreach(f include/shapedb/database.h include/shapedb/status.h lib/cmake/shapedb/shapedbConfig.cmake
          lib/pkgconfig/shapedb.pc bin/shapedb share/shapedb/web/index.html)
  if(NOT EXISTS "${PREFIX}/${f}")
    message(FATAL_ERROR "install is missing ${f}")
  endif()
endforeach()

# 1. CMake package
run(${CMAKE_COMMAND} -S "${SOURCE_DIR}/tests/install/consumer" -B "${WORK_DIR}/build"
    "-DCMAKE_PREFIX_PATH=${PREFIX}" -DCMAKE_BUILD_TYPE=Release)
run(${CMAKE_COMMAND} --build "${WORK_DIR}/build")
run("${WORK_DIR}/build/consumer" "${WORK_DIR}/db-cmake")

# 2. pkg-config
execute_process(COMMAND ${CMAKE_COMMAND} -E env "PKG_CONFIG_PATH=${PREFIX}/lib/pkgconfig"
                pkg-config --cflags --libs shapedb
                OUTPUT_VARIABLE flags RESULT_VARIABLE rc OUTPUT_STRIP_TRAILING_WHITESPACE)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "pkg-config cannot find shapedb")
endif()
separate_arguments(flags UNIX_COMMAND "${flags}")
run(c++ -std=c++20 "${SOURCE_DIR}/tests/install/consumer/consumer.cc" ${flags}
    "-Wl,-rpath,${PREFIX}/lib" -o "${WORK_DIR}/consumer-pc")
run("${WORK_DIR}/consumer-pc" "${WORK_DIR}/db-pc")

# 3. The C++ tour of examples/cpp, as a user builds it; --quick keeps it to seconds.
run(${CMAKE_COMMAND} -S "${SOURCE_DIR}/examples/cpp" -B "${WORK_DIR}/tour-build"
    "-DCMAKE_PREFIX_PATH=${PREFIX}" -DCMAKE_BUILD_TYPE=Release)
run(${CMAKE_COMMAND} --build "${WORK_DIR}/tour-build")
execute_process(COMMAND "${WORK_DIR}/tour-build/tour" --quick "${WORK_DIR}/tour"
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message(STATUS "examples/cpp tour:\n${out}")
if(NOT rc EQUAL 0 OR NOT EXISTS "${WORK_DIR}/tour/heatmap.ply" OR NOT out MATCHES "7\\. wrote the distinction")
  message(FATAL_ERROR "examples/cpp tour failed (${rc}):\n${out}\n${err}")
endif()
# 4. The installed programs, from the prefix, with nothing of the build tree on their paths.
execute_process(COMMAND bash "${SOURCE_DIR}/tests/install/installed_programs.sh" "${PREFIX}"
                        "${WORK_DIR}/programs" "${MPIEXEC}"
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message(STATUS "installed programs:\n${out}")
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "the installed programs failed (${rc}):\n${out}\n${err}")
endif()
message(STATUS "install test passed")
