/* seat_controller.c: mpc-osqp, exported by the seat workbench for a microcontroller (single precision).
 * Kalman measurement update; the pre-stabilised, move-blocked QP (u_k = -K x_k + c_k, c held over the
 * blocks 1+1+2 of the N = 4 steps; z = [V (kN), e'], 4 variables, 17 one-sided rows
 * A z <= b(x0, u_prev)) solved by a primal active-set method on its dual; the previous correction
 * plan shifted by one step on failure; slew and force clipping; time update.  States: #
 * Generated from controllers/export/templates/mpc_mcu.c.in (controllers/export/c_mpc_mcu.py). */
#ifdef SEAT_CTRL_TIMING
/* A timing build (benchmarks/bench_mpc_mcu.py): cc -DSEAT_CTRL_TIMING -D_POSIX_C_SOURCE=199309L; POSIX clocks,
 * so it is not part of the C99 build. */
#include <time.h>
#endif
#include <math.h>
#include <string.h>
#include "seat_controller.h"

typedef float seat_real;
#define SEAT_CTRL_MCU 1  /* the MCU MPC export (controllers.export.c_mpc_mcu.MCU_MARK) */
#define NX 47
#define NH 4
#define NB 3
#define NZ 4
#define M 17
#define SLACK_ROW 8
#define MAX_ITER 60
#define WMAX (NZ + 1)  /* NZ independent rows, and one dependent row entering */
#define KN ((seat_real)#)

const char *const seat_ctrl_measurements[SEAT_CTRL_NY] = {"floor_acc", "seat_acc", "stroke"};
const double seat_ctrl_sample_time_s = #;

/* Measurement offsets, calibration at rest and the NaN guard (docs/export.md, "Wiring"). */
#ifndef SEAT_CTRL_HOLD_STEPS
#define SEAT_CTRL_HOLD_STEPS 2L   /* # s: the command holds this many faulted steps ... */
#endif
#ifndef SEAT_CTRL_DECAY_STEPS
#define SEAT_CTRL_DECAY_STEPS 10L  /* # s: ... then falls linearly to 0 over this many */
#endif

static double seat_guard_offsets[SEAT_CTRL_NY];  /* subtracted from y before every step */
static double seat_guard_last[SEAT_CTRL_NY];     /* each channel's last finite value, offsets removed */
static unsigned long seat_guard_faults;          /* steps whose y held a non-finite value */
static long seat_guard_run;                      /* consecutive faulted steps up to this one */
static double seat_guard_held;                   /* the command of the last sound step, N */

static int seat_guard_finite(double v)
{
    return v == v && v - v == 0;  /* not NaN, not infinite (C99 isfinite without libm or type rules) */
}

void seat_ctrl_set_offsets(const double offsets[SEAT_CTRL_NY])
{
    int i;
    for (i = 0; i < SEAT_CTRL_NY; ++i) {
        seat_guard_offsets[i] = (double)offsets[i];
    }
}

int seat_ctrl_calibrate(const double *rows, int n)
{
    double sum[SEAT_CTRL_NY];
    int i, k;
    if (rows == 0 || n < 1) {
        return SEAT_CTRL_CALIBRATE_EMPTY;
    }
    for (k = 0; k < n; ++k) {
        for (i = 0; i < SEAT_CTRL_NY; ++i) {
            if (!seat_guard_finite((double)rows[(long)k * SEAT_CTRL_NY + i])) {
                return SEAT_CTRL_CALIBRATE_NONFINITE;
            }
        }
    }
    for (i = 0; i < SEAT_CTRL_NY; ++i) {
        sum[i] = 0;
    }
    for (k = 1; k < n; ++k) {  /* about the first row: its digits are kept */
        for (i = 0; i < SEAT_CTRL_NY; ++i) {
            sum[i] += (double)rows[(long)k * SEAT_CTRL_NY + i] - (double)rows[i];
        }
    }
    for (i = 0; i < SEAT_CTRL_NY; ++i) {
        seat_guard_offsets[i] = (double)rows[i] + sum[i] / n;
    }
    return 0;
}

unsigned long seat_ctrl_fault_count(void)
{
    return seat_guard_faults;
}

static void seat_guard_reset(void)
{
    int i;
    for (i = 0; i < SEAT_CTRL_NY; ++i) {
        seat_guard_last[i] = 0;
    }
    seat_guard_faults = 0;
    seat_guard_run = 0;
    seat_guard_held = 0;
}

