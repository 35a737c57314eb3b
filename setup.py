"""Build of gyrobot's one compiled part, the extension module
``orchestrator.cosim.native._native``: the stepping loop
(orchestrator/cosim/native/_stepper.c) and the FMI 2.0 logger proxy
(orchestrator/cosim/native/_logproxy.c); orchestrator/cosim/native/__init__.py binds them.

Everything else is configured in pyproject.toml. The extension is optional: without a C
compiler (or Python's headers) the install succeeds and the master uses its Python loop
(orchestrator.cosim.native.available() is then False; docs/benchmarks.md).
"""

from setuptools import Extension, setup

setup(ext_modules=[Extension(
    "orchestrator.cosim.native._native",
    [f"orchestrator/cosim/native/{name}.c" for name in ("_native", "_stepper", "_logproxy")],
    depends=["orchestrator/cosim/native/_native.h"], optional=True)])
