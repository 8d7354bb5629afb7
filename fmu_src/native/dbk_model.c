/* The native twin's model: the stick-slip stepping of discbrake7dof/stepper.py in C.
 *
 * Only control flow lives here (the x-block transition by scaling and squaring, the
 * substep plan, the lining modes, event location by Illinois regula falsi), written
 * line for line after stepper.py (StickSlipIntegrator: advance, _substep, _locate,
 * _switch, refresh_modes, outputs). Every equation comes from dbk_model_gen.c, which
 * harness/building/native_codegen.py generates from physics.py and stepper.py at
 * build time. Standard C99 and libm only; no allocation (the state is one struct, so
 * the FMU state is a copy of it).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "nat_fmi.h" /* nat_repr: numbers in messages as the FMI layer and Python write them */

#ifndef DBK_GEN /* the generated functions: static (tests compile them with DBK_GEN empty) */
#if defined(__GNUC__)
#define DBK_GEN static __attribute__((unused)) /* some are there for the term-by-term tests */
#else
#define DBK_GEN static
#endif
#endif
#include "dbk_model_gen.c"

#define DBK_STICK 0
#define DBK_EVENT_TIME_TOL 1e-12      /* stepper.EVENT_TIME_TOL */
#define DBK_MAX_EVENTS_PER_SUBSTEP 200 /* stepper.MAX_EVENTS_PER_SUBSTEP */
#define DBK_N_ROW 25                  /* len(stepper.OUTPUT_NAMES) */
#define DBK_N_MEMO 8
#define DBK_N_PHI 4
/* the most substeps one communication step may take (communicationStepSize / max_step): the
 * bound on the work of one doStep (docs/limits.md); a longer step is refused, changing nothing */
#define DBK_MAX_SUBSTEPS 1000000.0

typedef struct {
    dbk_params p;
    double max_step, mu_s, invR;
    double A9[81];             /* stepper.XBlock._A */
    double t, y[6], x[8];
    int modes[2];
    double n_substeps, n_events;
    int have_last;             /* _last_F/_last_Omega known (not None) */
    double last_F, last_Omega;
    /* deterministic caches (functions of the above and of the arguments) */
    int have_plan;             /* the plan of the step being taken: */
    double plan_dt, plan_max_step, plan_h, plan_key;
    long plan_n;
    int phi_slot;              /* its x transition: phi_cache[phi_slot] (an index, not a pointer:
                                  the struct is copied as the FMU state) */
    int n_memo, n_phi, next_phi;
    double memo[DBK_N_MEMO][2];  /* exact steps seen and their keys */
    double phi_key[DBK_N_PHI];   /* x transitions by key (XBlock.stepper's cache) */
    double phi_cache[DBK_N_PHI][72]; /* rows of exp(A9 key)[:8], 9 columns */
    int n_event_log;           /* the stick/slip events of the last step: their times */
    double event_t[8];
    int have_coef, coef_mode[2];
    double coef_F, coef_Omega, coef[DBK_N_COEF];
} dbk_model;

/* ---------------------------------------------------------------- set up */

/* The reason a parameter set or max_step is refused (NULL: fine), as Parameters.validated
 * and StickSlipIntegrator.__init__ check them; msg gets the text. */
