"""The compiled part of pa10drake (everything else is in pyproject.toml):
the per-step arithmetic, pa10drake/_kernels.c; gcc and the Python headers
suffice. Built against CPython's stable ABI (limited API 3.11), so one wheel,
tagged cp311-abi3, serves every supported CPython."""

from setuptools import Extension, setup

LIMITED_API = "0x030B0000"  # Python 3.11, the oldest we support

setup(
    ext_modules=[Extension(
        "pa10drake._kernels", ["pa10drake/_kernels.c"],
        define_macros=[("Py_LIMITED_API", LIMITED_API)],
        py_limited_api=True,
        extra_compile_args=["-O2", "-std=c11", "-Wall"])],
    options={"bdist_wheel": {"py_limited_api": "cp311"}})
