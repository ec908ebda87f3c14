"""Builds the Python package from the project's CMake build (see pyproject.toml).

The compiled module and libshapedb come from CMake: the build configures (or reuses, with
$SHAPEDB_BUILD_DIR) a build tree, builds the target shapedb_python, installs its component into
a staging folder and copies the package, with libshapedb beside the module, into the wheel. The
installed module's RUNPATH starts with $ORIGIN (python/CMakeLists.txt), so it loads the
libshapedb next to it: the wheel needs no build tree and no LD_LIBRARY_PATH.
"""

import glob
import os
import re
import shutil
import subprocess
import sys
import tempfile

from setuptools import Distribution, setup
from setuptools.command.build_py import build_py

ROOT = os.path.dirname(os.path.abspath(__file__))


def project_version():
    with open(os.path.join(ROOT, "CMakeLists.txt")) as f:
        return re.search(r"project\(shapedb\s+VERSION\s+([0-9.]+)", f.read()).group(1)


class BuildWithCMake(build_py):
    """build_py that puts the CMake-built package into build_lib."""

    def run(self):
        build_dir = os.environ.get("SHAPEDB_BUILD_DIR") or os.path.join(ROOT, "build", "python-package")
        if not os.path.exists(os.path.join(build_dir, "CMakeCache.txt")):
            subprocess.check_call(
                [
                    "cmake", "-S", ROOT, "-B", build_dir, "-DCMAKE_BUILD_TYPE=Release",
                    "-DSHAPEDB_BUILD_TESTS=OFF", "-DSHAPEDB_BUILD_BENCH=OFF", "-DSHAPEDB_BUILD_MPI=OFF",
                    "-DPython_EXECUTABLE=" + os.path.realpath(sys.executable),
                ]
            )
        jobs = os.environ.get("SHAPEDB_BUILD_JOBS", str(os.cpu_count() or 2))
        subprocess.check_call(["cmake", "--build", build_dir, "--target", "shapedb_python", "-j", jobs])
        package = os.path.join(self.build_lib, "shapedb")
        if os.path.exists(package):
            shutil.rmtree(package)
        with tempfile.TemporaryDirectory() as staging:
            subprocess.check_call(["cmake", "--install", build_dir, "--component", "python", "--prefix", staging])
            installed = glob.glob(os.path.join(staging, "**", "shapedb", "__init__.py"), recursive=True)
            if len(installed) != 1:
                raise RuntimeError("the python component installed no single shapedb package: %r" % installed)
            shutil.copytree(os.path.dirname(installed[0]), package)
        library = os.path.join(build_dir, "libshapedb.so.0")
        if not os.path.exists(library):
            raise RuntimeError("%s: no libshapedb.so.0 (a build with BUILD_SHARED_LIBS=OFF cannot be packaged)" % build_dir)
        shutil.copy2(os.path.realpath(library), os.path.join(package, "libshapedb.so.0"))


class BinaryDistribution(Distribution):
    """A wheel for this platform and interpreter (the package holds compiled code)."""

    def has_ext_modules(self):
        return True


os.makedirs(os.path.join(ROOT, "build"), exist_ok=True)  # egg_info's base
setup(
    version=project_version(),
    packages=["shapedb"],
    package_dir={"": "python"},
    cmdclass={"build_py": BuildWithCMake},
    distclass=BinaryDistribution,
    options={"build": {"build_base": os.path.join("build", "python-setuptools")}, "egg_info": {"egg_base": "build"}},
)