static const char *dbk_check(const dbk_params *p, const double *values, const char *const *names,
                             const char *positive, double max_step, double min_max_step,
                             char *msg, size_t n) {
    for (int i = 0; i < DBK_N_PARAMS; i++) {
        double v = values[i];
        if (!isfinite(v)) {
            snprintf(msg, n, "invalid parameter: parameter %s must be a finite number, got %s", names[i], nat_repr(v).s);
            return msg;
        }
        if (positive[i] ? !(v > 0.0) : !(v >= 0.0)) {
            snprintf(msg, n, "invalid parameter: parameter %s must be %s 0, got %s", names[i],
                     positive[i] ? ">" : ">=", nat_repr(v).s);
            return msg;
        }
    }
    /* finite motion: every mass must be large enough that the stiffness and damping acting
     * on it give finite rates (k/m [1/s^2], c/m [1/s], Gershgorin row sums of M^-1 K, M^-1 C of
     * the linearization), and the friction law, 1/R_E and the x-block matrix must be finite */
    double mck[105];
    gen_mass_damping_stiffness(p, 0.0, 1.0, mck);
    double k_rate[7], c_rate[7];
    for (int i = 0; i < 7; i++) {
        double kr = 0.0, cr = 0.0;
        for (int j = 0; j < 7; j++) { kr += fabs(mck[56 + 7 * i + j]); cr += fabs(mck[7 + 7 * i + j]); }
        k_rate[i] = kr / mck[i]; c_rate[i] = cr / mck[i];
        if (!(isfinite(k_rate[i]) && isfinite(c_rate[i]))) {
            snprintf(msg, n, "invalid parameter: no finite motion of %s: the stiffness and damping acting "
                     "on it over its mass %s = %s kg give the rates k/m = %s 1/s^2, c/m = %s 1/s (the "
                     "mass is too small or a stiffness or damping too large)", dbk_coordinates[i],
                     dbk_mass_names[i], nat_repr(mck[i]).s, nat_repr(k_rate[i]).s, nat_repr(c_rate[i]).s);
            return msg;
        }
    }
    double mu_s, A9[81];
    gen_static_mu(p, 0.0, &mu_s);
    gen_xblock_matrix(p, A9);
    int a9_finite = 1;
    for (int i = 0; i < 81; i++) a9_finite = a9_finite && isfinite(A9[i]);
    if (!isfinite(mu_s) || !isfinite(1.0 / p->R_E) || !a9_finite) {
        snprintf(msg, n, "invalid parameter: no finite motion: %s", !isfinite(mu_s)
                 ? "the static friction coefficient mu_c + delta_mu overflows"
                 : !isfinite(1.0 / p->R_E) ? "1/R_E overflows (R_E is too small)"
                 : "the normal (x) motion's matrix is not finite (A_piston over a mass overflows)");
        return msg;
    }
    if (!(max_step > 0.0 && isfinite(max_step))) {
        snprintf(msg, n, "invalid parameter: max_step must be a finite number > 0, got %s", nat_repr(max_step).s);
        return msg;
    }
    if (max_step < min_max_step) {
        snprintf(msg, n, "invalid parameter: max_step = %s s is below %g s, where RK4 is already "
                 "at rounding level; it would only stall the host", nat_repr(max_step).s, min_max_step);
        return msg;
    }
    /* one RK4 substep of the fastest tangential rate must stay finite: its growth factor
     * 1 + z + z^2/2 + z^3/6 + z^4/24 at z = max_step (c/m + sqrt(k/m)) (the y-motion) */
    for (int i = 0; i < 3; i++) {
        double z = max_step * (c_rate[i] + sqrt(k_rate[i]));
        double g = 1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)));
        if (!isfinite(g)) {
            snprintf(msg, n, "invalid parameter: no finite motion of %s with max_step = %s s: one RK4 "
                     "substep at its rates c/m = %s 1/s, sqrt(k/m) = %s 1/s overflows (a damping or "
                     "stiffness too large for its mass)", dbk_coordinates[i], nat_repr(max_step).s,
                     nat_repr(c_rate[i]).s, nat_repr(sqrt(k_rate[i])).s);
            return msg;
        }
    }
    double limit;
    gen_rk4_step_limit(p, 0.0, &limit);
    if (max_step > limit) {
        snprintf(msg, n, "invalid parameter: max_step = %s s is beyond the RK4 stability limit "
                 "%.3g s of the tangential motion (its fastest mode)", nat_repr(max_step).s, limit);
        return msg;
    }
    return NULL;
}

static void dbk_init(dbk_model *m, const dbk_params *p, double max_step) {
    memset(m, 0, sizeof *m);
    m->p = *p;
    m->max_step = max_step;
    gen_static_mu(p, 0.0, &m->mu_s);
    m->invR = 1.0 / p->R_E;
    gen_xblock_matrix(p, m->A9);
    m->modes[0] = m->modes[1] = 1;
}

/* set_initial: the 14-state vector (q, q') and the time */
static void dbk_set_initial(dbk_model *m, const double *z, double t) {
    const double y[6] = {z[0], z[1], z[2], z[7], z[8], z[9]};
    const double x[8] = {z[3], z[4], z[5], z[6], z[10], z[11], z[12], z[13]};
    memcpy(m->y, y, sizeof y);
    memcpy(m->x, x, sizeof x);
    m->t = t;
    m->modes[0] = m->modes[1] = 1;
    m->have_last = 0;
}

/* ---------------------------------------------------------------- the x-block */

static void dbk_matmul(int n, const double *A, const double *B, double *out) {
    double tmp[81];
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double s = 0.0;
            for (int k = 0; k < n; k++) s += A[i * n + k] * B[k * n + j];
            tmp[i * n + j] = s;
        }
    memcpy(out, tmp, sizeof(double) * n * n);
}

