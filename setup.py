"""The compiled part of pa10drake (everything else is in pyproject.toml):
the per-step arithmetic, one C file per concern in kernels/ (its
module.c says which) built into one extension, pa10drake._kernels; gcc and
the Python headers suffice. Built against CPython's stable ABI (limited API
3.11), so one wheel, tagged cp311-abi3, serves every supported CPython."""

from glob import glob

from setuptools import Extension, setup

LIMITED_API = "0x030B0000"  # Python 3.11, the oldest we support

setup(
    ext_modules=[Extension(
        "pa10drake._kernels", sorted(glob("kernels/*.c")),
        depends=sorted(glob("kernels/*.h")),
        define_macros=[("Py_LIMITED_API", LIMITED_API)],
        py_limited_api=True,
        # Hidden: the files share their helpers by name, and the module
        # exports only PyInit__kernels (which PyMODINIT_FUNC keeps visible).
        extra_compile_args=["-O2", "-std=c11", "-Wall",
                            "-fvisibility=hidden"])],
    options={"bdist_wheel": {"py_limited_api": "cp311"}})
