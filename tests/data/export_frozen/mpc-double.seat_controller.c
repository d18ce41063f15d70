/* seat_controller.c: mpc-osqp exported by the seat workbench (double precision).
 * Kalman measurement update, the unconstrained optimum or the condensed QP (seat_mpc_qp.c, CasADi's
 * C of the daqp solve), the shifted previous plan on failure, slew and force clipping, time update.
 * Decision variables z = [U (kN), e'] (e': the scaled stroke slack); states: 47; horizon N = # */
#ifdef SEAT_CTRL_TIMING
/* A timing build (benchmarks/bench_mpc.py): cc -DSEAT_CTRL_TIMING -D_POSIX_C_SOURCE=199309L; POSIX clocks,
 * so it is not part of the C99 build. */
#include <time.h>
#endif
#include <math.h>
#include <string.h>
#include "seat_controller.h"
#include "seat_mpc_qp.h"

typedef double seat_real;
#define NX 47
#define NH 4
#define NZ 5
#define NA 8
#define NOUT 39
#define KN ((seat_real)#)
#define NM 13
#define NS 17
#define SLACK_SIDE 16
#define SLEW_UP -1
#define SLEW_LO -1
#define GUESS_MAX 16
#define GUESS_REPAIRS 6
#ifndef SEAT_CTRL_GUESS
#define SEAT_CTRL_GUESS 1  /* -DSEAT_CTRL_GUESS=0: DAQP on every constrained step (for comparison) */
#endif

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
static const seat_real KUNC[188] = {
    #, ...
};
static const seat_real GU[16] = {
    #, ...
};
static const seat_real GX[188] = {
    #, ...
};
static const seat_real HQ[25] = {
    #, ...
};
static const seat_real AQ[40] = {
    #, ...
};
static const seat_real LBX[4] = {
    #, ...
};
static const seat_real UBX[4] = {
    #, ...
};
static const seat_real ST_GAIN[47] = {
    #, ...
};
static const int SROW[17] = {
    0, 1, 2, 3, 5, 6, 7, 8, 9, 10, 11, 12, 0, 1, 2, 3, 4
};
static const int SSHIFT[17] = {
    1, 2, 3, 3, 5, 6, 7, 7, 9, 10, 11, 11, 13, 14, 15, 15, 16
};
static const int SIDE_UP[13] = {
    0, 1, 2, 3, -1, 4, 5, 6, 7, 8, 9, 10, 11
};
static const int SIDE_LO[13] = {
    12, 13, 14, 15, 16, -1, -1, -1, -1, -1, -1, -1, -1
};
static const seat_real SSGN[17] = {
    #, ...
};
static const seat_real VX[799] = {
    #, ...
};
static const seat_real V0[17] = {
    #, ...
};
static const seat_real GRAM[169] = {
    #, ...
};
static const seat_real HAT[52] = {
    #, ...
};

static const seat_real U_MAX_KN = #;
static const seat_real U_MAX_N = #;
static const int HAS_SLEW = 0;
static const seat_real SLEW_KN = #;
static const seat_real SLEW_N = #;
static const seat_real FEAS_UNC = #;
static const seat_real KKT_TOL = #;
static const seat_real FEAS_TOL = #;
static const seat_real DUAL_TOL = #;
static const seat_real ACTIVE_LAM = #;
/* 64 epsilon of the arithmetic: a Cholesky pivot below this fraction of its diagonal is round-off */
static const seat_real PIVOT_TOL = #;

static seat_real x_pred[NX];
static seat_real u_prev;
static seat_real plan[NH];
static int fallbacks;
static int guesses;
static int qp_runs;

/* CasADi's work vectors, sized by the generated code's seat_mpc_qp_work (no allocation). */
static const casadi_real *qp_arg[16];
static casadi_real *qp_res[6];
static casadi_int qp_iw[13];
static casadi_real qp_w[805];
static casadi_real qp_out[NOUT];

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

/* The guessed active set (as mpc-osqp's, before its OSQP call): the equality-constrained minimiser
 * with the sides W at their bounds is z = z* - H^-1 A_W' y, where (S G S)_WW yb = -v*_W, G = A H^-1 A'
 * (GRAM), S the sides' signs and yb = S y >= 0 for the right multiplier signs; every side then moves
 * to v = v* + S G S yb.  When every side is met (FEAS_UNC), the active ones at their bound and every
 * yb >= -DUAL_TOL, z is a KKT point of the convex QP: its solution to round-off, not an approximation.
 * Otherwise the guess is repaired (the most wrong-signed multiplier leaves, or else the most violated
 * side enters) up to GUESS_REPAIRS times.  Starts: last step's active set shifted by one step (the
 * constraints move one step earlier each sample), then e' >= 0 and the side the free plan violates most. */