/* stepper._expm: scaling and squaring with 19 Taylor terms */
static void dbk_expm(int n, const double *A, double *E) {
    double norm = 0.0;
    for (int i = 0; i < n; i++) {
        double s = 0.0;
        for (int j = 0; j < n; j++) s += fabs(A[i * n + j]);
        if (i == 0 || s > norm) norm = s;
    }
    if (!isfinite(norm)) {  /* no transition (the caller refuses the non-finite state) */
        for (int i = 0; i < n * n; i++) E[i] = NAN;
        return;
    }
    int s = 0;
    if (norm > 0.25) {
        double q = norm / 0.25;  /* inf only for a norm above DBL_MAX / 4: then log2 4 norm */
        double sd = isfinite(q) ? ceil(log2(q)) : ceil(log2(norm) + 2.0);  /* <= 1026: an int */
        s = sd > 0.0 ? (int)sd : 0;
    }
    double scale = ldexp(1.0, -s), As[81], term[81];
    for (int i = 0; i < n * n; i++) As[i] = A[i] * scale;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) E[i * n + j] = term[i * n + j] = (i == j) ? 1.0 : 0.0;
    for (int k = 1; k < 20; k++) {
        dbk_matmul(n, term, As, term);
        for (int i = 0; i < n * n; i++) term[i] = term[i] / k;
        for (int i = 0; i < n * n; i++) E[i] = E[i] + term[i];
    }
    for (int k = 0; k < s; k++) dbk_matmul(n, E, E, E);
}

/* stepper._affine_rows: sum of the nonzero a_j x_j in order, then g F */
static double dbk_affine(const double *row, int n, const double *x, double g, double F) {
    double acc = 0.0;
    int any = 0;
    for (int j = 0; j < n; j++)
        if (row[j] != 0.0) { double term = row[j] * x[j]; acc = any ? acc + term : term; any = 1; }
    if (g != 0.0) { double term = g * F; acc = any ? acc + term : term; any = 1; }
    return any ? acc : 0.0;
}

/* XBlock accelerations (x1'', x2'', xc'', xd'') at X, F */
static void dbk_x_acc(const dbk_model *m, const double *X, double F, double *out) {
    for (int r = 0; r < 4; r++) out[r] = dbk_affine(&m->A9[(4 + r) * 9], 8, X, m->A9[(4 + r) * 9 + 8], F);
}

/* _plan: substeps and the x transition of a communication step dt. The transition is keyed,
 * as XBlock.stepper is, by dt to 12 significant digits. Hosts pass steps a few ulp apart
 * (differences of time points, up to 4e-12 relative late in a run, which can change the 12th
 * digit): the exact steps seen are remembered with their keys, and a few transitions by key. */
static int dbk_plan(dbk_model *m, double dt) {
    if (m->have_plan && m->plan_dt == dt && m->plan_max_step == m->max_step) return 0;
    /* the work of one call is bounded: at most DBK_MAX_SUBSTEPS substeps (the double is
     * checked before it becomes an integer) */
    double n_sub = ceil(dt / m->max_step - 1e-9);
    if (!(n_sub <= DBK_MAX_SUBSTEPS)) return -1;
    double key = NAN;
    for (int i = 0; i < m->n_memo; i++)
        if (m->memo[i][0] == dt) { key = m->memo[i][1]; break; }
    if (isnan(key)) {
        char text[40];
        snprintf(text, sizeof text, "%.12g", dt);
        key = strtod(text, NULL);
        if (m->n_memo == DBK_N_MEMO) {
            memmove(m->memo[0], m->memo[1], (DBK_N_MEMO - 1) * sizeof m->memo[0]);
            m->n_memo--;
        }
        m->memo[m->n_memo][0] = dt; m->memo[m->n_memo][1] = key; m->n_memo++;
    }
    int slot = -1;
    for (int i = 0; i < m->n_phi; i++)
        if (m->phi_key[i] == key) { slot = i; break; }
    if (slot < 0) {
        double Ak[81], E[81];
        for (int i = 0; i < 81; i++) Ak[i] = m->A9[i] * key;
        dbk_expm(9, Ak, E);
        slot = m->n_phi < DBK_N_PHI ? m->n_phi++ : m->next_phi;
        m->next_phi = (slot + 1) % DBK_N_PHI;
        for (int r = 0; r < 8; r++) memcpy(&m->phi_cache[slot][r * 9], &E[r * 9], 9 * sizeof(double));
        m->phi_key[slot] = key;
    }
    m->phi_slot = slot;
    long n = n_sub >= 1.0 ? (long)n_sub : 1;
    m->plan_dt = dt; m->plan_max_step = m->max_step; m->plan_n = n; m->plan_h = dt / (double)n;
    m->plan_key = key;
    m->have_plan = 1;
    return 0;
}

