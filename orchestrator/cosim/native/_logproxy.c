/* gyrobot's FMI 2.0 logger proxy.
 *
 * fmi2CallbackLogger is variadic (message is a printf format), which ctypes cannot
 * receive; fmpy solves it with one process-wide proxy (fmpy.logging.addLoggerProxy)
 * whose single static target is whatever logger was registered last -- anyone's. A
 * host that also runs fmpy.simulate_fmu(logger=...) in the process re-targets it at a
 * callback freed after that call, and gyrobot's next FMU message then calls freed memory
 * (reproduced: a segmentation fault; tests/cosim/test_logproxy.py). This proxy is
 * gyrobot's own: its target is set once, to gyrobot's logger, which lives as long as the
 * process; nobody else re-targets it. The message is formatted in full (no length limit).
 */
#include "_native.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

typedef void (*gyro_log_target)(void *env, const char *instance, int status,
                                const char *category, const char *message);

static gyro_log_target target = NULL;

/* point the proxy at gyrobot's (non-variadic) Python logger */
GYRO_EXPORT void gyro_set_log_target(gyro_log_target fn) { target = fn; }

/* an fmi2CallbackLogger */
GYRO_EXPORT void gyro_log_proxy(void *env, const char *instance, int status,
                                const char *category, const char *message, ...)
{
    char small[2048];
    char *text = small;
    va_list args, again;
    int n;
    if (target == NULL)
        return;
    if (message == NULL) {
        target(env, instance, status, category, "");
        return;
    }
    va_start(args, message);
    va_copy(again, args);
    n = vsnprintf(small, sizeof small, message, args);
    va_end(args);
    if (n >= (int)sizeof small) { /* longer: format it again, whole */
        char *big = malloc((size_t)n + 1);
        if (big != NULL) {
            vsnprintf(big, (size_t)n + 1, message, again);
            text = big;
        }
    } else if (n < 0) {
        text = (char *)message; /* not a valid format: pass the text as it is */
    }
    va_end(again);
    target(env, instance, status, category, text);
    if (text != small && text != message)
        free(text);
}
