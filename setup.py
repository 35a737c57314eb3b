"""Build of gyrobot's one compiled part, the native stepping loop (orchestrator/_stepper.c).

Everything else is configured in pyproject.toml. The extension is optional: without a C
compiler (or Python's headers) the install succeeds and the master uses its Python loop
(orchestrator.native.available() is then False; docs/benchmarks.md).
"""

from setuptools import Extension, setup

setup(ext_modules=[Extension("orchestrator._stepper", ["orchestrator/_stepper.c"],
                             optional=True)])
