"""gyrobot's compiled part, the extension module ``orchestrator.cosim.native._native``
(C sources in this folder), bound with ctypes: the compiled stepping loop
(:mod:`orchestrator.cosim.native.loop`, the accelerator of the reference loop
:mod:`orchestrator.cosim.loop`) and gyrobot's own FMI 2.0 logger proxy; loading, the
layout check of the C structures and the proxy are :mod:`orchestrator.cosim.native.lib`.

The module is compiled when gyrobot is installed (an optional setuptools extension:
without a C compiler the install still succeeds, the master uses its reference loop and
fmpy's logger proxy). Set the environment variable ``GYROBOT_NATIVE=0`` (or ``off``,
``false``, ``no``, any case) to always use the reference loop.
"""

