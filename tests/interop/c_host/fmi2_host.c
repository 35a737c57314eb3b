/* fmi2_host: a minimal FMI 2.0 Co-Simulation host in C, used by tests/interop/test_c_host.py
 * to show that gyrobot's FMUs run in a host that is not Python.
 *
 * Usage:
 *   fmi2_host UNZIP_DIR MODEL_ID GUID STEP N_STEPS [-t T0] [-o NAME=VR]... [-r VR=VALUE]...
 *             [-s VR=TEXT]...
 *
 *   UNZIP_DIR  folder of the extracted FMU (holds modelDescription.xml, binaries/, resources/)
 *   MODEL_ID   CoSimulation modelIdentifier: loads UNZIP_DIR/binaries/linux64/MODEL_ID.so
 *   GUID       the guid attribute of modelDescription.xml
 *   STEP       communication step size h [s];  N_STEPS  number of fmi2DoStep calls
 *   -t T0      start time [s] (default 0); communication points t_k = T0 + k*STEP
 *   -o NAME=VR a Real output to print: CSV column NAME, value reference VR
 *   -r VR=VAL  a Real start value (parameter or input), set before initialisation
 *   -s VR=TEXT a String start value (parameter), set before initialisation
 *
 * Call sequence: fmi2Instantiate (resource location file://UNZIP_DIR/resources),
 * fmi2SetupExperiment(T0), fmi2SetString/fmi2SetReal of the start values,
 * fmi2EnterInitializationMode, fmi2ExitInitializationMode, a CSV row at T0, then for
 * k = 1..N_STEPS fmi2DoStep(t_{k-1}, STEP) and a CSV row at t_k, fmi2Terminate,
 * fmi2FreeInstance. Inputs are given once as start values and held (zero-order hold).
 *
 * Output: CSV on stdout, header "time,NAME,...", every number printed with %.17g (so it
 * reads back bit-identical). FMU log messages and errors go to stderr.
 * Exit status: 0 all calls returned fmi2OK; 1 a call returned another status (or
 * fmi2Instantiate returned NULL); 2 bad command line; 3 the binary could not be loaded
 * (dlopen/dlsym failure, e.g. "undefined symbol: Py..." when libpython is not preloaded).
 *
 * The FMI 2.0 types come from the standard's headers (fmi2FunctionTypes.h, BSD-2-Clause,
 * Modelica Association) as shipped by fmpy in fmpy/c-code; compile with
 *   cc -std=c99 -O2 -Wall -Wextra -Werror -I <fmpy>/c-code -o fmi2_host fmi2_host.c -ldl
 */
#define _XOPEN_SOURCE 700 /* realpath, strndup */
#include <dlfcn.h>
#include <errno.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

#define MAX_VARS 64

static const char *status_name(fmi2Status s)
{
    switch (s) {
    case fmi2OK: return "fmi2OK";
    case fmi2Warning: return "fmi2Warning";
    case fmi2Discard: return "fmi2Discard";
    case fmi2Error: return "fmi2Error";
    case fmi2Fatal: return "fmi2Fatal";
    case fmi2Pending: return "fmi2Pending";
    }
    return "unknown status";
}

/* pythonfmu passes fully formatted text (no varargs), so the message is printed verbatim
 * rather than used as a printf format: a '%' in a Python message must not read varargs. */
static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    fprintf(stderr, "[%s] %s %s: %s\n", status_name(status), instance ? instance : "?",
            category ? category : "-", message ? message : "");
}

static int usage(const char *why)
{
    fprintf(stderr, "fmi2_host: %s\nusage: fmi2_host UNZIP_DIR MODEL_ID GUID STEP N_STEPS "
                    "[-t T0] [-o NAME=VR]... [-r VR=VALUE]... [-s VR=TEXT]...\n", why);
    return 2;
}

static int parse_double(const char *text, double *out)
{
    char *end;
    errno = 0;
    *out = strtod(text, &end);
    return errno == 0 && end != text && *end == '\0';
}