static seat_real v_unc[NS];
static seat_real v_try[NS];
static unsigned char active[NS];
static int have_active;

/* yb of (S G S)_WW yb = -v*_W by a dense Cholesky; 0 when the rows are (numerically) dependent. */
static int guess_solve(const int *w, int nw, seat_real *yb) {
    seat_real l[GUESS_MAX * GUESS_MAX], s, d;
    int a, b, k;
    for (a = 0; a < nw; ++a) {
        for (b = 0; b <= a; ++b) {
            s = SSGN[w[a]] * SSGN[w[b]] * GRAM[SROW[w[a]] * NM + SROW[w[b]]];
            d = s;
            for (k = 0; k < b; ++k) s -= l[a * GUESS_MAX + k] * l[b * GUESS_MAX + k];
            if (a == b) {
                /* a pivot that round-off alone leaves (or NaN): dependent rows */
                if (!(s > PIVOT_TOL * d)) return 0;
                l[a * GUESS_MAX + a] = (seat_real)sqrt((double)s);
            } else {
                l[a * GUESS_MAX + b] = s / l[b * GUESS_MAX + b];
            }
        }
    }
    for (a = 0; a < nw; ++a) {
        s = -v_unc[w[a]];
        for (k = 0; k < a; ++k) s -= l[a * GUESS_MAX + k] * yb[k];
        yb[a] = s / l[a * GUESS_MAX + a];
    }
    for (a = nw - 1; a >= 0; --a) {
        s = yb[a];
        for (k = a + 1; k < nw; ++k) s -= l[k * GUESS_MAX + a] * yb[k];
        yb[a] = s / l[a * GUESS_MAX + a];
    }
    return 1;
}

/* Solve, verify and repair from the guess w[0..nw); the verified guess's size (w, yb hold it) or # */
static int guess_search(int *w, int nw, seat_real *yb) {
    seat_real sy[GUESS_MAX], acc;
    const seat_real *g;
    int it, a, k, j, p;
    for (it = 0; it <= GUESS_REPAIRS; ++it) {
        if (nw == 0 || !guess_solve(w, nw, yb)) return 0;
        k = 0;
        for (a = 1; a < nw; ++a) if (yb[a] < yb[k]) k = a;
        if (yb[k] < -DUAL_TOL) {  /* one side at a time: dropping all of them cycles more often */
            for (a = k; a + 1 < nw; ++a) w[a] = w[a + 1];
            --nw;
            continue;
        }
        for (a = 0; a < nw; ++a) sy[a] = SSGN[w[a]] * yb[a];
        j = 0;
        for (p = 0; p < NS; ++p) {
            g = GRAM + SROW[p] * NM;
            acc = 0;
            for (a = 0; a < nw; ++a) acc += g[SROW[w[a]]] * sy[a];
            v_try[p] = v_unc[p] + SSGN[p] * acc;
            if (v_try[p] < v_try[j]) j = p;
        }
        if (v_try[j] >= -FEAS_UNC) {
            for (a = 0; a < nw; ++a) if (fabs((double)v_try[w[a]]) > FEAS_UNC) return 0;  /* near-singular */
            return nw;
        }
        for (a = 0; a < nw; ++a) if (w[a] == j) return 0;  /* an active side off its bound */
        if (nw == GUESS_MAX) return 0;
        w[nw++] = j;
    }
    return 0;
}

/* The QP's plan from a guessed active set, into plan[]; 1 if one verified, 0 to call DAQP. */
static int guess_plan(const seat_real *x0, seat_real u_prev_kn, const seat_real *u_unc) {
    int w[GUESS_MAX], nw, start, p, j, a, i;
    seat_real yb[GUESS_MAX], acc, pivot, vf, best = 0;
    for (p = 0; p < NS; ++p) {
        acc = V0[p];
        for (j = 0; j < NX; ++j) acc += VX[p * NX + j] * x0[j];
        v_unc[p] = acc;
    }
    if (SLEW_UP >= 0) {  /* u_-1 bounds the first slew row */
        v_unc[SLEW_UP] += u_prev_kn;
        v_unc[SLEW_LO] -= u_prev_kn;
    }
    for (start = have_active ? 0 : 1; start < 2; ++start) {
        nw = 0;
        if (start == 0) {
            for (p = 0; p < NS && nw <= GUESS_MAX; ++p) if (active[SSHIFT[p]]) {
                if (nw < GUESS_MAX) w[nw] = p;
                nw++;
            }
            if (nw > GUESS_MAX) continue;
        } else {
            /* the free plan (e' >= 0 the only active side, one pivot on GRAM's slack column) */
            pivot = v_unc[SLACK_SIDE] / GRAM[NH * NM + NH];
            j = -1;
            for (p = 0; p < NS; ++p) {
                if (p == SLACK_SIDE) continue;
                vf = v_unc[p] + SSGN[p] * GRAM[SROW[p] * NM + NH] * pivot;
                if (j < 0 || vf < best) {
                    best = vf;
                    j = p;
                }
            }
            w[nw++] = SLACK_SIDE;
            w[nw++] = j;
        }
        nw = guess_search(w, nw, yb);
        if (nw > 0) {
            for (i = 0; i < NH; ++i) {
                acc = u_unc[i];
                for (a = 0; a < nw; ++a) acc -= HAT[i * NM + SROW[w[a]]] * SSGN[w[a]] * yb[a];
                plan[i] = acc;
            }
            memset(active, 0, sizeof active);
            for (a = 0; a < nw; ++a) active[w[a]] = 1;
            have_active = 1;
            return 1;
        }
    }
    return 0;
}