static int seat_guard_input(const double y[SEAT_CTRL_NY], double yc[SEAT_CTRL_NY])
{
    int i, faulted = 0;
    for (i = 0; i < SEAT_CTRL_NY; ++i) {
        double v = (double)y[i] - seat_guard_offsets[i];
        if (seat_guard_finite(v)) {
            seat_guard_last[i] = v;
        } else {
            faulted = 1;
        }
        yc[i] = seat_guard_last[i];
    }
    if (faulted) {
        seat_guard_faults++;
        seat_guard_run++;
    } else {
        seat_guard_run = 0;
    }
    return faulted;
}

static double seat_guard_output(int faulted, double command)
{
    long k;
    if (!faulted) {
        seat_guard_held = command;
        return command;
    }
    k = seat_guard_run - SEAT_CTRL_HOLD_STEPS;  /* faulted steps beyond the hold */
    if (k <= 0) {
        return seat_guard_held;
    }
    if (k >= SEAT_CTRL_DECAY_STEPS) {
        return 0;
    }
    return seat_guard_held * (double)(SEAT_CTRL_DECAY_STEPS - k) / (double)SEAT_CTRL_DECAY_STEPS;
}

/* The end-stop guard (controllers/endstop.py), after the law. */
#include <math.h>
static const double EG_ALPHA = #;
static const double EG_TS = #;
static const double EG_TRAVEL = #;
static const double EG_MARGIN = #;
static const double EG_ZONE = #;
static const double EG_MASS = #;
static const double EG_ON = #;
static const double EG_FULL = #;
static const double EG_KS = #;
static const double EG_CS = #;
static const double EG_FLOOR = #;
static const double EG_FADE = #;
static const double EG_FADE_ON = #;
static const double EG_FADE_FULL = #;
/* the stroke stiffening (controllers/stiffening.py): the law's stiffening force df, the caller's
 * EG_ST_TERMS products, added by S(stroke r.m.s. envelope; EG_ST_FROM, EG_ST_TO); the envelope's
 * pole is EG_ST_BA while the stroke's square is above it, EG_ST_B otherwise */
#define EG_ST_TERMS 47
static const double EG_ST_B = #;
static const double EG_ST_BA = #;
static const double EG_ST_FROM = #;
static const double EG_ST_TO = #;
/* the stiffening counts where df slows the stroke's motion and fades, over +-EG_ST_V of stroke velocity,
 * where it pushes along it (workbench.physics.guard.stiffened_force_n) */
static const double EG_ST_V = #;
static const double EG_LIMIT = #;
static const double EG_DMIN = #;
/* the floor on d falls from EG_DMIN at low stroke speed to EG_DMIN_FAST above EG_DFLOOR_V2
 * (workbench.physics.guard.distance_floor_m) */
static const double EG_DMIN_FAST = #;
static const double EG_DFLOOR_V1 = #;
static const double EG_DFLOOR_V2 = #;
static const double EG_ENGAGE = #;
static double eg_v, eg_s_prev;
static double eg_c;  /* the last correction (workbench.physics.guard.engaged_force_n) */
static int eg_started;
static double eg_ms;  /* the stroke's mean-square envelope, m^2 */

static void seat_endstop_reset(void)
{
    eg_v = 0; eg_s_prev = 0; eg_started = 0;
    eg_ms = 0;
    eg_c = 0;
}

