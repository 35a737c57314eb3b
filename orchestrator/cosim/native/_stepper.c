/* gyrobot's native stepping loop: the hot loop of orchestrator.cosim.algorithm.run_loop in C.
 *
 * The plan (which FMU steps when, which buffers each fmi2Set and fmi2Get call reads or
 * writes, the record buffers) is built once in Python by orchestrator/cosim/native/__init__.py from the
 * same Plan the Python loop uses; gyro_run() then executes steps k0 .. k1-1 exactly as
 * the Python loop does (same order of calls, same floating-point expressions for the
 * times, same conditions for decimation, refreshes, recorded-only reads and recording)
 * and returns to Python at the first failure, with what failed, where and when. The
 * library is loaded with ctypes.PyDLL (the GIL stays held, so an FMU that calls into
 * Python -- pythonfmu -- re-enters it without a GIL hand-over); the only Python API used
 * is the length of an FMI 3.0 slave's message list.
 *
 * The FMI 2.0 fmi2GetReal, fmi2SetReal, Integer and Boolean functions share one ABI
 * (component, const fmi2ValueReference*, size_t, pointer to the values): one call type
 * serves them all; FMI 3.0's fmi3Get/SetFloat64 and Int32 add nValues (= the count for
 * scalars), and fmi3Get/SetBoolean move one-byte bools, converted here from and to the
 * master's int32 store. An FMI 3.0 slot steps with fmi3DoStep and its output flags: a
 * set terminateSimulation or earlyReturn stops the loop (GYRO_STEP_FLAGS) and Python
 * decides the status, as orchestrator/cosim/fmi3.py does. The Python module object (PyInit__stepper) only makes the file an
 * importable extension module, so that setuptools builds and installs it.
 */
#include "_native.h"

#include <math.h>
#include <stdbool.h>
#include <stddef.h>

#ifdef _WIN32
#include <windows.h>
static double gyro_now(void)
{
    LARGE_INTEGER f, c;
    QueryPerformanceFrequency(&f);
    QueryPerformanceCounter(&c);
    return (double)c.QuadPart / (double)f.QuadPart;
}
#else
#include <time.h>
static double gyro_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}
#endif

typedef int (*gyro_xfer_fn)(void *, const unsigned int *, size_t, void *);
typedef int (*gyro_xfer3_fn)(void *, const unsigned int *, size_t, void *, size_t);
typedef int (*gyro_step_fn)(void *, double, double, int);
typedef int (*gyro_step3_fn)(void *, double, double, bool, bool *, bool *, bool *, double *);

/* how a call passes its values (gyro_call.kind) */
enum {
    GYRO_FMI2 = 0,      /* fn(comp, vrs, n, buf) */
    GYRO_FMI3 = 1,      /* fn(inst, vrs, n, buf, n) */
    GYRO_FMI3_SETB = 2, /* buf (int32) -> conv (bool), then fn(inst, vrs, n, conv, n) */
    GYRO_FMI3_GETB = 3  /* fn(inst, vrs, n, conv, n), then conv -> buf (int32) */
};

/* one bound fmi2Get* / fmi2Set* (fmi3Get* / fmi3Set*) call */
typedef struct {
    void *fn;
    const unsigned int *vrs;
    size_t n;
    void *buf;
    int kind;
    bool *conv; /* the bool values of an FMI 3.0 Boolean call */
} gyro_call;

