"""pip install for the skinfit Python module: builds it with the project's CMake.

From the repository root (offline, with setuptools in the environment):

    pip install --no-build-isolation ./python

On Debian's own Python add --break-system-packages, or install into a virtual
environment (python3 -m venv --system-site-packages env). It needs what the
build needs (scripts/setup.sh installs it) and pybind11-dev, python3-dev.
"""
import os
import pathlib
import re
import shutil
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        root = pathlib.Path(__file__).resolve().parent.parent
        build = pathlib.Path(self.build_temp).resolve() / "cmake"
        build.mkdir(parents=True, exist_ok=True)
        subprocess.check_call(["cmake", "-S", str(root), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release",
                               "-DSKINFIT_BUILD_TESTS=OFF", "-DSKINFIT_BUILD_BENCH=OFF",
                               "-DPython3_EXECUTABLE=" + sys.executable])
        subprocess.check_call(["cmake", "--build", str(build), "--target", "skinfit_python", "-j",
                               str(os.cpu_count() or 2)])
        built = next((build / "python").glob("skinfit*.so"))
        dest = pathlib.Path(self.get_ext_fullpath(ext.name))
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(built, dest)


setup(
    name="skinfit",
    version=re.search(r"project\(skinfit VERSION ([0-9.]+)",
                    (pathlib.Path(__file__).resolve().parent.parent / "CMakeLists.txt").read_text()).group(1),
    description="Example-based skin fitting: LBS weights, helper bones and MWE from examples",
    ext_modules=[Extension("skinfit", sources=[])],
    cmdclass={"build_ext": CMakeBuild},
    zip_safe=False,
)
