/* gyrobot's compiled stepping loop: the accelerator of the reference loop
 * (orchestrator/cosim/loop.py, the specification; docs/system.md "Coupling semantics").
 *
 * The plan (which FMU steps when, which buffers each fmi2Set and fmi2Get call reads or
 * writes, the recorder's buffers) is built once in Python by
 * orchestrator/cosim/native/loop.py from the same Plan the reference loop uses;
 * gyro_run() then executes steps k0 .. k1-1 exactly as the reference loop does (same
 * calls in the same order, same floating-point expressions for the times, same
 * conditions for decimation, refreshes, recorded-only reads and recording) and returns
 * to Python at the first failure, with what failed, where and when. The library is
 * loaded with ctypes.PyDLL (the GIL stays held, so an FMU that calls into Python --
 * pythonfmu -- re-enters it without a GIL hand-over); the only Python API used is the
 * length of an FMI 3.0 slave's message list.
 *
 * The FMI 2.0 fmi2GetReal, fmi2SetReal, Integer and Boolean functions share one ABI
 * (component, const fmi2ValueReference*, size_t, pointer to the values): one call type
 * serves them all; FMI 3.0's fmi3Get/SetFloat64 and Int32 add nValues (= the count for
 * scalars), and fmi3Get/SetBoolean move one-byte bools, converted here from and to the
 * master's int32 store. An FMI 3.0 slot steps with fmi3DoStep and its output flags: a
 * set terminateSimulation or earlyReturn stops the loop (GYRO_STEP_FLAGS) and Python
 * decides the status, as orchestrator/cosim/fmi3.py does.
 *
 * The loop body is _loop.h, compiled twice: gyro_run (production, no timers) and
 * gyro_run_timed (benchmarks: the time inside the DoStep and the get/set calls).
 * gyro_field() exports the offset of every field of the structures below, which
 * orchestrator/cosim/native/lib.py compares with its ctypes mirror field by field.
 */
#include "_native.h"

#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <string.h>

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
    long long n_rec; /* the reads of its recorded-only outputs (0 without a recorder) */
    const gyro_call *rec;
} gyro_slot;

/* where a run stopped (gyro_plan.fail_where); orchestrator/cosim/native/loop.py names them */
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

/* the supervision record: the call about to be made, written before each one (a
 * supervising parent reads it from shared memory when the process dies or hangs;
 * orchestrator/cosim/where.py) */
typedef struct {
    long long seq;  /* incremented at every mark */
    long long k;    /* the step */
    long long slot; /* the slave's index in the Plan */
    long long call; /* GYRO_PUSH ... GYRO_RECORDED */
    double t;       /* unused here (the Python marks' time) */
} gyro_where;

typedef struct {
    long long n_seq;
    const gyro_slot *seq;
    long long n_refresh;
    const gyro_slot *refresh;
    int jacobi; /* 0 Gauss-Seidel, 1 Jacobi (both Jacobi variants) */
    double t0, h;
    double *rs; /* the Real store */
    long long n_rs;
    int *ints;  /* the Integer/Boolean store */
    long long every; /* the recorder's record_every (n_steps + 1 without a recorder) */
    long long n_rec_real;
    const long long *rec_real_idx;
    double *rec_real; /* rows x n_rec_real, C order */
    long long n_rec_int;
    const long long *rec_int_idx;
    int *rec_int;
    long long rows; /* rows recorded so far (in and out) */
    /* failure report (out) */
    int fail_where;
    int fail_status;
    long long fail_slot; /* index of the slave */
    long long fail_k;    /* the step */
    long long fail_seen; /* GYRO_STEP_FLAGS: the slave's messages before that step */
    /* the second recording (a StepRecorder: the metrics' variables, every step), laid
     * out as the first; every2 = 2^62 without one (never due) */
    long long every2;
    long long n_rec2_real;
    const long long *rec2_real_idx;
    double *rec2_real;
    long long n_rec2_int;
    const long long *rec2_int_idx;
    int *rec2_int;
    long long rows2;
    gyro_where *where; /* the call about to be made (orchestrator/cosim/where.py) */
} gyro_plan;

/* what gyro_run_timed measures (benchmarks) */
typedef struct {
    double t_step;    /* seconds inside fmi2DoStep */
    double t_xfer;    /* seconds inside fmi2Get* / fmi2Set* */
    long long n_xfer; /* number of fmi2Get* / fmi2Set* calls */
} gyro_timers;

/* every field's offset, and each structure's size (field "sizeof") */
typedef struct {
    const char *type, *field;
    long long offset;
} gyro_field_t;

