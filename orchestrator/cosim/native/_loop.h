/* The body of the compiled stepping loop, included twice by _stepper.c: with
 * GYRO_TIMED 0 (run_steps, behind gyro_run) and 1 (run_steps_timed, behind
 * gyro_run_timed, which adds the time inside the calls to a gyro_timers). The steps are
 * those of orchestrator/cosim/loop.py (do_step), named the same. */
#if GYRO_TIMED
#define GYRO_FN(name) name##_timed
#define GYRO_TIME(acc, expr)              \
    do {                                  \
        double gyro_a = gyro_now();       \
        expr;                             \
        tm->acc += gyro_now() - gyro_a;   \
    } while (0)
#define GYRO_COUNT() (tm->n_xfer++)
#else
#define GYRO_FN(name) name
#define GYRO_TIME(acc, expr) expr
#define GYRO_COUNT() ((void)tm)
#endif

#ifndef GYRO_MARK
/* the supervision record: slot s is about to make call c in step kk */
#define GYRO_MARK(p, c, s, kk)                                                 \
    ((p)->where->k = (kk), (p)->where->slot = (s)->index, (p)->where->call = (c), \
     (p)->where->seq++)
#endif

/* the worst status of the calls c[0 .. n-1] */
static int GYRO_FN(calls)(gyro_timers *tm, const gyro_slot *s, const gyro_call *c,
                          long long n)
{
    int worst = 0;
    for (long long j = 0; j < n; j++) {
        int st;
        GYRO_TIME(t_xfer, st = call(s, &c[j]));
        GYRO_COUNT();
        if (st > worst)
            worst = st;
    }
    return worst;
}

/* set inputs: gather from the stores, then the slot's push calls */
static long long GYRO_FN(set_inputs)(gyro_plan *p, gyro_timers *tm, const gyro_slot *s,
                                     long long k)
{
    int st;
    GYRO_MARK(p, GYRO_PUSH, s, k);
    gather(p, s);
    st = GYRO_FN(calls)(tm, s, s->push, s->n_push);
    return st > 1 ? fail(p, GYRO_PUSH, st, s->index, k) : 0;
}

/* step: fmi2DoStep / fmi3DoStep from t; a set terminateSimulation or earlyReturn of an
 * FMI 3.0 step stops the loop (GYRO_STEP_FLAGS, its status in fail_status); either stop
 * keeps the length of the slave's message list before the step in fail_seen (Python
 * decides whether it is an FMU-requested end: orchestrator/cosim/ending.py) */
static long long GYRO_FN(step)(gyro_plan *p, gyro_timers *tm, const gyro_slot *s, double t,
                               long long k)
{
    int st;
    long long seen = s->messages ? (long long)PyList_GET_SIZE(s->messages) : 0;
    (void)tm; /* unused when not timed */
    GYRO_MARK(p, GYRO_STEP, s, k);
    GYRO_TIME(t_step, st = step_call(s, t));
    if (s->fmi3 && (*s->terminate || *s->early)) {
        p->fail_seen = seen;
        return fail(p, GYRO_STEP_FLAGS, st, s->index, k);
    }
    if (st > 1) {
        p->fail_seen = seen;
        return fail(p, GYRO_STEP, st, s->index, k);
    }
    return 0;
}

/* get outputs: the slot's pull calls */
static long long GYRO_FN(get_outputs)(gyro_plan *p, gyro_timers *tm, const gyro_slot *s,
                                      long long k)
{
    int st;
    GYRO_MARK(p, GYRO_PULL, s, k);
    st = GYRO_FN(calls)(tm, s, s->pull, s->n_pull);
    return st > 1 ? fail(p, GYRO_PULL, st, s->index, k) : 0;
}