/* ---------------------------------------------------------------- the y-block */

static int dbk_index(const dbk_model *m) {
    return 9 * (m->p.delta != 1.0) + 3 * (m->modes[0] + 1) + (m->modes[1] + 1);
}

static const double *dbk_coef(dbk_model *m, double F, double Omega) {
    if (!(m->have_coef && m->coef_F == F && m->coef_Omega == Omega && m->coef_mode[0] == m->modes[0]
          && m->coef_mode[1] == m->modes[1])) {
        gen_coef_table[dbk_index(m)](&m->p, m->mu_s, F, Omega, m->coef);
        m->have_coef = 1; m->coef_F = F; m->coef_Omega = Omega;
        m->coef_mode[0] = m->modes[0]; m->coef_mode[1] = m->modes[1];
    }
    return m->coef;
}

static void dbk_rk4(dbk_model *m, double F, double Omega, const double *y, double h, double *out) {
    const double *c = dbk_coef(m, F, Omega);
    gen_rk4_table[dbk_index(m)](c, y, h, out);
}

static double dbk_stick_force(const dbk_model *m, int i, const double *y) {
    return m->p.c2 * (y[3 + i] - y[5]) + m->p.k2 * (y[i] - y[2]);
}

/* the holds() closure of stepper._rk4_source: 2 strictly, 1 holds, 0 not */
static int dbk_holds(const dbk_model *m, const double *y, double F, double Omega) {
    if (F <= 0.0) return 1;
    double g[2], limit = F * m->mu_s;
    int strict = 1;
    for (int i = 0; i < 2; i++) {
        if (m->modes[i] > 0) g[i] = Omega - y[3 + i] * m->invR;
        else if (m->modes[i] < 0) g[i] = y[3 + i] * m->invR - Omega;
        else g[i] = limit - fabs(m->p.c2 * (y[3 + i] - y[5]) + m->p.k2 * (y[i] - y[2]));
        strict = strict && (m->modes[i] ? g[i] > 0.0 : g[i] >= 0.0);
    }
    if (strict) return 2;
    return g[0] >= 0.0 && g[1] >= 0.0;
}

/* _guards: >= 0 while the current mode holds */
static void dbk_guards(const dbk_model *m, const double *y, double F, double Omega, double *g) {
    for (int i = 0; i < 2; i++) {
        if (F <= 0.0) g[i] = 1.0;
        else if (m->modes[i] == DBK_STICK) g[i] = F * m->mu_s - fabs(dbk_stick_force(m, i, y));
        else g[i] = (double)m->modes[i] * (Omega - y[3 + i] / m->p.R_E);
    }
}

/* refresh_modes: make the modes consistent with new inputs */
static void dbk_refresh_modes(dbk_model *m, double F, double Omega) {
    double V = Omega * m->p.R_E;
    for (int i = 0; i < 2; i++) {
        double v_rel = Omega - m->y[3 + i] / m->p.R_E;
        int mode = m->modes[i];
        if (F <= 0.0) { m->modes[i] = v_rel >= 0.0 ? 1 : -1; continue; }
        if (mode == DBK_STICK) {
            if (fabs(m->y[3 + i] - V) <= 1e-12 * (fabs(V) + 1e-3)) {
                if (m->y[3 + i] != V) m->y[3 + i] = V;
                double Freq = dbk_stick_force(m, i, m->y);
                if (fabs(Freq) > F * m->mu_s) m->modes[i] = Freq > 0.0 ? 1 : -1;
            } else {
                m->modes[i] = v_rel > 0.0 ? 1 : -1;
            }
        } else if (v_rel * mode > 0.0) {
        } else if (v_rel == 0.0) {
            double Freq = dbk_stick_force(m, i, m->y);
            if (fabs(Freq) <= F * m->mu_s) m->modes[i] = DBK_STICK;
            else m->modes[i] = Freq > 0.0 ? 1 : -1;
        } else {
            m->modes[i] = v_rel > 0.0 ? 1 : -1;
        }
    }
}

