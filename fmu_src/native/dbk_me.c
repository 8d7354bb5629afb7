/* Model Exchange of the native twin (FMI 2.0): the brake's side of nat_fmi2.c's ME functions,
 * included by fmi2_cs.c after dbk_instance.c. The host integrates the 14 states with its own
 * solver; the stick-slip is a hybrid system whose discrete state is each lining's mode (+1 / -1
 * sliding, the sign of the slip speed v_rel; 0 stuck), changed only in event mode by the rules
 * of the CS stepper (stepper.py: _switch and refresh_modes; Modelica's PartialFriction):
 *
 *   sliding: the mode holds while mode * v_rel > 0; when v_rel reaches zero or changes sign the
 *            lining sticks if the force it needs to move with the disc is within F mu_s (its
 *            speed is then set to the disc surface's: valuesOfContinuousStatesChanged), else it
 *            slides in the direction of that force;
 *   stuck:   y_i'' = 0 (the lining moves with the disc surface) until that force exceeds F mu_s,
 *            then it slides in its direction; a stuck lining whose speed is no longer the disc
 *            surface's (disc_speed changed) slides.
 *
 * The derivatives are the CS stepper's: the RK4 stage function of the modes (generated from
 * stepper._rk4_source and physics.py: gen_report_*) and the x-block's accelerations
 * (gen_xblock_matrix), through dbk_outputs_held.
 *
 * Event indicators, one per lining, with hysteresis (FMI: "a hysteresis should be added, in the
 * FMU, for the event indicators"): sliding: mode * v_rel + DBK_ME_HYSTERESIS (|Omega| + omega_s)
 * [rad/s], stuck: F mu_s (1 + DBK_ME_HYSTERESIS) - |Ff needed| [N]. An indicator crosses zero just
 * past the point where its mode's rule changes the mode (v_rel = 0, |Ff| = F mu_s), so the rule
 * holds at the located event, and right after a change the new mode's indicator starts at the
 * hysteresis, not at zero: no event at the restart, no chattering. */
#define DBK_NX 14
#define DBK_NZ 2
#define DBK_ME_HYSTERESIS 1e-8
/* more passes of the mode rules than this in one event mode: the modes do not settle (a -D
 * may lower it: tests/test_native_me.py builds with 0 to see the bound refuse) */
#ifndef DBK_ME_MAX_ITERATIONS
#define DBK_ME_MAX_ITERATIONS 10
#endif

/* the 14 states in the paper's order (q, q') from the model's y and x blocks */
static void dbk_me_states(const dbk_model *m, double *z) {
    const double *y = m->y, *x = m->x;
    const double s[DBK_NX] = {y[0], y[1], y[2], x[0], x[1], x[2], x[3], y[3], y[4], y[5], x[4], x[5], x[6], x[7]};
    memcpy(z, s, sizeof s);
}

static int dbk_me_set_time(dbk_instance *in, double t, const char *what) {
    if (!isfinite(t)) FAIL("%s: time must be finite, got %s", what, nat_repr(t).s);
    in->core.model.t = t;
    return DBK_OK;
}

/* z: DBK_NX finite values (checked by the caller) */
static int dbk_me_set_states(dbk_instance *in, const double *z, const char *what) {
    (void)what;
    dbk_model *m = &in->core.model;
    const double y[6] = {z[0], z[1], z[2], z[7], z[8], z[9]};
    const double x[8] = {z[3], z[4], z[5], z[6], z[10], z[11], z[12], z[13]};
    memcpy(m->y, y, sizeof y);
    memcpy(m->x, x, sizeof x);
    in->core.dirty = 1;
    return DBK_OK;
}

static int dbk_me_get_states(dbk_instance *in, double *z, const char *what) {
    if (!in->core.started) FAIL("%s: the model has not started", what);
    dbk_me_states(&in->core.model, z);
    return DBK_OK;
}

/* dz/dt: (q', q'') from the output row (displacements' rates are the velocities) */
static int dbk_me_derivatives(dbk_instance *in, double *dz, const char *what) {
    (void)what;
    if (dbk_refresh(in) != DBK_OK) return DBK_ERROR;
    const double *r = &in->core.reals[DBK_VR_ROW0];
    for (int i = 0; i < 7; i++) { dz[i] = r[14 + i]; dz[7 + i] = r[i]; }
    return DBK_OK;
}

static void dbk_me_indicator_values(const dbk_model *m, double F, double Omega, double *g) {
    for (int i = 0; i < DBK_NZ; i++) {
        if (F <= 0.0) g[i] = 1.0;
        else if (m->modes[i] == DBK_STICK)
            g[i] = F * m->mu_s * (1.0 + DBK_ME_HYSTERESIS) - fabs(dbk_stick_force(m, i, m->y));
        else
            g[i] = (double)m->modes[i] * (Omega - m->y[3 + i] / m->p.R_E)
                   + DBK_ME_HYSTERESIS * (fabs(Omega) + m->p.omega_s);
    }
}

static int dbk_me_indicators(dbk_instance *in, double *g, const char *what) {
    (void)what;
    if (dbk_refresh(in) != DBK_OK) return DBK_ERROR;
    dbk_me_indicator_values(&in->core.model, dbk_clamp(&in->core), in->core.reals[DBK_VR_DISC_SPEED], g);
    return DBK_OK;
}