/* feedthrough refresh: inputs set again and outputs read again, without a step */
static long long GYRO_FN(refresh)(gyro_plan *p, gyro_timers *tm, const gyro_slot *s,
                                  long long k)
{
    int st;
    GYRO_MARK(p, GYRO_REFRESH_SET, s, k);
    gather(p, s);
    if ((st = GYRO_FN(calls)(tm, s, s->push, s->n_push)) > 1)
        return fail(p, GYRO_REFRESH_SET, st, s->index, k);
    if ((st = GYRO_FN(calls)(tm, s, s->pull, s->n_pull)) > 1)
        return fail(p, GYRO_REFRESH_GET, st, s->index, k);
    return 0;
}

static long long GYRO_FN(run_steps)(gyro_plan *p, gyro_timers *tm, long long k0,
                                    long long k1)
{
    p->fail_where = GYRO_OK;
    for (long long k = k0; k < k1; k++) {
        const double t = p->t0 + (double)k * p->h;
        const long long n = k + 1; /* the step count at the end of the step */
        int st;
#define STARTS(s) (k % (s)->m == 0) /* the slot steps from t_k */
#define ENDS(s) (n % (s)->m == 0)   /* its step ends at t_{k+1} */
#define DUE(e, s) (((e) - n % (e)) % (e) < (s)->m) /* count e*j in n .. n+m-1 */
        if (p->jacobi) { /* every input from t_k: all set, all step, all read */
            for (long long i = 0; i < p->n_seq; i++)
                if (STARTS(&p->seq[i]) && GYRO_FN(set_inputs)(p, tm, &p->seq[i], k) < 0)
                    return -1;
            for (long long i = 0; i < p->n_seq; i++)
                if (STARTS(&p->seq[i]) && GYRO_FN(step)(p, tm, &p->seq[i], t, k) < 0)
                    return -1;
            for (long long i = 0; i < p->n_seq; i++)
                if (ENDS(&p->seq[i]) && GYRO_FN(get_outputs)(p, tm, &p->seq[i], k) < 0)
                    return -1;
        } else { /* Gauss-Seidel: one slot after the other */
            for (long long i = 0; i < p->n_seq; i++) {
                const gyro_slot *s = &p->seq[i];
                if (STARTS(s) && (GYRO_FN(set_inputs)(p, tm, s, k) < 0 ||
                                  GYRO_FN(step)(p, tm, s, t, k) < 0))
                    return -1;
                if (ENDS(s) && GYRO_FN(get_outputs)(p, tm, s, k) < 0)
                    return -1;
            }
        }
        for (long long i = 0; i < p->n_refresh; i++)
            if (ENDS(&p->refresh[i]) && GYRO_FN(refresh)(p, tm, &p->refresh[i], k) < 0)
                return -1;
        for (long long i = 0; i < p->n_seq; i++) { /* recorded-only reads */
            const gyro_slot *s = &p->seq[i];
            /* due: its step ends now and a recorded count (of either recording) falls
             * before its next one */
            if (s->n_rec && ENDS(s) && (DUE(p->every, s) || DUE(p->every2, s)) &&
                (GYRO_MARK(p, GYRO_RECORDED, s, k),
                 st = GYRO_FN(calls)(tm, s, s->rec, s->n_rec)) > 1)
                return fail(p, GYRO_RECORDED, st, s->index, k);
        }
        for (long long j = 0; j < p->n_rs; j++) /* NaN check */
            if (!isfinite(p->rs[j]))
                return fail(p, GYRO_NONFINITE, 0, -1, k);
        if (n % p->every == 0) /* observe: the recorder's row */
            record_row(p, p->n_rec_real, p->rec_real_idx, p->rec_real, p->n_rec_int,
                       p->rec_int_idx, p->rec_int, &p->rows);
        if (n % p->every2 == 0) /* and the second recording's */
            record_row(p, p->n_rec2_real, p->rec2_real_idx, p->rec2_real, p->n_rec2_int,
                       p->rec2_int_idx, p->rec2_int, &p->rows2);
#undef DUE
#undef STARTS
#undef ENDS
    }
    return k1;
}

#undef GYRO_FN
#undef GYRO_TIME
#undef GYRO_COUNT