#define GYRO_F(T, f) {#T, #f, (long long)offsetof(T, f)}
#define GYRO_SIZE(T) {#T, "sizeof", (long long)sizeof(T)}
static const gyro_field_t gyro_fields[] = {
    GYRO_SIZE(gyro_call), GYRO_F(gyro_call, fn), GYRO_F(gyro_call, vrs),
    GYRO_F(gyro_call, n), GYRO_F(gyro_call, buf), GYRO_F(gyro_call, kind),
    GYRO_F(gyro_call, conv),
    GYRO_SIZE(gyro_slot), GYRO_F(gyro_slot, index), GYRO_F(gyro_slot, m),
    GYRO_F(gyro_slot, hm), GYRO_F(gyro_slot, comp), GYRO_F(gyro_slot, step),
    GYRO_F(gyro_slot, fmi3), GYRO_F(gyro_slot, event), GYRO_F(gyro_slot, terminate),
    GYRO_F(gyro_slot, early), GYRO_F(gyro_slot, last), GYRO_F(gyro_slot, messages),
    GYRO_F(gyro_slot, n_real_in), GYRO_F(gyro_slot, real_in_idx),
    GYRO_F(gyro_slot, real_in_buf), GYRO_F(gyro_slot, n_int_in),
    GYRO_F(gyro_slot, int_in_idx), GYRO_F(gyro_slot, int_in_buf),
    GYRO_F(gyro_slot, n_push), GYRO_F(gyro_slot, push), GYRO_F(gyro_slot, n_pull),
    GYRO_F(gyro_slot, pull), GYRO_F(gyro_slot, n_rec), GYRO_F(gyro_slot, rec),
    GYRO_SIZE(gyro_plan), GYRO_F(gyro_plan, n_seq), GYRO_F(gyro_plan, seq),
    GYRO_F(gyro_plan, n_refresh), GYRO_F(gyro_plan, refresh), GYRO_F(gyro_plan, jacobi),
    GYRO_F(gyro_plan, t0), GYRO_F(gyro_plan, h), GYRO_F(gyro_plan, rs),
    GYRO_F(gyro_plan, n_rs), GYRO_F(gyro_plan, ints), GYRO_F(gyro_plan, every),
    GYRO_F(gyro_plan, n_rec_real), GYRO_F(gyro_plan, rec_real_idx),
    GYRO_F(gyro_plan, rec_real), GYRO_F(gyro_plan, n_rec_int),
    GYRO_F(gyro_plan, rec_int_idx), GYRO_F(gyro_plan, rec_int), GYRO_F(gyro_plan, rows),
    GYRO_F(gyro_plan, fail_where), GYRO_F(gyro_plan, fail_status),
    GYRO_F(gyro_plan, fail_slot), GYRO_F(gyro_plan, fail_k), GYRO_F(gyro_plan, fail_seen),
    GYRO_F(gyro_plan, every2), GYRO_F(gyro_plan, n_rec2_real),
    GYRO_F(gyro_plan, rec2_real_idx), GYRO_F(gyro_plan, rec2_real),
    GYRO_F(gyro_plan, n_rec2_int), GYRO_F(gyro_plan, rec2_int_idx),
    GYRO_F(gyro_plan, rec2_int), GYRO_F(gyro_plan, rows2),
    GYRO_F(gyro_plan, where),
    GYRO_SIZE(gyro_where), GYRO_F(gyro_where, seq), GYRO_F(gyro_where, k),
    GYRO_F(gyro_where, slot), GYRO_F(gyro_where, call), GYRO_F(gyro_where, t),
    GYRO_SIZE(gyro_timers), GYRO_F(gyro_timers, t_step), GYRO_F(gyro_timers, t_xfer),
    GYRO_F(gyro_timers, n_xfer),
};
#undef GYRO_F
#undef GYRO_SIZE

/* Entry i of the layout table: 1 and its structure, field and offset (or size), or 0
 * past the end. */
GYRO_EXPORT int gyro_field(long long i, const char **type, const char **field,
                           long long *offset)
{
    if (i < 0 || i >= (long long)(sizeof gyro_fields / sizeof gyro_fields[0]))
        return 0;
    *type = gyro_fields[i].type;
    *field = gyro_fields[i].field;
    *offset = gyro_fields[i].offset;
    return 1;
}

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

static void gather(const gyro_plan *p, const gyro_slot *s)
{
    for (long long j = 0; j < s->n_real_in; j++)
        s->real_in_buf[j] = p->rs[s->real_in_idx[j]];
    for (long long j = 0; j < s->n_int_in; j++)
        s->int_in_buf[j] = p->ints[s->int_in_idx[j]];
}

/* one row of a recording: the stores' values at its indices, into row *rows */
static void record_row(const gyro_plan *p, long long n_real, const long long *real_idx,
                       double *real, long long n_int, const long long *int_idx, int *ints,
                       long long *rows)
{
    double *rr = real + *rows * n_real;
    int *ri = ints + *rows * n_int;
    for (long long j = 0; j < n_real; j++)
        rr[j] = p->rs[real_idx[j]];
    for (long long j = 0; j < n_int; j++)
        ri[j] = p->ints[int_idx[j]];
    (*rows)++;
}

static int step_call(const gyro_slot *s, double t)
{
    if (s->fmi3)
        return ((gyro_step3_fn)s->step)(s->comp, t, s->hm, true, s->event, s->terminate,
                                         s->early, s->last);
    return ((gyro_step_fn)s->step)(s->comp, t, s->hm, 1);
}

static long long fail(gyro_plan *p, int where, int status, long long slot, long long k)
{
    p->fail_where = where;
    p->fail_status = status;
    p->fail_slot = slot;
    p->fail_k = k;
    return -1;
}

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

#define GYRO_TIMED 0
#include "_loop.h"
#undef GYRO_TIMED
#define GYRO_TIMED 1
#include "_loop.h"
#undef GYRO_TIMED

/* the supervision record of a plan built without one (a benchmark's own plan) */
static gyro_where gyro_no_where;

/* the defaults of a plan built without them (a benchmark's own plan): a supervision
 * record, and no second recording (every2 = 0 would divide by zero) */
static void defaults(gyro_plan *p)
{
    if (!p->where)
        p->where = &gyro_no_where;
    if (p->every2 <= 0)
        p->every2 = 1LL << 62;
}

/* Steps k0 .. k1-1. Returns k1, or -1 with the fail_* fields set. */
GYRO_EXPORT long long gyro_run(gyro_plan *p, long long k0, long long k1)
{
    defaults(p);
    return run_steps(p, NULL, k0, k1);
}

/* gyro_run with the time inside the calls added to *tm. */
GYRO_EXPORT long long gyro_run_timed(gyro_plan *p, gyro_timers *tm, long long k0,
                                     long long k1)
{
    defaults(p);
    return run_steps_timed(p, tm, k0, k1);
}