/* one FMU instance in a sequence (the stepping order, or the refresh list) */
typedef struct {
    long long index; /* the slave's index in the Plan (reported on failure) */
    long long m;     /* step multiple (decimation) */
    double hm;       /* m * h */
    void *comp;
    void *step;      /* fmi2DoStep, or fmi3DoStep when fmi3 */
    int fmi3;
    bool *event, *terminate, *early; /* fmi3DoStep's output flags */
    double *last;                    /* and lastSuccessfulTime */
    PyObject *messages; /* FMI 3.0: the slave's message list (its length before a step) */
    long long n_real_in;
    const long long *real_in_idx; /* store index of each Real input's source */
    double *real_in_buf;          /* what the push call reads */
    long long n_int_in;
    const long long *int_in_idx;
    int *int_in_buf;
    long long n_push;
    const gyro_call *push;
    long long n_pull;
    const gyro_call *pull;
    long long n_pullm; /* a recorded step's pull: with the recorded-only Reals if merged */
    const gyro_call *pullm;
    long long n_rec; /* a recorded step's reads of recorded-only outputs (not merged) */
    const gyro_call *rec;
} gyro_slot;

/* where a run stopped (gyro_plan.fail_where); orchestrator/cosim/native/__init__.py names them */
enum {
    GYRO_OK = 0,
    GYRO_PUSH = 1,         /* fmi2Set* (inputs), at t_k */
    GYRO_STEP = 2,         /* fmi2DoStep, at t_k */
    GYRO_PULL = 3,         /* fmi2Get* (outputs), at t_k + h */
    GYRO_REFRESH_SET = 4,  /* fmi2Set* (feedthrough refresh), at t_k + h */
    GYRO_REFRESH_GET = 5,  /* fmi2Get* (feedthrough refresh), at t_k + h */
    GYRO_RECORDED = 6,     /* fmi2Get* (recorded outputs), at t_k + h */
    GYRO_NONFINITE = 7,    /* a non-finite value in the store after step k */
    GYRO_STEP_FLAGS = 8    /* fmi3DoStep set terminateSimulation or earlyReturn, at t_k */
};

typedef struct {
    long long n_seq;
    const gyro_slot *seq;
    long long n_refresh;
    const gyro_slot *refresh;
    int jacobi;  /* 0 Gauss-Seidel, 1 Jacobi (both Jacobi variants) */
    int uniform; /* every m == 1 */
    double t0, h;
    double *rs; /* the Real store */
    long long n_rs;
    int *is;    /* the Integer/Boolean store */
    long long every; /* record every this many steps */
    long long n_rec_real;
    const long long *rec_real_idx;
    double *rec_real; /* rows x n_rec_real, C order */
    long long n_rec_int;
    const long long *rec_int_idx;
    int *rec_int;
    long long rows; /* rows recorded so far (in and out) */
    /* timing (benchmarks): off unless timing != 0 */
    int timing;
    double t_step;    /* seconds inside fmi2DoStep */
    double t_xfer;    /* seconds inside fmi2Get* / fmi2Set* */
    long long n_xfer; /* number of fmi2Get* / fmi2Set* calls */
    /* failure report (out) */
    int fail_where;
    int fail_status;
    long long fail_slot; /* index of the slave */
    long long fail_k;    /* the step */
    long long fail_seen; /* GYRO_STEP_FLAGS: the slave's messages before that step */
} gyro_plan;

static int call(const gyro_slot *s, const gyro_call *c)
{
    size_t i;
    int st;
    switch (c->kind) {
    case GYRO_FMI2:
        return ((gyro_xfer_fn)c->fn)(s->comp, c->vrs, c->n, c->buf);
    case GYRO_FMI3:
        return ((gyro_xfer3_fn)c->fn)(s->comp, c->vrs, c->n, c->buf, c->n);
    case GYRO_FMI3_SETB:
        for (i = 0; i < c->n; i++)
            c->conv[i] = ((const int *)c->buf)[i] != 0;
        return ((gyro_xfer3_fn)c->fn)(s->comp, c->vrs, c->n, c->conv, c->n);
    default: /* GYRO_FMI3_GETB */
        st = ((gyro_xfer3_fn)c->fn)(s->comp, c->vrs, c->n, c->conv, c->n);
        for (i = 0; i < c->n; i++)
            ((int *)c->buf)[i] = c->conv[i];
        return st;
    }
}

