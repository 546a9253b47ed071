"""pip install . — the hmtkit Python package (python/hmtkit) with its C++ module.

The module is built by the project's CMake (HMT_PYTHON=ON) into HMT_BUILD_DIR (default
build/, reused when scripts/build.sh made it), then copied into the wheel. Everything it
needs comes from Debian's packages (scripts/install-deps.sh): setuptools builds it,
with no download, so pip needs no build isolation (there is no pyproject.toml on purpose).
"""
import os
import pathlib
import shutil
import subprocess

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = pathlib.Path(__file__).resolve().parent


def version():
    for line in (ROOT / "CMakeLists.txt").read_text().splitlines():
        if line.startswith("project(hmtkit VERSION"):
            return line.split("VERSION")[1].split()[0]
    raise RuntimeError("no project version in CMakeLists.txt")


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        build = pathlib.Path(os.environ.get("HMT_BUILD_DIR", ROOT / "build")).resolve()
        jobs = str(os.cpu_count() or 2)
        # A new build directory gets Ninja where it is installed (scripts/generator.sh).
        generator = ["-G", "Ninja"] if not (build / "CMakeCache.txt").exists() and shutil.which("ninja") else []
        subprocess.run(["cmake", "-S", str(ROOT), "-B", str(build), *generator, "-DCMAKE_BUILD_TYPE=Release", "-DHMT_PYTHON=ON",
                        *os.environ.get("HMT_CMAKE_ARGS", "").split()], check=True, stdout=subprocess.DEVNULL)
        subprocess.run(["cmake", "--build", str(build), "--target", "_hmtkit", "-j", jobs], check=True)
        built = sorted((build / "python" / "hmtkit").glob("_hmtkit*.so"))
        if not built:
            raise RuntimeError(f"cmake built no _hmtkit module in {build}/python/hmtkit")
        target = pathlib.Path(self.get_ext_fullpath(ext.name))
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(built[-1], target)
        # The kernel modules (hmt/kernel.hpp) beside it, where the module looks first.
        kernels = target.parent / "hmtkit-kernels"
        kernels.mkdir(exist_ok=True)
        for module in sorted((build / "kernels").glob("libhmt_kernel_*.so")):
            shutil.copy2(module, kernels / module.name)


setup(
    name="hmtkit",
    version=version(),
    description="Design optimisation of hydrostatic-mechanical power split transmissions",
    license="see the repository",
    python_requires=">=3.9",
    install_requires=["numpy"],
    packages=["hmtkit"],
    package_dir={"": "python"},
    ext_modules=[Extension("hmtkit._hmtkit", sources=[])],
    cmdclass={"build_ext": CMakeBuild},
    zip_safe=False,
)
