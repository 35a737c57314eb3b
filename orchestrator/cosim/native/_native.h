/* gyrobot's compiled part, the extension module orchestrator.cosim.native._native: shared definitions.
 *   _stepper.c   the stepping loop (orchestrator/cosim/native/__init__.py binds it)
 *   _logproxy.c  gyrobot's own FMI 2.0 logger proxy (formats the variadic message)
 *   _native.c    the module object and the layout version
 */
#ifndef GYROBOT_NATIVE_H
#define GYROBOT_NATIVE_H

#include <Python.h>

#ifdef _WIN32
#define GYRO_EXPORT __declspec(dllexport)
#else
#define GYRO_EXPORT __attribute__((visibility("default")))
#endif

/* the layout of the structures and entry points (orchestrator/cosim/native/__init__.py: ABI) */
#define GYRO_ABI 5

#endif
