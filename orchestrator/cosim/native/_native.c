/* The extension module orchestrator.cosim.native._native: an importable (empty) module, so that
 * setuptools builds and ships the library; orchestrator/cosim/native/lib.py loads the same file
 * with ctypes.PyDLL and calls the exported functions (_stepper.c, _logproxy.c). */
#include "_native.h"

GYRO_EXPORT long long gyro_abi(void) { return GYRO_ABI; }

static struct PyModuleDef native_module = {
    PyModuleDef_HEAD_INIT, "_native",
    "gyrobot's compiled part (the stepping loop, the FMI 2.0 logger proxy); used through "
    "ctypes by orchestrator.cosim.native.",
    -1, NULL, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__native(void) { return PyModule_Create(&native_module); }