/* _locate: the time (<= h) just past the zero of guard i, and the state there */
static double dbk_locate(dbk_model *m, const double *y0, double h, int i, double g0, double g1,
                         double F, double Omega, double t_limit, double *yb) {
    double a = 0.0, b = h, ga = g0, gb = g1, yt[6], g[2];
    int have_yb = 0, side = 0;
    for (int it = 0; it < 100; it++) {
        if (b - a <= DBK_EVENT_TIME_TOL || a >= t_limit) break;
        double t = gb != ga ? b - gb * (b - a) / (gb - ga) : 0.5 * (a + b);
        if (!(a < t && t < b)) t = 0.5 * (a + b);
        dbk_rk4(m, F, Omega, y0, t, yt);
        dbk_guards(m, yt, F, Omega, g);
        if (g[i] < 0.0) {
            b = t; gb = g[i]; memcpy(yb, yt, sizeof yt); have_yb = 1;
            if (side == -1) ga *= 0.5;
            side = -1;
        } else {
            a = t; ga = g[i];
            if (side == 1) gb *= 0.5;
            side = 1;
        }
    }
    if (!have_yb) dbk_rk4(m, F, Omega, y0, b, yb);
    return b;
}

/* _switch: the mode changes that hold just past an event */
static void dbk_switch(dbk_model *m, double *y, double F, double Omega) {
    double V = Omega * m->p.R_E, g[2];
    dbk_guards(m, y, F, Omega, g);
    for (int i = 0; i < 2; i++) {
        if (g[i] >= 0.0) continue;
        double Freq = dbk_stick_force(m, i, y);
        if (m->modes[i] != DBK_STICK && fabs(Freq) <= F * m->mu_s) {
            m->modes[i] = DBK_STICK;
            y[3 + i] = V;
        } else {
            m->modes[i] = Freq > 0.0 ? 1 : -1;
        }
    }
}

/* _substep: one substep of h with its events; 0 fine, -1 switching did not settle */
static int dbk_substep(dbk_model *m, double h, double F, double Omega, double t0) {
    double y[6], y_new[6], y_ev[6], y_i[6], g_new[2], g_old[2];
    memcpy(y, m->y, sizeof y);
    double remaining = h, elapsed = 0.0;
    for (int it = 0; it < DBK_MAX_EVENTS_PER_SUBSTEP; it++) {
        dbk_rk4(m, F, Omega, y, remaining, y_new);
        if (dbk_holds(m, y_new, F, Omega)) {
            memcpy(m->y, y_new, sizeof y_new);
            m->n_substeps += 1;
            return 0;
        }
        dbk_guards(m, y_new, F, Omega, g_new);
        dbk_guards(m, y, F, Omega, g_old);
        double tau = remaining;
        int ev_is_new = 1;
        memcpy(y_ev, y_new, sizeof y_new);
        for (int i = 0; i < 2; i++) {
            if (g_new[i] < 0.0) {
                double g0 = (0.0 > g_old[i]) ? 0.0 : g_old[i];
                double t_i = dbk_locate(m, y, remaining, i, g0, g_new[i], F, Omega, tau, y_i);
                if (t_i < tau || ev_is_new) { tau = t_i; memcpy(y_ev, y_i, sizeof y_i); ev_is_new = 0; }
            }
        }
        remaining -= tau;
        elapsed += tau;
        if (m->n_event_log < 8) m->event_t[m->n_event_log++] = t0 + elapsed;
        m->n_events += 1;
        memcpy(y, y_ev, sizeof y);
        dbk_switch(m, y, F, Omega);
        if (remaining <= DBK_EVENT_TIME_TOL) {
            memcpy(m->y, y, sizeof y);
            m->n_substeps += 1;
            return 0;
        }
    }
    return -1;
}

#ifdef DBK_DO_NOTHING
/* the benchmark floor (benchmarks/bench_native.py): the same FMU with no model work at all */
static int dbk_advance(dbk_model *m, double dt, double F, double Omega, char *msg, size_t n) {
    (void)F; (void)Omega; (void)msg; (void)n;
    m->t += dt;
    return 0;
}
static void dbk_outputs(dbk_model *m, double F, double Omega, double *row) {
    (void)m; (void)F; (void)Omega;
    memset(row, 0, sizeof(double) * DBK_N_ROW);
}
#define dbk_outputs_held dbk_outputs
#else
/* advance: all states by dt with F and Omega held; 0 fine, else msg and the state unchanged:
 * -2 the step is refused (not a finite number > 0, or beyond the work bound), -1 the model
 * failed (switching did not settle, the state became non-finite) */
