"""Builds the compiled module _metabeam with the project's CMake and installs the package.

Offline on Debian 12: python3 -m venv --system-site-packages .venv &&
.venv/bin/pip install --no-build-isolation --no-index .
The version is the C++ library's (CMakeLists.txt, project(... VERSION ...)).
"""

import os
import re
import shutil
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = os.path.dirname(os.path.abspath(__file__))


def cmake_version():
    with open(os.path.join(ROOT, "CMakeLists.txt"), encoding="utf-8") as f:
        match = re.search(r"project\(metabeam VERSION ([0-9.]+)", f.read())
    if not match:
        raise RuntimeError("CMakeLists.txt: no project(metabeam VERSION ...) found")
    return match.group(1)


class CMakeBuild(build_ext):
    """Configures a release build with METABEAM_PYTHON=ON and builds only _metabeam."""

    def build_extension(self, ext):
        # METABEAM_BUILD_DIR: an already configured tree with METABEAM_PYTHON=ON (the release
        # preset's, as scripts/quickstart.sh passes it), built rather than configured anew.
        build_dir = os.environ.get("METABEAM_BUILD_DIR") or os.path.join(ROOT, "build", "python")
        jobs = str(os.cpu_count() or 1)
        if not os.path.exists(os.path.join(build_dir, "CMakeCache.txt")):
            subprocess.run(["cmake", "-S", ROOT, "-B", build_dir, "-DCMAKE_BUILD_TYPE=Release",
                            "-DMETABEAM_PYTHON=ON", "-DMETABEAM_BUILD_TESTS=OFF",
                            f"-DPython3_EXECUTABLE={sys.executable}"], check=True)
        subprocess.run(["cmake", "--build", build_dir, "--target", "_metabeam", "-j", jobs],
                       check=True)
        built = [f for f in os.listdir(os.path.join(build_dir, "python", "metabeam"))
                 if f.startswith("_metabeam") and f.endswith(".so")]
        if len(built) != 1:
            raise RuntimeError(f"expected one _metabeam module in {build_dir}; found {built}")
        target = self.get_ext_fullpath(ext.name)
        os.makedirs(os.path.dirname(target), exist_ok=True)
        shutil.copyfile(os.path.join(build_dir, "python", "metabeam", built[0]), target)


setup(version=cmake_version(),
      ext_modules=[Extension("metabeam._metabeam", sources=[])],
      cmdclass={"build_ext": CMakeBuild})