/* The next step's guess from DAQP's multipliers (CasADi's sign: > 0 upper bound, < 0 lower).
 * lam_x[i] belongs to row i (force bounds, then e'), lam_a[k] to row NZ + k (stroke, slew). */
static void active_from_qp(const casadi_real *out) {
    const casadi_real *lam_a = out + NZ, *lam_x = out + NZ + NA;
    seat_real lam;
    int i, p;
    memset(active, 0, sizeof active);
    for (i = 0; i < NM; ++i) {
        lam = (seat_real)(i < NZ ? lam_x[i] : lam_a[i - NZ]);
        p = lam > ACTIVE_LAM ? SIDE_UP[i] : lam < -ACTIVE_LAM ? SIDE_LO[i] : -1;
        if (p >= 0) active[p] = 1;
    }
    have_active = 1;
}

void seat_ctrl_reset(void) {
    memset(x_pred, 0, sizeof x_pred);
    memset(plan, 0, sizeof plan);
    u_prev = 0;
    fallbacks = 0;
    guesses = 0;
    qp_runs = 0;
    memset(active, 0, sizeof active);
    have_active = 0;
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

#ifdef SEAT_CTRL_TIMING
/* Wall (CLOCK_MONOTONIC) and thread-CPU time of the last seat_ctrl_step, ns, and how it was answered:
 * 0 the unconstrained optimum, 1 a guessed active set, 2 DAQP. */
static long long timing_ns[3];
const long long *seat_ctrl_last_step_ns(void) {
    return timing_ns;
}
static long long clock_ns(clockid_t clock) {
    struct timespec t;
    clock_gettime(clock, &t);
    return (long long)t.tv_sec * 1000000000LL + t.tv_nsec;
}
static double step_body(const double y[SEAT_CTRL_NY]);
double seat_ctrl_step(const double y[SEAT_CTRL_NY]) {
    long long w0 = clock_ns(CLOCK_MONOTONIC), c0 = clock_ns(CLOCK_THREAD_CPUTIME_ID);
    double u = step_body(y);
    timing_ns[1] = clock_ns(CLOCK_THREAD_CPUTIME_ID) - c0;
    timing_ns[0] = clock_ns(CLOCK_MONOTONIC) - w0;
    return u;
}
#define SEAT_STEP static double step_body
#define SEAT_STEP_KIND(kind) (timing_ns[2] = (kind))
#else
#define SEAT_STEP double seat_ctrl_step
#define SEAT_STEP_KIND(kind) ((void)0)
#endif

static int finite(seat_real v) {
    return v == v && v - v == 0;  /* not NaN, not infinite (C99 isfinite without the macro's type rules) */
}

/* The unconstrained optimum meets every row: force and slew bounds, both stroke rows. */
static int unconstrained_ok(const seat_real *u, const seat_real *gx0, seat_real u_prev_kn) {
    int k, j;
    for (k = 0; k < NH; ++k) {
        seat_real s = gx0[k];
        if (u[k] > U_MAX_KN + FEAS_UNC || u[k] < -U_MAX_KN - FEAS_UNC) return 0;
        if (HAS_SLEW) {
            seat_real du = u[k] - (k == 0 ? u_prev_kn : u[k - 1]);
            if (du > SLEW_KN + FEAS_UNC || du < -SLEW_KN - FEAS_UNC) return 0;
        }
        for (j = 0; j < NH; ++j) s += GU[k * NH + j] * u[j];
        /* rows: G U + Gx x0 <= 1 and -(G U + Gx x0) <= 1 (with e' = 0) */
        if (s > 1 + FEAS_UNC || -s > 1 + FEAS_UNC) return 0;
    }
    return 1;
}

/* The KKT check of the Python mpc-casadi: stationarity (relative) and primal feasibility. */
static int kkt_ok(const casadi_real *out) {
    const casadi_real *z = out, *lam_a = out + NZ, *lam_x = out + NZ + NA, *g = out + 2 * NZ + NA;
    const casadi_real *lba = out + 3 * NZ + NA, *uba = out + 3 * NZ + 2 * NA;
    seat_real scale = 1, r, az;
    int i, j;
    for (i = 0; i < 2 * NZ + NA; ++i) if (!finite((seat_real)out[i])) return 0;  /* z, lam_a, lam_x */
    for (i = 0; i < NZ; ++i) if (fabs((double)g[i]) + 1 > scale) scale = (seat_real)fabs((double)g[i]) + 1;
    for (i = 0; i < NZ; ++i) {
        r = g[i] + lam_x[i];
        for (j = 0; j < NZ; ++j) r += HQ[i * NZ + j] * z[j];
        for (j = 0; j < NA; ++j) r += AQ[j * NZ + i] * lam_a[j];
        if (fabs((double)r) > KKT_TOL * scale) return 0;
    }
    for (j = 0; j < NA; ++j) {
        az = 0;
        for (i = 0; i < NZ; ++i) az += AQ[j * NZ + i] * z[i];
        if (az > uba[j] + FEAS_TOL || az < lba[j] - FEAS_TOL) return 0;
    }
    for (i = 0; i < NH; ++i) if (z[i] > UBX[i] + FEAS_TOL || z[i] < LBX[i] - FEAS_TOL) return 0;
    return z[NH] >= -FEAS_TOL;
}

SEAT_STEP(const double y[SEAT_CTRL_NY]) {
    seat_real x0[NX], innov[SEAT_CTRL_NY], gx0[NH], u_unc[NH], u_prev_kn = u_prev / KN, u, acc;
    casadi_real qp_x0[NX], qp_up;
    double yc[SEAT_CTRL_NY];
    int i, j, ok, faulted;
    /* y - offsets, a non-finite channel replaced by its last finite value (the NaN guard) */
    faulted = seat_guard_input(y, yc);
    /* Kalman measurement update: x0 = x_pred + L (y - Cm x_pred - Dm u_prev). */
    for (i = 0; i < SEAT_CTRL_NY; ++i) {
        innov[i] = (seat_real)yc[i] - DM[i] * u_prev;
        for (j = 0; j < NX; ++j) innov[i] -= CM[i * NX + j] * x_pred[j];
    }
    for (i = 0; i < NX; ++i) {
        x0[i] = x_pred[i];
        /* a faulted step keeps the observer's prediction: no measurement reaches the state */
        for (j = 0; !faulted && j < SEAT_CTRL_NY; ++j) x0[i] += LK[i * SEAT_CTRL_NY + j] * innov[j];
    }
    /* The unconstrained optimum, exact whenever it meets every row. */
    for (i = 0; i < NH; ++i) {
        u_unc[i] = 0;
        gx0[i] = 0;
        for (j = 0; j < NX; ++j) {
            u_unc[i] += KUNC[i * NX + j] * x0[j];
            gx0[i] += GX[i * NX + j] * x0[j];
        }
    }
    ok = unconstrained_ok(u_unc, gx0, u_prev_kn);
    if (ok) {
        SEAT_STEP_KIND(0);
        for (i = 0; i < NH; ++i) plan[i] = u_unc[i];
        have_active = 0;
    } else if (SEAT_CTRL_GUESS && guess_plan(x0, u_prev_kn, u_unc)) {
        SEAT_STEP_KIND(1);
        guesses++;
    } else {
        SEAT_STEP_KIND(2);
        qp_runs++;
        for (i = 0; i < NX; ++i) qp_x0[i] = x0[i];
        qp_up = u_prev_kn;
        qp_arg[0] = qp_x0;
        qp_arg[1] = &qp_up;
        qp_res[0] = qp_out;
        ok = seat_mpc_qp(qp_arg, qp_res, qp_iw, qp_w, 0) == 0 && kkt_ok(qp_out);
        for (i = 0; ok && i < NH; ++i) ok = finite((seat_real)qp_out[i]);
        if (ok) {
            for (i = 0; i < NH; ++i) plan[i] = (seat_real)qp_out[i];
            active_from_qp(qp_out);
        } else {
            /* the previous plan shifted by one step, its last move repeated */
            for (i = 0; i + 1 < NH; ++i) plan[i] = plan[i + 1];
            fallbacks++;
            have_active = 0;
        }
    }
    u = plan[0] * KN;
    if (HAS_SLEW) {
        if (u < u_prev - SLEW_N) u = u_prev - SLEW_N;
        if (u > u_prev + SLEW_N) u = u_prev + SLEW_N;
    }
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
    /* time update from the filtered state and the applied force */
    for (i = 0; i < NX; ++i) {
        acc = BD[i] * u;
        for (j = 0; j < NX; ++j) acc += AD[i * NX + j] * x0[j];
        x_pred[i] = acc;  /* x0 is a separate array, so x_pred can be overwritten in place */
    }
    u_prev = u;
    return (double)u;
}
