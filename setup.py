"""Build of the optional compiled kernel; everything else is in pyproject.toml.

The kernel is optional: where no C compiler is available the package installs without it and the
coupling law uses its NumPy path (same results, slower on n-joint arms).
"""

from setuptools import Extension, setup

setup(ext_modules=[Extension("passivearm._direct", ["src/passivearm/_direct.c"], optional=True,
                             extra_compile_args=["-O2"])])
