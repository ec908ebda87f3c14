# The Python package as pip users get it (pyproject.toml, setup.py): one wheel built from the
# existing build tree (SHAPEDB_BUILD_DIR: no second build), installed into a fresh venv and
# used there with nothing of the build tree on its paths; and `pip install
# --no-build-isolation .` into another venv. No package index is reached (--no-index).
# -DPYTHON=<interpreter> -DSOURCE_DIR=<repository> -DBINARY_DIR=<build> -DWORK_DIR=<scratch>
file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}")

function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err
                  WORKING_DIRECTORY "${WORK_DIR}")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc}):\n${out}\n${err}")
  endif()
  set(OUT "${out}" PARENT_SCOPE)
endfunction()

foreach(venv wheel-venv source-venv)
  run("making ${venv}" ${PYTHON} -m venv --system-site-packages "${WORK_DIR}/${venv}")
endforeach()
set(ENV{SHAPEDB_BUILD_DIR} "${BINARY_DIR}")
set(ENV{PIP_NO_INDEX} "1")
set(ENV{PIP_DISABLE_PIP_VERSION_CHECK} "1")

string(TIMESTAMP start "%s")
run("pip wheel" "${WORK_DIR}/wheel-venv/bin/python" -m pip wheel --no-build-isolation --no-deps
    -w "${WORK_DIR}/dist" "${SOURCE_DIR}")
string(TIMESTAMP stop "%s")
math(EXPR seconds "${stop} - ${start}")
file(GLOB wheels "${WORK_DIR}/dist/shapedb-*.whl")
list(LENGTH wheels count)
if(NOT count EQUAL 1)
  message(FATAL_ERROR "expected one wheel in ${WORK_DIR}/dist, found: ${wheels}")
endif()
message(STATUS "built ${wheels} in ${seconds} s from the build tree")
run("installing the wheel" "${WORK_DIR}/wheel-venv/bin/python" -m pip install --no-deps "${wheels}")
run("pip install ." "${WORK_DIR}/source-venv/bin/python" -m pip install --no-build-isolation --no-deps "${SOURCE_DIR}")

set(CHECK [=[
import os, sys, tempfile
import shapedb
venv = os.path.realpath(sys.argv[1])
assert os.path.realpath(shapedb.__file__).startswith(venv), shapedb.__file__
libs = {line.split()[-1] for line in open("/proc/self/maps") if "libshapedb" in line}
assert libs and all(os.path.realpath(l).startswith(venv) for l in libs), libs
with tempfile.TemporaryDirectory() as d:
    with shapedb.Database.open(os.path.join(d, "db"), points=16, scales=[2.0]) as db:
        for i, cls in enumerate(["chair", "chair", "table", "table"]):
            V, F = shapedb.generate_shape(cls, seed=i)
            db.insert(V, F, name="m%d" % i, class_=cls, create_class=True)
        db.build(max_fsd_fit_rows=64)
        best = db.query(db.find("m0"), top=1)[0]
        assert best.name == "m1", best
print("shapedb", shapedb.__version__, "from", os.path.dirname(shapedb.__file__), "with", *libs)
]=])
foreach(venv wheel-venv source-venv)
  # Away from the build tree: another working folder, no PYTHONPATH, no LD_LIBRARY_PATH.
  run("using the package of ${venv}" ${CMAKE_COMMAND} -E env --unset=PYTHONPATH --unset=LD_LIBRARY_PATH
      --unset=PYTHONHOME "${WORK_DIR}/${venv}/bin/python" -c "${CHECK}" "${WORK_DIR}/${venv}")
  message(STATUS "${venv}: ${OUT}")
endforeach()
