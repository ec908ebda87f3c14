# The Python bindings: the package `shapedb` (python/shapedb/*.py) around the compiled
# extension `shapedb._shapedb` (python/src/module.cc), both laid out in <build>/python/shapedb
# so that PYTHONPATH=<build>/python imports them from the build tree.

# The interpreter the module is built for. Debian's /usr/bin/python3 by default, where it
# exists, since a python3 earlier on PATH (pyenv, a venv) may lack Debian's numpy; set
# Python_EXECUTABLE to build for another one.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter the bindings are built for")
endif()
find_package(Python 3.8 COMPONENTS Interpreter Development.Module)
if(NOT Python_FOUND)
  message(STATUS "Python bindings: no Python interpreter with development headers found; skipping them")
  return()
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.6 CONFIG QUIET)
if(NOT pybind11_FOUND)
  message(STATUS "Python bindings: pybind11 not found (install pybind11-dev); skipping them")
  return()
endif()
message(STATUS "Python bindings: for ${Python_EXECUTABLE} (Python ${Python_VERSION}), pybind11 ${pybind11_VERSION}")

set(SHAPEDB_PYTHON_PACKAGE_DIR ${CMAKE_BINARY_DIR}/python/shapedb)

# NO_EXTRAS: no LTO (a slow serial link, for nothing measurable: the work is in libshapedb).
pybind11_add_module(shapedb_python MODULE NO_EXTRAS src/module.cc src/convert.cc)
set_target_properties(shapedb_python PROPERTIES
  OUTPUT_NAME _shapedb
  LIBRARY_OUTPUT_DIRECTORY ${SHAPEDB_PYTHON_PACKAGE_DIR})
target_compile_options(shapedb_python PRIVATE ${SHAPEDB_WARNINGS})
target_link_libraries(shapedb_python PRIVATE shapedb)
# The front ends' shared headers (frontend/: the contract's samples).
target_include_directories(shapedb_python PRIVATE ${CMAKE_SOURCE_DIR})
target_compile_definitions(shapedb_python PRIVATE SHAPEDB_PROJECT_VERSION="${PROJECT_VERSION}")

# The pure-Python part, copied next to the extension at build time.
set(SHAPEDB_PYTHON_SOURCES __init__.py _errors.py _mesh.py _records.py _database.py _client.py)
set(SHAPEDB_PYTHON_COPIES)
foreach(f ${SHAPEDB_PYTHON_SOURCES})
  add_custom_command(OUTPUT ${SHAPEDB_PYTHON_PACKAGE_DIR}/${f}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/shapedb/${f}
            ${SHAPEDB_PYTHON_PACKAGE_DIR}/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shapedb/${f}
    COMMENT "Copying python/shapedb/${f}")
  list(APPEND SHAPEDB_PYTHON_COPIES ${SHAPEDB_PYTHON_PACKAGE_DIR}/${f})
endforeach()
add_custom_target(shapedb_python_files DEPENDS ${SHAPEDB_PYTHON_COPIES})
add_dependencies(shapedb_python shapedb_python_files)

# Where `cmake --install` puts the package, relative to the prefix (so `--prefix` moves it):
# the directory this Python searches for CMAKE_INSTALL_PREFIX. Debian's python searches
# /usr/lib/python3/dist-packages for /usr and /usr/local/lib/python3.X/dist-packages for
# /usr/local; any other prefix gets the plain <prefix>/lib/python3.X/site-packages.
execute_process(
  COMMAND ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/install_dir.py ${CMAKE_INSTALL_PREFIX}
  OUTPUT_VARIABLE SHAPEDB_PYTHON_DEFAULT_INSTALL_DIR OUTPUT_STRIP_TRAILING_WHITESPACE
  RESULT_VARIABLE SHAPEDB_PYTHON_INSTALL_DIR_RC)
if(NOT SHAPEDB_PYTHON_INSTALL_DIR_RC EQUAL 0 OR SHAPEDB_PYTHON_DEFAULT_INSTALL_DIR STREQUAL "")
  set(SHAPEDB_PYTHON_DEFAULT_INSTALL_DIR lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/site-packages)
endif()
set(SHAPEDB_PYTHON_INSTALL_DIR "${SHAPEDB_PYTHON_DEFAULT_INSTALL_DIR}" CACHE STRING
    "Where the Python package is installed, relative to CMAKE_INSTALL_PREFIX (or absolute)")
message(STATUS "Python bindings: install into <prefix>/${SHAPEDB_PYTHON_INSTALL_DIR}")

# The installed module finds libshapedb relative to itself, wherever the prefix is: beside it
# first (the wheel of setup.py puts it there), else in the prefix's library folder.
if(IS_ABSOLUTE "${SHAPEDB_PYTHON_INSTALL_DIR}")
  set(_shapedb_py_dir "${SHAPEDB_PYTHON_INSTALL_DIR}/shapedb")
else()
  set(_shapedb_py_dir "${CMAKE_INSTALL_PREFIX}/${SHAPEDB_PYTHON_INSTALL_DIR}/shapedb")
endif()
file(RELATIVE_PATH _shapedb_py_to_lib "${_shapedb_py_dir}" "${CMAKE_INSTALL_FULL_LIBDIR}")
set_target_properties(shapedb_python PROPERTIES INSTALL_RPATH "$ORIGIN;$ORIGIN/${_shapedb_py_to_lib}")

install(TARGETS shapedb_python LIBRARY DESTINATION ${SHAPEDB_PYTHON_INSTALL_DIR}/shapedb COMPONENT python)
list(TRANSFORM SHAPEDB_PYTHON_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/shapedb/)
install(FILES ${SHAPEDB_PYTHON_SOURCES} DESTINATION ${SHAPEDB_PYTHON_INSTALL_DIR}/shapedb COMPONENT python)

# For tests/CMakeLists.txt: the interpreter the module is for.
set(SHAPEDB_PYTHON_INTERPRETER ${Python_EXECUTABLE} CACHE INTERNAL "")
