"""Build glue of `pip install .` (pyproject.toml): the extension `tpgmm._tpgmm` is the CMake
target `_tpgmm` of this repository, built in Release without tests and benchmarks, for the
interpreter that runs pip; the package itself is python/tpgmm.

Environment:
  CMAKE_BUILD_PARALLEL_LEVEL  jobs of the compile (default: all cores; `pip install` has no -j)
  TPGMM_PIP_BUILD_DIR         where everything is built (default build-pip/ in the repository:
                              CMake's build in its cmake-<python ABI>/, so a second install
                              recompiles only what changed; setuptools' lib/bdist/egg-info beside)
  TPGMM_CMAKE_ARGS            more arguments for the CMake configure, split like a shell line
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = Path(__file__).resolve().parent
BUILD_BASE = Path(os.environ.get("TPGMM_PIP_BUILD_DIR") or ROOT / "build-pip").resolve()


def project_version() -> str:
    text = (ROOT / "CMakeLists.txt").read_text()
    match = re.search(r"project\(\s*tpgmm\s+VERSION\s+([0-9][0-9.]*)", text)
    if not match:
        raise RuntimeError("setup.py: no `project(tpgmm VERSION x.y.z` in CMakeLists.txt")
    return match.group(1)


class CMakeExtension(Extension):
    def __init__(self, name: str, target: str):
        super().__init__(name, sources=[])
        self.target = target


class CMakeBuild(build_ext):
    """Configures the repository with CMake and builds the extension's target only."""

    def build_extension(self, ext: Extension) -> None:
        if not isinstance(ext, CMakeExtension):
            return super().build_extension(ext)
        cmake = shutil.which("cmake")
        if cmake is None:
            raise RuntimeError("tpgmm: cmake is needed to build the extension "
                               "(bash scripts/setup.sh installs it)")
        tag = sysconfig.get_config_var("SOABI") or "py"
        build_dir = BUILD_BASE / f"cmake-{tag}"
        configure = [
            cmake, "-S", str(ROOT), "-B", str(build_dir),
            "-DCMAKE_BUILD_TYPE=Release",
            "-DTPGMM_BUILD_TESTS=OFF",
            "-DTPGMM_BUILD_BENCHMARKS=OFF",
            "-DTPGMM_BUILD_PYTHON=ON",
            f"-DPython_EXECUTABLE={sys.executable}",
        ]
        if not (build_dir / "CMakeCache.txt").is_file() and shutil.which("ninja"):
            configure += ["-G", "Ninja"]
        configure += shlex.split(os.environ.get("TPGMM_CMAKE_ARGS", ""))
        subprocess.run(configure, check=True)

        jobs = self.parallel or os.environ.get("CMAKE_BUILD_PARALLEL_LEVEL") or os.cpu_count()
        subprocess.run([cmake, "--build", str(build_dir), "--target", ext.target,
                        "-j", str(jobs)], check=True)

        suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
        built = build_dir / "python" / "tpgmm" / f"_tpgmm{suffix}"
        if not built.is_file():
            raise RuntimeError(f"tpgmm: the build did not produce {built}")
        dest = Path(self.get_ext_fullpath(ext.name))
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(built, dest)


BUILD_BASE.mkdir(parents=True, exist_ok=True)  # egg_base below must exist

setup(
    version=project_version(),
    packages=["tpgmm"],
    package_dir={"": "python"},
    ext_modules=[CMakeExtension("tpgmm._tpgmm", target="_tpgmm")],
    cmdclass={"build_ext": CMakeBuild},
    # setuptools' own files beside CMake's build, out of the sources and out of build/ (the
    # project's own CMake build directory).
    options={"build": {"build_base": str(BUILD_BASE)},
             "egg_info": {"egg_base": str(BUILD_BASE)}},
    zip_safe=False,
)