static double eg_smooth(double x, double lo, double hi)
{
    double t = (x - lo) / (hi - lo);
    if (t <= 0) return 0;
    if (t >= 1) return 1;
    return t * t * (# - # * t);
}

static double seat_endstop(double f, double df, double s, double a_floor)
{
    double sv, d, a_req, passive, a_law, w, wp, start, brake, as, av, out, dmin;
    double f0, c_t, c, ac, ap, ve, frac;
    double af;
    double sq, b, ws;
    if (eg_started) {
        eg_v = EG_ALPHA * eg_v + (# - EG_ALPHA) * (s - eg_s_prev) / EG_TS;
    }
    eg_s_prev = s; eg_started = 1;
    sq = s * s;
    b = sq > eg_ms ? EG_ST_BA : EG_ST_B;
    eg_ms = b * eg_ms + (# - b) * sq;
    if (df != 0) {  /* the stroke stiffening */
        ws = eg_smooth(sqrt(eg_ms), EG_ST_FROM, EG_ST_TO);
        ws *= eg_smooth(df > 0 ? -eg_v : eg_v, -EG_ST_V, EG_ST_V);
        f += ws * df;
    }
    af = a_floor < 0 ? -a_floor : a_floor;
    f *= # - EG_FADE * eg_smooth(af, EG_FADE_ON, EG_FADE_FULL);  /* the shock fade: the law's force while the floor pushes */
    f0 = f;
    sv = eg_v > 0 ? # : (eg_v < 0 ? # : #);
    av = eg_v < 0 ? -eg_v : eg_v;
    dmin = EG_DMIN;
    dmin -= (EG_DMIN - EG_DMIN_FAST) * eg_smooth(av, EG_DFLOOR_V1, EG_DFLOOR_V2);
    d = EG_TRAVEL - EG_MARGIN - sv * s;
    if (d < dmin) d = dmin;
    a_req = eg_v * eg_v / (# * d);
    passive = EG_KS * s + EG_CS * eg_v;
    a_law = -sv * (f - passive) / EG_MASS;
    if (a_law < 0) a_law = 0;
    if (sv * a_floor > 0) a_law += EG_FLOOR * (sv * a_floor);  /* the floor's own deceleration of the stroke */
    w = eg_smooth(a_req - a_law, EG_ON, EG_FULL);
    as = s < 0 ? -s : s;
    start = EG_TRAVEL - EG_MARGIN - EG_ZONE;
    wp = eg_smooth(as, start, EG_TRAVEL - EG_MARGIN);
    if (wp > w) w = wp;
    brake = passive - EG_MASS * eg_v * av / (# * d);
    if (as > start) brake -= (s > 0 ? # : (s < 0 ? # : #)) * EG_KS * (as - start);
    out = f + w * (brake - f);
    if (out > EG_LIMIT) out = EG_LIMIT;
    if (out < -EG_LIMIT) out = -EG_LIMIT;
    /* a growing correction, outside the zone, reached over about EG_ENGAGE x the time to the stop */
    c_t = out - f0;
    c = c_t;
    ac = c_t < 0 ? -c_t : c_t;
    ap = eg_c < 0 ? -eg_c : eg_c;
    if (as < start && (ac > ap || c_t * eg_c < 0)) {
        ve = av > # ? av : #;
        frac = EG_TS * ve / (EG_ENGAGE * d);  /* d: the distance to the stop of a_req, above */
        if (frac > #) frac = #;
        c = eg_c + frac * (c_t - eg_c);
    }
    eg_c = c;
    out = f0 + c;
    if (out > EG_LIMIT) out = EG_LIMIT;
    if (out < -EG_LIMIT) out = -EG_LIMIT;
    return out;
}

static const seat_real AD[2209] = {
    #, ...
};
static const seat_real BD[47] = {
    #, ...
};
static const seat_real LK[141] = {
    #, ...
};
static const seat_real CM[141] = {
    #, ...
};
static const seat_real DM[3] = {
    #, ...
};
static const seat_real KFB[47] = {
    #, ...
};
static const seat_real ZF_X[188] = {
    #, ...
};
static const seat_real ZF_0[4] = {
    #, ...
};
static const seat_real YS_X[47] = {
    #, ...
};
static const seat_real VF_X[799] = {
    #, ...
};
static const seat_real VF_0[17] = {
    #, ...
};
static const seat_real VF_U[17] = {
    #, ...
};
static const seat_real AB[68] = {
    #, ...
};
static const seat_real LTINV[16] = {
    #, ...
};
static const int BLOCK_OF[4] = {
    0, 1, 2, 2
};
static const int SHIFT[17] = {
    -1, 0, 1, 2, -1, 4, 5, 6, -1, -1, 9, 10, 11, -1, 13, 14, 15
};
static const seat_real ST_GAIN[47] = {
    #, ...
};

static const seat_real YS_0 = #;
static const seat_real U_MAX_N = #;
static const int HAS_SLEW = 0;
static const seat_real SLEW_N = #;
/* rows are in kN and in fractions of the stroke limit */
static const seat_real FEAS_TOL = #;
/* a Cholesky pivot below this fraction of its diagonal: the working set's rows are dependent */
static const seat_real PIVOT_TOL = #;

static seat_real x_pred[NX];
static seat_real u_prev;
static seat_real cplan[NH];           /* the correction c_k of the last plan, kN */
static int prev_rows[NZ];             /* last step's active rows (the slack's row left out) */
static int n_prev;
static int fallbacks;
static int guesses;
static int qp_runs;

void seat_ctrl_reset(void) {
    memset(x_pred, 0, sizeof x_pred);
    memset(cplan, 0, sizeof cplan);
    u_prev = 0;
    n_prev = 0;
    fallbacks = 0;
    guesses = 0;
    qp_runs = 0;
    seat_guard_reset();  /* the offsets stay */
    seat_endstop_reset();
}

int seat_ctrl_fallback_count(void) {
    return fallbacks;
}

int seat_ctrl_guess_count(void) {
    return guesses;
}

int seat_ctrl_qp_count(void) {
    return qp_runs;
}

static int finite(seat_real v) {
    return v == v && v - v == 0;  /* not NaN, not infinite (C99 isfinite without the macro's type rules) */
}

/* The QP from the free point (only e' >= 0 active) and last step's rows shifted by one step:
 * 0 the free point is the solution, 1 solved (z), -1 dependent rows or the iteration limit. */
static int solve_qp(const seat_real x0[NX], seat_real u_prev_kn, seat_real z[NZ]) {
    seat_real v[M], yw[WMAX], p[WMAX], w[NZ], l[WMAX * WMAX], mcol[WMAX], acc, alpha, vmin;
    int work[WMAX], nw, it, i, j, a, b, blk, bad, jmin;
    unsigned char in_work[M];
    for (i = 0; i < NZ; ++i) {
        acc = ZF_0[i];
        for (j = 0; j < NX; ++j) acc += ZF_X[i * NX + j] * x0[j];
        z[i] = acc;
    }
    vmin = 0;
    jmin = -1;
    for (i = 0; i < M; ++i) {
        acc = VF_0[i] + VF_U[i] * u_prev_kn;
        for (j = 0; j < NX; ++j) acc += VF_X[i * NX + j] * x0[j];
        v[i] = acc;
        if (acc < vmin) {
            vmin = acc;
            jmin = i;
        }
    }
    if (jmin < 0 || vmin >= -FEAS_TOL) return 0;
    memset(in_work, 0, sizeof in_work);
    work[0] = SLACK_ROW;
    in_work[SLACK_ROW] = 1;
    acc = YS_0;
    for (j = 0; j < NX; ++j) acc += YS_X[j] * x0[j];
    yw[0] = acc;
    nw = 1;
    for (a = 0; a < n_prev && nw < NZ; ++a) {
        i = SHIFT[prev_rows[a]];  /* the row one sample later, -1: it left */
        if (i >= 0 && !in_work[i]) {
            work[nw] = i;
            yw[nw++] = 0;
            in_work[i] = 1;
        }
    }
    for (it = 0; it < MAX_ITER; ++it) {
        /* Cholesky of the working set's Gram matrix (Ab Ab')_WW, lower, row-major in l */
        bad = -1;
        for (a = 0; a < nw && bad < 0; ++a) {
            for (b = 0; b <= a; ++b) {
                acc = 0;
                for (i = 0; i < NZ; ++i) acc += AB[work[a] * NZ + i] * AB[work[b] * NZ + i];
                mcol[b] = acc;
                for (i = 0; i < b; ++i) acc -= l[a * WMAX + i] * l[b * WMAX + i];
                if (a == b) {
                    if (!(acc > PIVOT_TOL * mcol[a])) bad = a;
                    else l[a * WMAX + a] = sqrtf(acc);
                } else {
                    l[a * WMAX + b] = acc / l[b * WMAX + b];
                }
            }
        }
        if (bad >= 0) {
            /* Row work[bad] depends on the rows before it: Ab_bad = Ab_<bad' c.  Along [-c, 1] the dual
             * objective moves by v_bad - c'v_<bad while v and z stay: the partial step of a dual
             * active-set method (the row enters, the first row whose multiplier reaches 0 leaves). */
            if (yw[bad] != 0) return -1;
            for (a = 0; a < bad; ++a) {
                acc = mcol[a];
                for (i = 0; i < a; ++i) acc -= l[a * WMAX + i] * p[i];
                p[a] = acc / l[a * WMAX + a];
            }
            for (a = bad - 1; a >= 0; --a) {
                acc = p[a];
                for (i = a + 1; i < bad; ++i) acc -= l[i * WMAX + a] * p[i];
                p[a] = acc / l[a * WMAX + a];
            }
            acc = v[work[bad]];
            for (a = 0; a < bad; ++a) acc -= p[a] * v[work[a]];
            alpha = 0;
            blk = -1;
            for (a = 0; a < bad; ++a) {
                if (p[a] > 0 && (blk < 0 || yw[a] / p[a] < alpha)) {
                    alpha = yw[a] / p[a];
                    blk = a;
                }
            }
            if (!(acc < 0) || blk < 0) {
                if (acc < 0) return -1;  /* a violated row no multiplier can make room for: infeasible */
                blk = bad;               /* it does not help: it leaves */
            } else {
                for (a = 0; a < bad; ++a) yw[a] -= alpha * p[a];
                yw[bad] = alpha;
            }
            in_work[work[blk]] = 0;
            for (a = blk; a + 1 < nw; ++a) {
                work[a] = work[a + 1];
                yw[a] = yw[a + 1];
            }
            --nw;
            continue;
        }
        /* p = -(Ab Ab')_WW^-1 v_W: the step to the working set's minimiser */
        for (a = 0; a < nw; ++a) {
            acc = -v[work[a]];
            for (i = 0; i < a; ++i) acc -= l[a * WMAX + i] * p[i];
            p[a] = acc / l[a * WMAX + a];
        }
        for (a = nw - 1; a >= 0; --a) {
            acc = p[a];
            for (i = a + 1; i < nw; ++i) acc -= l[i * WMAX + a] * p[i];
            p[a] = acc / l[a * WMAX + a];
        }
        /* cut where a multiplier would turn negative */
        alpha = 1;
        blk = -1;
        for (a = 0; a < nw; ++a) {
            if (p[a] < 0 && -yw[a] / p[a] < alpha) {
                alpha = -yw[a] / p[a];
                blk = a;
            }
        }
        for (i = 0; i < NZ; ++i) {
            acc = 0;
            for (a = 0; a < nw; ++a) acc += AB[work[a] * NZ + i] * p[a];
            w[i] = alpha * acc;
        }
        for (a = 0; a < nw; ++a) yw[a] += alpha * p[a];
        /* v += Ab w (every row's distance to its bound), z -= L^-T w */
        for (i = 0; i < M; ++i) {
            acc = v[i];
            for (j = 0; j < NZ; ++j) acc += AB[i * NZ + j] * w[j];
            v[i] = acc;
        }
        for (i = 0; i < NZ; ++i) {
            acc = z[i];
            for (j = i; j < NZ; ++j) acc -= LTINV[i * NZ + j] * w[j];
            z[i] = acc;
        }
        if (blk >= 0) {
            in_work[work[blk]] = 0;
            for (a = blk; a + 1 < nw; ++a) {
                work[a] = work[a + 1];
                yw[a] = yw[a + 1];
            }
            --nw;
            continue;
        }
        vmin = 0;
        jmin = -1;
        for (i = 0; i < M; ++i) {
            if (!in_work[i] && v[i] < vmin) {
                vmin = v[i];
                jmin = i;
            }
        }
        if (jmin < 0 || vmin >= -FEAS_TOL) {
            n_prev = 0;
            for (a = 0; a < nw; ++a) if (work[a] != SLACK_ROW && yw[a] > 0) prev_rows[n_prev++] = work[a];
            return 1;
        }
        if (nw == WMAX) return -1;
        work[nw] = jmin;
        yw[nw++] = 0;
        in_work[jmin] = 1;
    }
    return -1;
}

#ifdef SEAT_CTRL_TIMING
/* Wall (CLOCK_MONOTONIC) and thread-CPU time of the last seat_ctrl_step, ns, and how it was answered:
 * 0 the free point (no row active), 1 the active-set solver, 2 the fallback. */
static long long timing_ns[3];
const long long *seat_ctrl_last_step_ns(void) {
    return timing_ns;
}
static long long clock_ns(clockid_t clock) {
    struct timespec t;
    clock_gettime(clock, &t);
    return (long long)t.tv_sec * 1000000000LL + t.tv_nsec;
}
#define SEAT_STEP_KIND(kind) (timing_ns[2] = (kind))
#else
#define SEAT_STEP_KIND(kind) ((void)0)
#endif

/* One step: the NaN guard and offsets (seat_guard_input, controllers/export/c_common.guard_c), the law
 * in the arithmetic of the export, the guard's hold/decay on a faulted step, the time update with the
 * force delivered. */
static double mpc_step(const double y[SEAT_CTRL_NY]) {
    seat_real x0[NX], innov[SEAT_CTRL_NY], z[NZ], u_prev_kn = u_prev / KN, u, acc;
    double yc[SEAT_CTRL_NY];
    int i, j, kind, faulted, had_prev = n_prev > 0;
    /* y - offsets, a non-finite channel replaced by its last finite value */
    faulted = seat_guard_input(y, yc);
    /* Kalman measurement update: x0 = x_pred + L (y - Cm x_pred - Dm u_prev). */
    for (i = 0; i < SEAT_CTRL_NY; ++i) {
        innov[i] = (seat_real)yc[i] - DM[i] * u_prev;
        for (j = 0; j < NX; ++j) innov[i] -= CM[i * NX + j] * x_pred[j];
    }
    for (i = 0; i < NX; ++i) {
        x0[i] = x_pred[i];
        for (j = 0; j < SEAT_CTRL_NY; ++j) x0[i] += LK[i * SEAT_CTRL_NY + j] * innov[j];
    }
    kind = solve_qp(x0, u_prev_kn, z);
    for (i = 0; kind >= 0 && i < NZ; ++i) if (!finite(z[i])) kind = -1;
    if (kind >= 0) {
        if (kind == 0) n_prev = 0;
        else qp_runs++;
        if (kind == 1 && had_prev) guesses++;
        for (i = 0; i < NH; ++i) cplan[i] = z[BLOCK_OF[i]];
        SEAT_STEP_KIND(kind);
    } else {
        /* the previous correction plan shifted by one step, its last value repeated */
        qp_runs++;
        for (i = 0; i + 1 < NH; ++i) cplan[i] = cplan[i + 1];
        fallbacks++;
        n_prev = 0;
        SEAT_STEP_KIND(2);
    }
    /* u_0 = -K x0 + c_0 (kN; KFB = -K) */
    acc = cplan[0];
    for (j = 0; j < NX; ++j) acc += KFB[j] * x0[j];
    u = acc * KN;
    if (HAS_SLEW) {
        if (u < u_prev - SLEW_N) u = u_prev - SLEW_N;
        if (u > u_prev + SLEW_N) u = u_prev + SLEW_N;
    }
    if (!finite(u)) u = 0;
    if (u < -U_MAX_N) u = -U_MAX_N;
    if (u > U_MAX_N) u = U_MAX_N;
    acc = 0;
    for (j = 0; j < NX; ++j) acc += ST_GAIN[j] * x0[j];  /* the stiffening force (controllers/stiffening.py) */
    u = (seat_real)seat_endstop((double)u, (double)acc, yc[2], (double)yc[0]);  /* the end-stop guard */
    /* on a faulted step the last sound command, held then decaying (within the slew limit) */
    if (faulted) {
        u = (seat_real)seat_guard_output(faulted, (double)u);
        if (HAS_SLEW) {
            if (u < u_prev - SLEW_N) u = u_prev - SLEW_N;
            if (u > u_prev + SLEW_N) u = u_prev + SLEW_N;
        }
    } else {
        (void)seat_guard_output(faulted, (double)u);
    }
    /* time update from the filtered state and the force delivered */
    for (i = 0; i < NX; ++i) {
        acc = BD[i] * u;
        for (j = 0; j < NX; ++j) acc += AD[i * NX + j] * x0[j];
        x_pred[i] = acc;
    }
    u_prev = u;
    return (double)u;
}

double seat_ctrl_step(const double y[SEAT_CTRL_NY]) {
#ifdef SEAT_CTRL_TIMING
    long long w0 = clock_ns(CLOCK_MONOTONIC), c0 = clock_ns(CLOCK_THREAD_CPUTIME_ID);
    double u = mpc_step(y);
    timing_ns[1] = clock_ns(CLOCK_THREAD_CPUTIME_ID) - c0;
    timing_ns[0] = clock_ns(CLOCK_MONOTONIC) - w0;
    return u;
#else
    return mpc_step(y);
#endif
}

#ifdef SEAT_CTRL_TEST
/* A test build (-DSEAT_CTRL_TEST, tests/test_export_mcu.py): the first move, N, of the QP from a given
 * filtered state x0 and last force (cold: no previous active rows), and how it was answered
 * (0 free, 1 solved, -1 failed).  Not part of the API. */
int seat_ctrl_first_move(const double x0_in[NX], double u_prev_n, double *u_n) {
    seat_real x0[NX], z[NZ], acc;
    int i, kind;
    for (i = 0; i < NX; ++i) x0[i] = (seat_real)x0_in[i];
    n_prev = 0;
    kind = solve_qp(x0, (seat_real)(u_prev_n / #), z);
    acc = z[0];
    for (i = 0; i < NX; ++i) acc += KFB[i] * x0[i];
    *u_n = (double)(acc * KN);
    n_prev = 0;
    return kind;
}
#endif
