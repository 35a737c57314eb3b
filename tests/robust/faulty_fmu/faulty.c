/* A deliberately faulty FMI 2.0 Co-Simulation FMU for gyrobot's robustness tests
 * (tests/robust/conftest.py compiles it with the system C compiler).
 *
 * Variables: mode (Integer parameter, vr 0) chooses the fault, at (Real parameter, vr 1)
 * the time [s] from which a doStep fault fires, y (Real output, vr 2) = the time at the
 * end of the last step, u (Real input, vr 3) unused.
 *
 * mode: 0 none, 1 segfault in doStep, 2 abort() in doStep, 3 exit(0) in doStep,
 *       4 hang in doStep, 5 hang in fmi2Terminate, 6 hang in fmi2FreeInstance,
 *       7 segfault in fmi2FreeInstance (after a complete run), 8 flood the log
 *       (a 1 MiB message per step from `at` on), 9 segfault in fmi2Terminate,
 *       10 hang in fmi2ExitInitializationMode, 11 busy in doStep (a loop that burns
 *       the CPU and never returns), 12 the same after sleeping 1 s in that doStep.
 * A hang is a sleep loop: it ignores the signals that Python only records.
 */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "fmi2Functions.h"

typedef struct {
    fmi2CallbackFunctions cb;
    fmi2String name;
    int mode;
    double at, y, u;
} inst_t;

static void hang(void)
{
    for (;;)
        sleep(1);
}

static void busy(void)
{
    volatile unsigned long n = 0;
    for (;;)
        n++;
}

static void busy_later(void)
{
    struct timespec rest = {1, 0};
    while (nanosleep(&rest, &rest) != 0) /* a signal's handler ran: sleep the rest */
        ;
    busy();
}

static void crash(void)
{
    raise(SIGSEGV); /* a real segfault, whatever the compiler makes of a NULL write */
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[])
{
    (void)c; (void)on; (void)n; (void)cat;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String res, const fmi2CallbackFunctions *cb,
                              fmi2Boolean vis, fmi2Boolean log)
{
    inst_t *s;
    (void)type; (void)guid; (void)res; (void)vis; (void)log;
    s = calloc(1, sizeof *s);
    if (!s)
        return NULL;
    s->cb = *cb;
    s->name = name;
    s->at = 0.0;
    return s;
}

void fmi2FreeInstance(fmi2Component c)
{
    inst_t *s = c;
    if (s->mode == 6)
        hang();
    if (s->mode == 7)
        crash();
    free(s);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_def, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stop_def, fmi2Real stop)
{
    (void)c; (void)tol_def; (void)tol; (void)start; (void)stop_def; (void)stop;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    inst_t *s = c;
    if (s->mode == 10)
        hang();
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    inst_t *s = c;
    if (s->mode == 5)
        hang();
    if (s->mode == 9)
        crash();
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    inst_t *s = c;
    for (size_t i = 0; i < n; i++)
        v[i] = vr[i] == 1 ? s->at : vr[i] == 2 ? s->y : vr[i] == 3 ? s->u : 0.0;
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{
    inst_t *s = c;
    for (size_t i = 0; i < n; i++)
        v[i] = vr[i] == 0 ? s->mode : 0;
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{
    (void)c; (void)vr; (void)n; (void)v;
    return fmi2Error;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{
    (void)c; (void)vr; (void)n; (void)v;
    return fmi2Error;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    inst_t *s = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 1)
            s->at = v[i];
        else if (vr[i] == 3)
            s->u = v[i];
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{
    inst_t *s = c;
    for (size_t i = 0; i < n; i++)
        if (vr[i] == 0)
            s->mode = v[i];
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
{
    (void)c; (void)vr; (void)n; (void)v;
    return fmi2Error;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
{
    (void)c; (void)vr; (void)n; (void)v;
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior)
{
    inst_t *s = c;
    (void)no_prior;
    if (t + 0.5 * h >= s->at) {
        switch (s->mode) {
        case 1: crash(); break;
        case 2: abort();
        case 3: exit(0);
        case 4: hang(); break;
        case 11: busy(); break;
        case 12: busy_later(); break;
        case 8: {
            static char msg[1 << 20];
            memset(msg, 'x', sizeof msg - 1);
            s->cb.logger(s->cb.componentEnvironment, s->name, fmi2Warning, "flood", "%s", msg);
            break;
        }
        default: break;
        }
    }
    s->y = t + h;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v)
{
    (void)c; (void)k; (void)v;
    return fmi2Error;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v)
{
    (void)c; (void)k; (void)v;
    return fmi2Error;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v)
{
    (void)c; (void)k; (void)v;
    return fmi2Error;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v)
{
    (void)c; (void)k; (void)v;
    return fmi2Error;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v)
{
    (void)c; (void)k; (void)v;
    return fmi2Error;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[])
{
    (void)c; (void)vr; (void)n; (void)o; (void)v;
    return fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real v[])
{
    (void)c; (void)vr; (void)n; (void)o; (void)v;
    return fmi2Error;
}
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *st) { (void)c; (void)st; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate st) { (void)c; (void)st; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *st) { (void)c; (void)st; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate st, size_t *n)
{
    (void)c; (void)st; (void)n;
    return fmi2Error;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate st, fmi2Byte b[], size_t n)
{
    (void)c; (void)st; (void)b; (void)n;
    return fmi2Error;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *st)
{
    (void)c; (void)b; (void)n; (void)st;
    return fmi2Error;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[])
{
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return fmi2Error;
}