static int calls(gyro_plan *p, const gyro_slot *s, const gyro_call *c, long long n)
{
    int worst = 0;
    for (long long j = 0; j < n; j++) {
        int st;
        if (p->timing) {
            double a = gyro_now();
            st = call(s, &c[j]);
            p->t_xfer += gyro_now() - a;
            p->n_xfer++;
        } else {
            st = call(s, &c[j]);
        }
        if (st > worst)
            worst = st;
    }
    return worst;
}

static void gather(const gyro_plan *p, const gyro_slot *s)
{
    for (long long j = 0; j < s->n_real_in; j++)
        s->real_in_buf[j] = p->rs[s->real_in_idx[j]];
    for (long long j = 0; j < s->n_int_in; j++)
        s->int_in_buf[j] = p->is[s->int_in_idx[j]];
}

static int step_call(const gyro_slot *s, double t)
{
    if (s->fmi3)
        return ((gyro_step3_fn)s->step)(s->comp, t, s->hm, true, s->event, s->terminate,
                                         s->early, s->last);
    return ((gyro_step_fn)s->step)(s->comp, t, s->hm, 1);
}

/* the slot's doStep at t: its status, or GYRO_FLAGGED (> any status) when an FMI 3.0
 * step set terminateSimulation or earlyReturn (its status then in *status) */
#define GYRO_FLAGGED 100
static int step(gyro_plan *p, const gyro_slot *s, double t, int *status)
{
    int st;
    long long seen = s->messages ? (long long)PyList_GET_SIZE(s->messages) : 0;
    if (p->timing) {
        double a = gyro_now();
        st = step_call(s, t);
        p->t_step += gyro_now() - a;
    } else {
        st = step_call(s, t);
    }
    *status = st;
    if (s->fmi3 && (*s->terminate || *s->early)) {
        p->fail_seen = seen;
        return GYRO_FLAGGED;
    }
    return st;
}

static long long step_failed(gyro_plan *p, int st, int status, const gyro_slot *s,
                             long long k);

static long long fail(gyro_plan *p, int where, int status, long long slot, long long k)
{
    p->fail_where = where;
    p->fail_status = status;
    p->fail_slot = slot;
    p->fail_k = k;
    return -1;
}

static long long step_failed(gyro_plan *p, int st, int status, const gyro_slot *s,
                             long long k)
{
    return fail(p, st == GYRO_FLAGGED ? GYRO_STEP_FLAGS : GYRO_STEP, status, s->index, k);
}

/* the layouts this file was compiled with: orchestrator/cosim/native/__init__.py refuses a stale build
 * (gyro_abi() is in _native.c) */
GYRO_EXPORT long long gyro_sizeof_plan(void) { return (long long)sizeof(gyro_plan); }
GYRO_EXPORT long long gyro_sizeof_slot(void) { return (long long)sizeof(gyro_slot); }
GYRO_EXPORT long long gyro_sizeof_call(void) { return (long long)sizeof(gyro_call); }

/* The bias of one timed interval (benchmarks): the mean, over n back-to-back pairs of
 * gyro_now() with nothing between them, of the time they measure -- what each timed
 * call's reading (t_step, t_xfer) holds beyond the call itself, in seconds. */
GYRO_EXPORT double gyro_timer_bias(long long n)
{
    double sum = 0.0;
    for (long long i = 0; i < n; i++) {
        double a = gyro_now();
        sum += gyro_now() - a;
    }
    return n > 0 ? sum / (double)n : 0.0;
}

/* The three phases of a slot's step; each returns 0, or -1 with the fail_* fields set. */
static long long push(gyro_plan *p, const gyro_slot *s, long long k)
{
    int st;
    gather(p, s);
    return (st = calls(p, s, s->push, s->n_push)) > 1 ? fail(p, GYRO_PUSH, st, s->index, k)
                                                      : 0;
}