static int dbk_advance(dbk_model *m, double dt, double F, double Omega, char *msg, size_t n) {
    if (!(0.0 < dt && dt < INFINITY)) {
        snprintf(msg, n, "communication step must be a finite number > 0, got %s", nat_repr(dt).s);
        return -2;
    }
    /* what a failed step must put back (the caches are functions of the arguments) */
    const double t = m->t, n_sub = m->n_substeps, n_ev = m->n_events;
    const double last_F = m->last_F, last_Omega = m->last_Omega;
    const int have_last = m->have_last;
    double y[6], x[8];
    const int modes[2] = {m->modes[0], m->modes[1]};
    memcpy(y, m->y, sizeof y);
    memcpy(x, m->x, sizeof x);
#define DBK_RESTORE() do { m->t = t; m->n_substeps = n_sub; m->n_events = n_ev; \
        memcpy(m->y, y, sizeof y); memcpy(m->x, x, sizeof x); \
        m->modes[0] = modes[0]; m->modes[1] = modes[1]; m->n_event_log = 0; \
        m->have_last = have_last; m->last_F = last_F; m->last_Omega = last_Omega; } while (0)
    if (dbk_plan(m, dt) != 0) {
        snprintf(msg, n, "communication step %s s needs more than the %.0f substeps of max_step = %s s "
                 "one call may take (the bound on the work of one doStep): split it into shorter "
                 "steps", nat_repr(dt).s, DBK_MAX_SUBSTEPS, nat_repr(m->max_step).s);
        return -2;
    }
    double X[8];
    const double *phi = m->phi_cache[m->phi_slot];
    for (int r = 0; r < 8; r++) X[r] = dbk_affine(&phi[r * 9], 8, m->x, phi[r * 9 + 8], F);
    memcpy(m->x, X, sizeof X);
    dbk_refresh_modes(m, F, Omega);
    m->n_event_log = 0;
    for (long k = 0; k < m->plan_n; k++) {
        if (dbk_substep(m, m->plan_h, F, Omega, m->t + (double)k * m->plan_h) != 0) {
            snprintf(msg, n, "stick-slip switching did not settle within one substep at t = %.9g s", m->t);
            DBK_RESTORE();
            return -1;
        }
    }
    m->t += dt;
    m->last_F = F; m->last_Omega = Omega; m->have_last = 1;
    double check = 0.0;
    for (int i = 0; i < 6; i++) check += m->y[i];
    for (int i = 0; i < 8; i++) check += m->x[i];
    if (check - check != 0.0) {
        snprintf(msg, n, "the state became non-finite at t = %.9g s", m->t);
        DBK_RESTORE();
        return -1;
    }
    return 0;
}

/* the row of stepper.OUTPUT_NAMES at the current state, inputs and modes (Model Exchange:
 * the modes change only in event mode) */
static void dbk_outputs_held(dbk_model *m, double F, double Omega, double *row) {
    double xa[4], rep[5];
    dbk_x_acc(m, m->x, F, xa);
    const double *c = dbk_coef(m, F, Omega);
    gen_report_table[dbk_index(m)](c, m->y, rep);
    double mu1, mu2;
    if (F > 0.0) { mu1 = fabs(rep[3]) / F; mu2 = fabs(rep[4]) / F; }
    else {
        gen_stribeck_mu(&m->p, Omega - m->y[3] / m->p.R_E, &mu1);
        gen_stribeck_mu(&m->p, Omega - m->y[4] / m->p.R_E, &mu2);
    }
    const double *y = m->y, *x = m->x;
    const double out[DBK_N_ROW] = {rep[0], rep[1], rep[2], xa[0], xa[1], xa[2], xa[3],
                                   y[0], y[1], y[2], x[0], x[1], x[2], x[3],
                                   y[3], y[4], y[5], x[4], x[5], x[6], x[7], rep[3], rep[4], mu1, mu2};
    memcpy(row, out, sizeof out);
}

/* outputs: the row of stepper.OUTPUT_NAMES at the current state and inputs */
static void dbk_outputs(dbk_model *m, double F, double Omega, double *row) {
    if (!m->have_last || F != m->last_F || Omega != m->last_Omega) dbk_refresh_modes(m, F, Omega);
    dbk_outputs_held(m, F, Omega, row);
}
#endif

#include "dbk_stability.c"
