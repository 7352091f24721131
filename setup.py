"""The compiled part of pa10drake (everything else is in pyproject.toml):
the per-step arithmetic, pa10drake/_kernels.c; gcc and the Python headers
suffice."""

from setuptools import Extension, setup

setup(ext_modules=[Extension(
    "pa10drake._kernels", ["pa10drake/_kernels.c"],
    extra_compile_args=["-O2", "-std=c11", "-Wall"])])
