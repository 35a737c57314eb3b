"""Build of gyrobot's one compiled part, the extension module ``orchestrator._native``: the
stepping loop (orchestrator/_stepper.c) and the FMI 2.0 logger proxy
(orchestrator/_logproxy.c); orchestrator/native.py binds them.

Everything else is configured in pyproject.toml. The extension is optional: without a C
compiler (or Python's headers) the install succeeds and the master uses its Python loop
(orchestrator.native.available() is then False; docs/benchmarks.md).
"""

from setuptools import Extension, setup

setup(ext_modules=[Extension(
    "orchestrator._native",
    ["orchestrator/_native.c", "orchestrator/_stepper.c", "orchestrator/_logproxy.c"],
    depends=["orchestrator/_native.h"], optional=True)])
