"""Build of gyrobot's one compiled part, the extension module
``orchestrator.cosim.native._native``: the stepping loop
(orchestrator/cosim/native/_stepper.c, its body _loop.h) and the FMI 2.0 logger proxy
(orchestrator/cosim/native/_logproxy.c); orchestrator/cosim/native/lib.py binds them.

Everything else is configured in pyproject.toml. The extension is optional: without a C
compiler (or Python's headers) the install succeeds and the master uses its reference
loop (orchestrator.cosim.native.lib.available() is then False; docs/benchmarks.md).
"""

from setuptools import Extension, setup

setup(ext_modules=[Extension(
    "orchestrator.cosim.native._native",
    [f"orchestrator/cosim/native/{name}.c" for name in ("_native", "_stepper", "_logproxy")],
    depends=[f"orchestrator/cosim/native/{name}.h" for name in ("_native", "_loop")],
    optional=True)])