static int parse_vr(const char *text, size_t len, fmi2ValueReference *out)
{
    char buf[32], *end;
    unsigned long v;
    if (len == 0 || len >= sizeof buf) return 0;
    memcpy(buf, text, len);
    buf[len] = '\0';
    errno = 0;
    v = strtoul(buf, &end, 10);
    if (errno != 0 || *end != '\0' || buf[0] == '-' || v > UINT_MAX) return 0;
    *out = (fmi2ValueReference)v;
    return 1;
}

static void *resolve(void *lib, const char *name)
{
    void *f = dlsym(lib, name);
    if (f == NULL) fprintf(stderr, "fmi2_host: cannot resolve %s: %s\n", name, dlerror());
    return f;
}

#define CHECK(call, what)                                                                   \
    do {                                                                                    \
        fmi2Status s_ = (call);                                                             \
        if (s_ != fmi2OK) {                                                                 \
            fprintf(stderr, "fmi2_host: %s returned %s at t=%.17g\n", what, status_name(s_), \
                    t);                                                                     \
            rc = 1;                                                                         \
            goto done;                                                                      \
        }                                                                                   \
    } while (0)

int main(int argc, char **argv)
{
    const char *names[MAX_VARS], *texts[MAX_VARS];
    fmi2ValueReference out_vr[MAX_VARS], real_vr[MAX_VARS], str_vr[MAX_VARS];
    fmi2Real out_val[MAX_VARS], real_val[MAX_VARS];
    size_t n_out = 0, n_real = 0, n_str = 0, i;
    double h, t0 = 0.0, t = 0.0, n_steps_d;
    long k, n_steps;
    char path[PATH_MAX], dir[PATH_MAX], uri[3 * PATH_MAX + 16];
    char *u;
    const char *p;
    void *lib;
    fmi2Component c = NULL;
    int rc = 0, a;
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

    if (argc < 6) return usage("missing positional arguments");
    if (!parse_double(argv[4], &h) || !(h > 0.0)) return usage("STEP must be a number > 0");
    if (!parse_double(argv[5], &n_steps_d) || n_steps_d < 0 || n_steps_d > 1e9 ||
        n_steps_d != (double)(long)n_steps_d)
        return usage("N_STEPS must be an integer >= 0");
    n_steps = (long)n_steps_d;
    for (a = 6; a < argc; a += 2) {
        const char *opt = argv[a], *arg = a + 1 < argc ? argv[a + 1] : NULL;
        const char *eq = arg ? strchr(arg, '=') : NULL;
        if (arg == NULL || (strcmp(opt, "-t") != 0 && eq == NULL))
            return usage("every option takes one argument (NAME=VR, VR=VALUE or T0)");
        if (strcmp(opt, "-t") == 0) {
            if (!parse_double(arg, &t0)) return usage("-t: T0 must be a number");
        } else if (strcmp(opt, "-o") == 0 && n_out < MAX_VARS) {
            if (eq == arg || !parse_vr(eq + 1, strlen(eq + 1), &out_vr[n_out]))
                return usage("-o expects NAME=VR");
            names[n_out++] = strndup(arg, (size_t)(eq - arg));
        } else if (strcmp(opt, "-r") == 0 && n_real < MAX_VARS) {
            if (!parse_vr(arg, (size_t)(eq - arg), &real_vr[n_real]) ||
                !parse_double(eq + 1, &real_val[n_real]))
                return usage("-r expects VR=VALUE");
            n_real++;
        } else if (strcmp(opt, "-s") == 0 && n_str < MAX_VARS) {
            if (!parse_vr(arg, (size_t)(eq - arg), &str_vr[n_str]))
                return usage("-s expects VR=TEXT");
            texts[n_str++] = eq + 1;
        } else {
            return usage("unknown option, or more than 64 variables of one kind");
        }
    }

    if (realpath(argv[1], dir) == NULL) return usage("UNZIP_DIR does not exist");
    if ((size_t)snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, argv[2]) >=
        sizeof path)
        return usage("path too long");
    /* pythonfmu strips "file://" and decodes only %20, so only spaces are escaped. */
    u = uri + sprintf(uri, "file://");
    for (p = dir; *p; p++) u += (*p == ' ') ? sprintf(u, "%%20") : sprintf(u, "%c", *p);
    strcpy(u, "/resources");

    /* RTLD_NOW: a missing symbol (no libpython in the process) fails here, cleanly,
     * instead of aborting the process at the first call into Python. */
    lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "fmi2_host: cannot load %s: %s\n", path, dlerror());
        return 3;
    }
    {
        fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)resolve(lib, "fmi2Instantiate");
        fmi2FreeInstanceTYPE *free_instance =
            (fmi2FreeInstanceTYPE *)resolve(lib, "fmi2FreeInstance");
        fmi2SetupExperimentTYPE *setup =
            (fmi2SetupExperimentTYPE *)resolve(lib, "fmi2SetupExperiment");
        fmi2EnterInitializationModeTYPE *enter_init =
            (fmi2EnterInitializationModeTYPE *)resolve(lib, "fmi2EnterInitializationMode");
        fmi2ExitInitializationModeTYPE *exit_init =
            (fmi2ExitInitializationModeTYPE *)resolve(lib, "fmi2ExitInitializationMode");
        fmi2SetRealTYPE *set_real = (fmi2SetRealTYPE *)resolve(lib, "fmi2SetReal");
        fmi2GetRealTYPE *get_real = (fmi2GetRealTYPE *)resolve(lib, "fmi2GetReal");
        fmi2SetStringTYPE *set_string = (fmi2SetStringTYPE *)resolve(lib, "fmi2SetString");
        fmi2DoStepTYPE *do_step = (fmi2DoStepTYPE *)resolve(lib, "fmi2DoStep");
        fmi2TerminateTYPE *terminate = (fmi2TerminateTYPE *)resolve(lib, "fmi2Terminate");
        if (!instantiate || !free_instance || !setup || !enter_init || !exit_init ||
            !set_real || !get_real || !set_string || !do_step || !terminate)
            return 3;

        c = instantiate(argv[2], fmi2CoSimulation, argv[3], uri, &callbacks, fmi2False,
                        fmi2True);  /* loggingOn: pythonfmu drops all messages otherwise */
        if (c == NULL) {
            fprintf(stderr, "fmi2_host: fmi2Instantiate returned NULL (resources: %s)\n", uri);
            return 1;
        }
        t = t0;
        CHECK(setup(c, fmi2False, 0.0, t0, fmi2False, 0.0), "fmi2SetupExperiment");
        if (n_str > 0) CHECK(set_string(c, str_vr, n_str, texts), "fmi2SetString");
        if (n_real > 0) CHECK(set_real(c, real_vr, n_real, real_val), "fmi2SetReal");
        CHECK(enter_init(c), "fmi2EnterInitializationMode");
        CHECK(exit_init(c), "fmi2ExitInitializationMode");

        printf("time");
        for (i = 0; i < n_out; i++) printf(",%s", names[i]);
        printf("\n");
        for (k = 0; k <= n_steps; k++) {
            if (k > 0) {
                CHECK(do_step(c, t, h, fmi2True), "fmi2DoStep");
                t = t0 + (double)k * h;
            }
            if (n_out > 0) CHECK(get_real(c, out_vr, n_out, out_val), "fmi2GetReal");
            printf("%.17g", t);
            for (i = 0; i < n_out; i++) printf(",%.17g", out_val[i]);
            printf("\n");
        }
        CHECK(terminate(c), "fmi2Terminate");
    done:
        fflush(stdout);
        free_instance(c);
    }
    /* no dlclose: unloading would finalise the embedded interpreter for nothing */
    return rc;
}
