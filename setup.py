"""Build of the one compiled part, ``tpinfer.em_kernel`` (the hot loops of the TP family: ``tpinfer.kernels``).

Everything else is in pyproject.toml. ``optional=True``: without a C compiler the install goes on and
``tpinfer`` runs its Python code, which gives the same numbers to rounding, more slowly. After editing
``tpinfer/em_kernel.c`` rebuild it (``pip install -e .`` again, or ``python setup.py build_ext --inplace``):
an editable install keeps the built file until then.
"""

from setuptools import Extension, setup

setup(ext_modules=[Extension("tpinfer.em_kernel", ["tpinfer/em_kernel.c"], optional=True)])
