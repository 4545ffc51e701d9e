"""The install's one build step: the kernels of ``check`` compiled ahead of time into
``maglevctl._aot`` (maglevctl/compiled.py says why and how). Everything else is in
pyproject.toml."""

import os
import sys

from setuptools import setup
from setuptools.command.build_ext import build_ext

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from maglevctl.compiled import extension  # noqa: E402  (the source tree, not an installed copy)


class BuildExt(build_ext):
    """setuptools' build_ext, which also lets numba.pycc write the kernels' object files
    (pycc patches distutils' build_ext for that, a class setuptools does not use)."""

    def build_extension(self, ext):
        if hasattr(ext, "_prepare_object_files"):
            ext._prepare_object_files(self)
        super().build_extension(ext)


ext = extension()
setup(ext_modules=[ext] if ext is not None else [], cmdclass={"build_ext": BuildExt})
