/* gyrobot's compiled part, the extension module orchestrator.cosim.native._native: shared definitions.
 *   _stepper.c   the stepping loop (its body: _loop.h; orchestrator/cosim/native/lib.py binds it)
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

/* the version of the entry points (orchestrator/cosim/native/lib.py: ABI); the structures'
 * layout is checked field by field (gyro_field) */
#define GYRO_ABI 7

#endif