static long long advance(gyro_plan *p, const gyro_slot *s, double t, long long k)
{
    int status, st = step(p, s, t, &status);
    return st > 1 ? step_failed(p, st, status, s, k) : 0;
}

static long long pull(gyro_plan *p, const gyro_slot *s, long long k, int recorded)
{
    int st = recorded ? calls(p, s, s->pullm, s->n_pullm) : calls(p, s, s->pull, s->n_pull);
    return st > 1 ? fail(p, GYRO_PULL, st, s->index, k) : 0;
}

/* Steps k0 .. k1-1. Returns k1, or -1 with the fail_* fields set. */
GYRO_EXPORT long long gyro_run(gyro_plan *p, long long k0, long long k1)
{
    const int uniform = p->uniform;
    p->fail_where = GYRO_OK;
    for (long long k = k0; k < k1; k++) {
        const double t = p->t0 + (double)k * p->h;
        const long long q = k + 1;
        const int recorded = q % p->every == 0; /* this step's row is recorded */
        int st;
#define STARTS(s) (uniform || k % (s)->m == 0) /* the slot steps from t_k */
#define ENDS(s) (uniform || q % (s)->m == 0)   /* its step ends at t_{k+1} */
        if (p->jacobi) { /* every input from t_k: all set, all step, all read */
            for (long long i = 0; i < p->n_seq; i++)
                if (STARTS(&p->seq[i]) && push(p, &p->seq[i], k) < 0)
                    return -1;
            for (long long i = 0; i < p->n_seq; i++)
                if (STARTS(&p->seq[i]) && advance(p, &p->seq[i], t, k) < 0)
                    return -1;
            for (long long i = 0; i < p->n_seq; i++)
                if (ENDS(&p->seq[i]) && pull(p, &p->seq[i], k, recorded) < 0)
                    return -1;
        } else { /* Gauss-Seidel: one slot after the other */
            for (long long i = 0; i < p->n_seq; i++) {
                const gyro_slot *s = &p->seq[i];
                if (STARTS(s) && (push(p, s, k) < 0 || advance(p, s, t, k) < 0))
                    return -1;
                if (ENDS(s) && pull(p, s, k, recorded) < 0)
                    return -1;
            }
        }
        for (long long i = 0; i < p->n_refresh; i++) {
            const gyro_slot *s = &p->refresh[i];
            if (ENDS(s)) {
                gather(p, s);
                if ((st = calls(p, s, s->push, s->n_push)) > 1)
                    return fail(p, GYRO_REFRESH_SET, st, s->index, k);
                if ((st = calls(p, s, s->pull, s->n_pull)) > 1)
                    return fail(p, GYRO_REFRESH_GET, st, s->index, k);
            }
        }
        for (long long i = 0; i < p->n_seq; i++) { /* recorded-only outputs */
            const gyro_slot *s = &p->seq[i];
            if (s->n_rec == 0)
                continue;
            const int due = uniform ? recorded
                                    : (q % s->m == 0 && (p->every - q % p->every) % p->every < s->m);
            if (due && (st = calls(p, s, s->rec, s->n_rec)) > 1)
                return fail(p, GYRO_RECORDED, st, s->index, k);
        }
        for (long long j = 0; j < p->n_rs; j++) {
            if (!isfinite(p->rs[j]))
                return fail(p, GYRO_NONFINITE, 0, -1, k);
        }
        if (recorded) {
            double *rr = p->rec_real + p->rows * p->n_rec_real;
            int *ri = p->rec_int + p->rows * p->n_rec_int;
            for (long long j = 0; j < p->n_rec_real; j++)
                rr[j] = p->rs[p->rec_real_idx[j]];
            for (long long j = 0; j < p->n_rec_int; j++)
                ri[j] = p->is[p->rec_int_idx[j]];
            p->rows++;
        }
    }
    return k1;
#undef STARTS
#undef ENDS
}
