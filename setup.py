"""The C belief kernel (vigia.belief._native), built where a C compiler is: optional, so that
an install without one still works (the numba kernels run instead; vigia.belief.exact.NATIVE
says which). Everything else is in pyproject.toml."""

import numpy
from setuptools import Extension, setup

setup(ext_modules=[Extension(
    "vigia.belief._native",
    ["src/vigia/belief/_native.c"],
    depends=["src/vigia/belief/_native_kernel.h"],
    include_dirs=[numpy.get_include()],
    extra_compile_args=["-O3", "-std=gnu11", "-fopenmp", "-ffp-contract=fast", "-Wno-psabi"],
    extra_link_args=["-fopenmp"],
    optional=True,
)])
