# Installs shapedb into a scratch prefix and imports the installed Python package from there
# with a clean environment: the module must come from the prefix and find the prefix's
# libshapedb through its RPATH.
# -DPYTHON=<interpreter> -DBINARY_DIR=<build> -DWORK_DIR=<scratch> -DPYTHON_DIR=<dir under the prefix>
file(REMOVE_RECURSE "${WORK_DIR}")
set(PREFIX "${WORK_DIR}/prefix")
execute_process(COMMAND ${CMAKE_COMMAND} --install "${BINARY_DIR}" --prefix "${PREFIX}"
                RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "install failed (${rc}): ${err}")
endif()
if(IS_ABSOLUTE "${PYTHON_DIR}")
  message(STATUS "the package installs to an absolute path (${PYTHON_DIR}); nothing to check in a scratch prefix")
  return()
endif()
set(SITE "${PREFIX}/${PYTHON_DIR}")
if(NOT EXISTS "${SITE}/shapedb/__init__.py")
  message(FATAL_ERROR "install is missing ${SITE}/shapedb/__init__.py")
endif()
set(CHECK [=[
import os, sys
import shapedb, shapedb._shapedb as ext
prefix = os.path.realpath(sys.argv[1])
assert os.path.realpath(shapedb.__file__).startswith(prefix), shapedb.__file__
libs = {line.split()[-1] for line in open("/proc/self/maps") if "libshapedb" in line}
assert libs and all(os.path.realpath(l).startswith(prefix) for l in libs), libs
V, F = shapedb.generate_shape("chair", seed=1)
print("installed shapedb", shapedb.__version__, "from", os.path.dirname(shapedb.__file__), "with", *libs)
]=])
execute_process(COMMAND ${CMAKE_COMMAND} -E env --unset=LD_LIBRARY_PATH --unset=PYTHONHOME "PYTHONPATH=${SITE}"
                PYTHONDONTWRITEBYTECODE=1 ${PYTHON} -c "${CHECK}" "${PREFIX}"
                WORKING_DIRECTORY "${WORK_DIR}" RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message(STATUS "${out}")
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "importing the installed package failed (${rc}):\n${err}")
endif()