/* the states' scales: the host's absolute tolerance is its relative one times these (fmpy's
 * CVode). Displacements: the largest of the equilibrium at the start inputs (1 um at least);
 * velocities: the disc surface speed |Omega| R_E (1 mm/s at least). Before the start: 1. */
static int dbk_me_nominals(dbk_instance *in, double *nominal, const char *what) {
    (void)what;
    for (int i = 0; i < DBK_NX; i++) nominal[i] = 1.0;
    if (!in->core.started) return DBK_OK;
    const dbk_model *m = &in->core.model;
    double z[14], F = dbk_clamp(&in->core), Omega = in->core.reals[DBK_VR_DISC_SPEED], q = 1e-6;
    gen_equilibrium(&m->p, F, Omega, z);
    for (int i = 0; i < 7; i++)
        if (isfinite(z[i]) && fabs(z[i]) > q) q = fabs(z[i]);
    double v = fmax(fabs(Omega) * m->p.R_E, 1e-3);
    for (int i = 0; i < 7; i++) { nominal[i] = q; nominal[7 + i] = v; }
    return DBK_OK;
}

/* one pass of the mode rules at the current state; *changed: a mode changed, *moved: a state */
static void dbk_me_rules(dbk_model *m, double F, double Omega, int *changed, int *moved) {
    const double V = Omega * m->p.R_E, limit = F * m->mu_s;
    for (int i = 0; i < 2; i++) {
        const int old = m->modes[i];
        const double v_rel = Omega - m->y[3 + i] / m->p.R_E;
        int mode = old;
        if (F <= 0.0) {  /* no clamp force: no friction, nothing to stick */
            mode = v_rel >= 0.0 ? 1 : -1;
        } else if (old == DBK_STICK) {  /* refresh_modes */
            if (fabs(m->y[3 + i] - V) <= 1e-12 * (fabs(V) + 1e-3)) {
                if (m->y[3 + i] != V) { m->y[3 + i] = V; *moved = 1; }
                double Freq = dbk_stick_force(m, i, m->y);
                if (fabs(Freq) > limit) mode = Freq > 0.0 ? 1 : -1;
            } else {
                mode = v_rel > 0.0 ? 1 : -1;
            }
        } else if ((double)old * v_rel <= 0.0) {  /* the slip speed reached zero: _switch */
            double Freq = dbk_stick_force(m, i, m->y);
            if (fabs(Freq) <= limit) {
                mode = DBK_STICK;
                if (m->y[3 + i] != V) { m->y[3 + i] = V; *moved = 1; }
            } else {
                mode = Freq > 0.0 ? 1 : -1;
                /* never a sliding mode against the slip speed (its indicator would stay < 0) */
                if (v_rel != 0.0 && (double)mode * v_rel < 0.0) mode = v_rel > 0.0 ? 1 : -1;
            }
        }
        if (mode != old) { m->modes[i] = mode; *changed = 1; }
    }
}

/* fmi2NewDiscreteStates: one pass of the rules; needed while a pass changed a mode (the host
 * calls again until a pass changes nothing); bounded by DBK_ME_MAX_ITERATIONS per event */
static int dbk_me_update(dbk_instance *in, int *needed, int *values_changed, const char *what) {
    dbk_core *c = &in->core;
    if (dbk_refresh(in) != DBK_OK) return DBK_ERROR;
    int changed = 0, moved = 0;
    const double F = dbk_clamp(c), Omega = c->reals[DBK_VR_DISC_SPEED];
    dbk_me_rules(&c->model, F, Omega, &changed, &moved);
    c->model.last_F = F; c->model.last_Omega = Omega; c->model.have_last = 1;
    if (changed) c->model.n_events += 1;
    if (changed || moved) c->dirty = 1;
    if (moved) c->me_states_changed = 1;
    if (changed && ++c->me_iterations > DBK_ME_MAX_ITERATIONS) {
        c->phase = ST_ERROR;
        FAIL("%s at t = %s s: the lining modes did not settle in %d passes of the stick-slip rules "
             "(modes %d %d)", what, nat_repr(c->model.t).s, DBK_ME_MAX_ITERATIONS,
             c->model.modes[0], c->model.modes[1]);
    }
    if (dbk_refresh(in) != DBK_OK) return DBK_ERROR;
    *needed = changed;
    *values_changed = c->me_states_changed;
    return DBK_OK;
}

/* a new event mode (and its iteration count) */
static void dbk_me_enter_event(dbk_instance *in) {
    in->core.me_iterations = 0;
    in->core.me_states_changed = 0;
}

/* the brake's side of the ME functions of nat_fmi2.c and nat_fmi3.c (nat_me.c) */
#define NAT_MODEL_EXCHANGE 1
#define NAT_ME_EVENT 0
#define NAT_ME_CONTINUOUS 1
#define NAT_NX DBK_NX
#define NAT_NZ DBK_NZ
#define nat_model_me_set_time dbk_me_set_time
#define nat_model_me_set_states dbk_me_set_states
#define nat_model_me_get_states dbk_me_get_states
#define nat_model_me_derivatives dbk_me_derivatives
#define nat_model_me_indicators dbk_me_indicators
#define nat_model_me_nominals dbk_me_nominals
#define nat_model_me_update dbk_me_update
#define nat_model_me_enter_event dbk_me_enter_event
