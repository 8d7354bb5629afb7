/* The instance of the native twin, whatever the FMI version (included by fmi2_cs.c and
 * fmi3_cs.c): the variable store, the phases, the checks of what the host sets, starting the
 * model, the outputs and the live eigenvalues, the FMU state; at the end, the per-model
 * interface that the FMI layers written once for every native model (nat_fmi2.c, nat_fmi3.c)
 * call. They translate their calls and types to these and return the status (0 OK, 1 warning,
 * 2 discard, 3 error: the same numbers in FMI 2.0 and 3.0). Behaviour follows the pythonfmu FMU (fmu_src/fmi_slave.py,
 * fmu_src/DiscBrake7DOF.py). */
#include "nat_fmi.h"  /* the FMI plumbing every native model shares: phases, checks, logging */
#include "dbk_model.c"
#include "dbk_interface_gen.h"

#define DBK_OK NAT_OK
#define DBK_WARNING NAT_WARNING
#define DBK_DISCARD NAT_DISCARD
#define DBK_ERROR NAT_ERROR

typedef nat_vr dbk_vr;
typedef nat_phase dbk_phase;
#define ST_INSTANTIATED NAT_INSTANTIATED
#define ST_INIT NAT_INIT
#define ST_STEP NAT_STEP
#define ST_TERMINATED NAT_TERMINATED
#define ST_ERROR NAT_ERROR_STATE
#define dbk_phase_name nat_phase_name

typedef struct {
    dbk_phase phase;
    int started, dirty, stab_pending, have_stab, warned_negative_pressure;
    double stab_F, stab_Omega;
    double t_start;  /* the start time of the experiment [s] */
    double reals[DBK_N_VARS];
    int ints[DBK_N_VARS];
    dbk_model model;
    int me_mode, me_iterations, me_states_changed;  /* Model Exchange (dbk_me.c, nat_fmi2.c) */
} dbk_core;  /* everything an FMU state holds */

typedef struct dbk_instance dbk_instance;
struct dbk_instance {
    nat_host host;  /* first: a nat_host * is a dbk_instance * */
    dbk_core core;
};

#define DBK_STATE_MAGIC 0x444b4231u /* "DKB1" */

#define dbk_log(in, ...) nat_log(&(in)->host, __VA_ARGS__)

#define FAIL(...) NAT_FAIL(&in->host, __VA_ARGS__)

static void dbk_load_starts(dbk_core *c) {
    for (int vr = 0; vr < DBK_N_VARS; vr++) {
        c->reals[vr] = dbk_vars[vr].type == 'R' ? dbk_vars[vr].start : 0.0;
        c->ints[vr] = dbk_vars[vr].type != 'R' ? (int)dbk_vars[vr].start : 0;
    }
    c->started = 0; c->dirty = 1; c->stab_pending = 0; c->have_stab = 0;
    c->warned_negative_pressure = 0;
    c->t_start = 0.0;
    c->me_mode = c->me_iterations = c->me_states_changed = 0;
    c->phase = ST_INSTANTIATED;
}

static void dbk_param_values(const dbk_core *c, dbk_params *p, double *values) {
    double *fields = (double *)p;  /* dbk_params: DBK_N_PARAMS doubles in field order */
    for (int i = 0; i < DBK_N_PARAMS; i++) values[i] = fields[i] = c->reals[dbk_param_vr[i]];
}

static double dbk_clamp(const dbk_core *c) {
    double F;
    gen_clamp_force(&c->model.p, c->reals[DBK_VR_BRAKE_PRESSURE], &F);
    return F;
}

/* write the outputs of the model at the stored inputs (stepper.outputs + the slave's _publish);
 * 0, or -1 if one is not finite (then nothing is written) */
static int dbk_publish(dbk_core *c, int hold_modes) {
    double F = dbk_clamp(c), Omega = c->reals[DBK_VR_DISC_SPEED], row[DBK_N_ROW + 2], torque;
    if (hold_modes) dbk_outputs_held(&c->model, F, Omega, row);  /* Model Exchange */
    else dbk_outputs(&c->model, F, Omega, row);
    gen_brake_torque(&c->model.p, row[21], row[22], &torque);
    row[DBK_N_ROW] = F; row[DBK_N_ROW + 1] = torque;
    double z0 = 0.0, z1 = 0.0, z2 = 0.0;  /* x - x: 0 if x is finite, else NaN (three chains) */
    for (int i = 0; i + 2 < DBK_N_ROW + 2; i += 3) {
        z0 += row[i] - row[i]; z1 += row[i + 1] - row[i + 1]; z2 += row[i + 2] - row[i + 2];
    }
    if (z0 + z1 + z2 != 0.0) return -1;
    for (int i = 0; i < DBK_N_ROW; i++) c->reals[DBK_VR_ROW0 + i] = row[i];
    c->reals[DBK_VR_CLAMP_FORCE] = F;
    c->reals[DBK_VR_BRAKE_TORQUE] = torque;
    c->ints[DBK_VR_STUCK1] = c->model.modes[0] == DBK_STICK && F > 0.0;
    c->ints[DBK_VR_STUCK2] = c->model.modes[1] == DBK_STICK && F > 0.0;
    if (!c->have_stab || c->stab_F != F || c->stab_Omega != Omega) {
        c->have_stab = 1; c->stab_F = F; c->stab_Omega = Omega; c->stab_pending = 1;
    }
    c->dirty = 0;
    return 0;
}
#define DBK_NONFINITE "the outputs of the model are not all finite at these inputs and state " \
    "(brake_pressure = %s Pa, disc_speed = %s rad/s)"

/* _start: check the parameters, make the model and place the initial state */
static int dbk_start(dbk_instance *in) {
    dbk_core *c = &in->core;
    dbk_params p;
    double values[DBK_N_PARAMS];
    char msg[512];
    dbk_param_values(c, &p, values);
    const char *why = dbk_check(&p, values, dbk_param_names, dbk_param_positive,
                                c->reals[DBK_VR_MAX_STEP], DBK_MIN_MAX_STEP, msg, sizeof msg);
    if (why) FAIL("%s", why);
    dbk_model m;
    dbk_init(&m, &p, c->reals[DBK_VR_MAX_STEP]);
    double z[14] = {0};
    if (c->ints[DBK_VR_START_AT_EQUILIBRIUM]) {
        double F;
        gen_clamp_force(&p, c->reals[DBK_VR_BRAKE_PRESSURE], &F);
        gen_equilibrium(&p, F, c->reals[DBK_VR_DISC_SPEED], z);
        for (int i = 0; i < 14; i++)
            if (!isfinite(z[i])) FAIL("invalid parameter: no equilibrium for these parameters (singular stiffness)");
    }
    dbk_set_initial(&m, z, c->t_start);
    c->model = m;
    c->started = 1;
    c->have_stab = 0;
    if (dbk_publish(c, 0) != 0)
        FAIL(DBK_NONFINITE, nat_repr(c->reals[DBK_VR_BRAKE_PRESSURE]).s, nat_repr(c->reals[DBK_VR_DISC_SPEED]).s);
    return DBK_OK;
}

static int dbk_refresh(dbk_instance *in) {
    if (!in->core.started) return dbk_start(in);
    if (in->core.dirty && dbk_publish(&in->core, in->host.model_exchange) != 0)
        FAIL(DBK_NONFINITE, nat_repr(in->core.reals[DBK_VR_BRAKE_PRESSURE]).s,
             nat_repr(in->core.reals[DBK_VR_DISC_SPEED]).s);
    return DBK_OK;
}

static int dbk_form_stability(dbk_instance *in) {
    dbk_core *c = &in->core;
    if (!c->stab_pending) return DBK_OK;
    int n;
    double g, f;
    if (dbk_live_outputs(&c->model.p, c->stab_F, c->stab_Omega, &n, &g, &f) != 0)
        FAIL("the eigenvalues of the linearization at F = %.17g N, disc_speed = %.17g rad/s "
             "could not be found", c->stab_F, c->stab_Omega);
    if (!(isfinite(g) && isfinite(f)))
        FAIL("the live eigenvalues at F = %.17g N, disc_speed = %.17g rad/s are not finite (growth_rate "
             "%s 1/s, unstable_frequency %s Hz)", c->stab_F, c->stab_Omega, nat_repr(g).s, nat_repr(f).s);
    c->ints[DBK_VR_N_UNSTABLE] = n;
    c->reals[DBK_VR_GROWTH_RATE] = g;
    c->reals[DBK_VR_UNSTABLE_FREQUENCY] = f;
    c->stab_pending = 0;
    return DBK_OK;
}

static int dbk_is_stability(dbk_vr vr) {
    return vr == DBK_VR_N_UNSTABLE || vr == DBK_VR_GROWTH_RATE || vr == DBK_VR_UNSTABLE_FREQUENCY;
}

static int dbk_check_vrs(dbk_instance *in, const dbk_vr vr[], size_t n, const void *values, char type,
                         const char *what) {
    return nat_check_vrs(&in->host, dbk_vars, DBK_N_VARS, vr, n, values, type, what);
}

static int dbk_get(dbk_instance *in, const dbk_vr vr[], size_t n, const void *values, char type,
                          const char *what) {
    if (dbk_check_vrs(in, vr, n, values, type, what) != DBK_OK) return DBK_ERROR;
    if (in->core.phase == ST_TERMINATED && !in->core.started)
        FAIL("%s called after %sTerminate of a model that never started", what, NAT_API(what));
    int needs_outputs = 0, needs_stab = 0;
    for (size_t i = 0; i < n; i++) {
        if (dbk_vars[vr[i]].causality == 'o') needs_outputs = 1;
        if (dbk_is_stability(vr[i])) needs_stab = 1;
    }
    (void)needs_outputs;  /* outputs are up to date unless the model is not started or dirty */
    if (!in->core.started || in->core.dirty || (needs_stab && in->core.stab_pending)) {
        dbk_core saved = in->core;  /* a refused read changes nothing */
        if (dbk_refresh(in) != DBK_OK) { in->core = saved; return DBK_ERROR; }
        if (needs_stab && dbk_form_stability(in) != DBK_OK) { in->core = saved; return DBK_ERROR; }
    }
    return DBK_OK;
}

/* ---------------------------------------------------------------- calls, whatever the API */

/* set Reals (inputs and parameters): all checked first, a refused call changes nothing */
static int dbk_set_reals(dbk_instance *in, const dbk_vr vr[], size_t n, const double value[],
                         const char *what) {
    if (nat_check_set(&in->host, dbk_vars, DBK_N_VARS, in->core.phase, vr, n, value, 'R', what) != DBK_OK)
        return DBK_ERROR;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == DBK_VR_BRAKE_PRESSURE && value[i] < 0.0 && !in->core.warned_negative_pressure) {
            in->core.warned_negative_pressure = 1;
            dbk_log(in, DBK_WARNING, "logStatusWarning", "brake_pressure %s Pa < 0 is treated as 0 "
                    "(brake released); this warning is given once", nat_repr(value[i]).s);
        }
        in->core.reals[vr[i]] = value[i];
        if (dbk_vars[vr[i]].causality == 'i') in->core.dirty = 1;
    }
    return DBK_OK;
}

/* may the host set these Integer/Boolean variables now (type: 'I' or 'B')? */
static int dbk_check_set(dbk_instance *in, const dbk_vr vr[], size_t n, const void *values, char type,
                         const char *what) {
    return nat_check_set(&in->host, dbk_vars, DBK_N_VARS, in->core.phase, vr, n, values, type, what);
}

static int dbk_enter_init(dbk_instance *in, const char *what) {
    return nat_enter_init(&in->host, &in->core.phase, what);
}

static int dbk_exit_init(dbk_instance *in, const char *what) {
    if (nat_may_exit_init(&in->host, in->core.phase, what) != DBK_OK) return DBK_ERROR;
    dbk_core saved = in->core;
    if (dbk_start(in) != DBK_OK) { in->core = saved; return DBK_ERROR; }
    in->core.phase = ST_STEP;
    return DBK_OK;
}

static int dbk_terminate(dbk_instance *in, const char *what) {
    return nat_terminate(&in->host, &in->core.phase, what);
}

/* one communication step: the model advanced with the stored inputs, then the outputs. A
 * refused step (wrong phase, bad arguments, beyond the work bound) changes nothing; a step
 * the model fails (or whose outputs are not finite) leaves the instance in ST_ERROR. */
static int dbk_step(dbk_instance *in, double t, double step, const char *what) {
    dbk_core *core = &in->core;
    const double now = core->model.t;
    if (nat_check_step(&in->host, core->phase, t, now, step, what) != DBK_OK) return DBK_ERROR;
    core->model.t = t;  /* the host's clock (within the tolerance) */
    char msg[512];
    double F = dbk_clamp(core), Omega = core->reals[DBK_VR_DISC_SPEED];
    int failed = dbk_advance(&core->model, step, F, Omega, msg, sizeof msg);  /* restores its state */
    if (failed) {
        core->model.t = now;
        if (failed == -1) core->phase = ST_ERROR;
        FAIL("do_step at t = %s s, step %s s: %s", nat_repr(t).s, nat_repr(step).s, msg);
    }
    if (dbk_publish(core, 0) != 0) {
        core->phase = ST_ERROR;
        FAIL("do_step at t = %s s, step %s s: " DBK_NONFINITE, nat_repr(t).s, nat_repr(step).s,
             nat_repr(core->reals[DBK_VR_BRAKE_PRESSURE]).s, nat_repr(core->reals[DBK_VR_DISC_SPEED]).s);
    }
    return DBK_OK;
}

/* the FMU state: a copy of the core, with a header; serialized after the build's GUID */
typedef struct { nat_state_header head; dbk_core core; } dbk_saved;
#define DBK_SERIALIZED_SIZE (sizeof(dbk_saved) + sizeof DBK_GUID)

static int dbk_is_saved(const void *state) {
    return nat_is_state(state, DBK_STATE_MAGIC, sizeof(dbk_saved), DBK_GUID);
}

static void dbk_serialize(const dbk_saved *s, unsigned char *bytes) { nat_serialize(s, sizeof *s, DBK_GUID, bytes); }

#define dbk_all_finite nat_all_finite
#define dbk_is_flag nat_is_flag

/* A deserialized core is input from outside (a file, a host's checkpoint): every field it
 * restores is checked (integers in range, doubles finite, the parameters as at set-up, the
 * store agreeing with the model in step mode), and what can be rebuilt is rebuilt instead of
 * trusted (the derived matrices, the caches). NULL if it is fine (and rebuilt), else why not. */
static const char *dbk_validate_core(dbk_core *c, char *msg, size_t n) {
    if (!nat_is_phase((int)c->phase)) return "the phase is not one of the FMU's";
    if (!(dbk_is_flag(c->started) && dbk_is_flag(c->dirty) && dbk_is_flag(c->stab_pending)
          && dbk_is_flag(c->have_stab) && dbk_is_flag(c->warned_negative_pressure)))
        return "a flag of the instance is neither 0 nor 1";
    if (!(dbk_is_flag(c->me_mode) && dbk_is_flag(c->me_states_changed) && c->me_iterations >= 0
          && c->me_iterations <= 1000))
        return "the Model Exchange mode or event iteration count is out of its range";
    if (c->phase == ST_STEP && !c->started) return "step mode with a model that never started";
    if (!(isfinite(c->stab_F) && isfinite(c->stab_Omega) && isfinite(c->t_start)))
        return "a time or an operating point of the instance is not finite";
    for (int vr = 0; vr < DBK_N_VARS; vr++) {
        if (!isfinite(c->reals[vr])) {
            snprintf(msg, n, "the value of %s is not finite", dbk_vars[vr].name);
            return msg;
        }
        char t = dbk_vars[vr].type;
        int v = c->ints[vr];
        int ok = t == 'R' ? v == 0 : vr == DBK_VR_N_UNSTABLE ? v >= 0 && v <= 14 : dbk_is_flag(v);
        if (!ok) {
            snprintf(msg, n, "the value %d of %s is out of its range", v, dbk_vars[vr].name);
            return msg;
        }
    }
    dbk_model *m = &c->model;
    if (!c->started) {  /* no model yet: the next start makes it */
        memset(m, 0, sizeof *m);
        return NULL;
    }
    double values[DBK_N_PARAMS];
    memcpy(values, &m->p, sizeof values);
    char why[512];
    const char *bad = dbk_check(&m->p, values, dbk_param_names, dbk_param_positive, m->max_step,
                                DBK_MIN_MAX_STEP, why, sizeof why);
    if (bad) {
        snprintf(msg, n, "the model's parameters are refused: %s", bad);
        return msg;
    }
    if (c->phase == ST_STEP) {  /* the store shows the parameters the model uses */
        for (int i = 0; i < DBK_N_PARAMS; i++)
            if (c->reals[dbk_param_vr[i]] != values[i]) {
                snprintf(msg, n, "parameter %s is %s in the store but %s in the model", dbk_param_names[i],
                         nat_repr(c->reals[dbk_param_vr[i]]).s, nat_repr(values[i]).s);
                return msg;
            }
        if (c->reals[DBK_VR_MAX_STEP] != m->max_step) return "max_step differs between the store and the model";
    }
    if (!(isfinite(m->t) && dbk_all_finite(m->y, 6) && dbk_all_finite(m->x, 8)))
        return "the model's time or state is not finite";
    for (int i = 0; i < 2; i++)
        if (!(m->modes[i] >= -1 && m->modes[i] <= 1)) {
            snprintf(msg, n, "the mode %d of lining %d is not -1, 0 or 1", m->modes[i], i + 1);
            return msg;
        }
    if (!(isfinite(m->n_substeps) && m->n_substeps >= 0.0 && isfinite(m->n_events) && m->n_events >= 0.0))
        return "the model's work counters are not finite numbers >= 0";
    if (!(dbk_is_flag(m->have_last) && isfinite(m->last_F) && isfinite(m->last_Omega)))
        return "the model's last inputs are not finite";
    /* rebuilt, not trusted: what dbk_init derives from the parameters, and every cache */
    gen_static_mu(&m->p, 0.0, &m->mu_s);
    m->invR = 1.0 / m->p.R_E;
    gen_xblock_matrix(&m->p, m->A9);
    m->have_plan = 0; m->plan_dt = m->plan_max_step = m->plan_h = m->plan_key = 0.0; m->plan_n = 0;
    m->phi_slot = 0; m->n_memo = 0; m->n_phi = 0; m->next_phi = 0;
    memset(m->memo, 0, sizeof m->memo); memset(m->phi_key, 0, sizeof m->phi_key);
    memset(m->phi_cache, 0, sizeof m->phi_cache);
    m->n_event_log = 0; memset(m->event_t, 0, sizeof m->event_t);
    m->have_coef = 0; m->coef_mode[0] = m->coef_mode[1] = 0; m->coef_F = m->coef_Omega = 0.0;
    memset(m->coef, 0, sizeof m->coef);
    /* the outputs too: computed again from the model at the next read, never the stored ones */
    c->dirty = 1; c->have_stab = 0; c->stab_pending = 0;
    return NULL;
}

/* a state from outside (deserialized, or set from the host's memory) checked field by field and
 * its caches rebuilt (dbk_validate_core), with the reason logged if it is refused */
static int dbk_validate(dbk_instance *in, dbk_saved *s, const char *what) {
    char msg[768];
    const char *why = dbk_validate_core(&s->core, msg, sizeof msg);
    if (why) FAIL("%s: the state is refused: %s", what, why);
    return DBK_OK;
}

/* bytes -> *out (checked: this build's GUID, header, then every field: dbk_validate) */
static int dbk_deserialize(dbk_instance *in, const unsigned char *bytes, size_t size, dbk_saved *out,
                           const char *what) {
    if (nat_deserialize_header(&in->host, bytes, size, DBK_GUID, out, DBK_STATE_MAGIC, sizeof *out, what) != DBK_OK)
        return DBK_ERROR;
    return dbk_validate(in, out, what);
}

/* the FMU's time [s]: the model's once it started, the start time before (FMI 3.0: time) */
NAT_MAYBE_UNUSED static double dbk_time(const dbk_instance *in) { return in->core.started ? in->core.model.t : in->core.t_start; }

/* ---------------------------------------------------------------- the per-model interface */

#define NAT_INSTANCE dbk_instance
#define NAT_SAVED dbk_saved
#define NAT_GUID DBK_GUID
#define NAT_N_VARS DBK_N_VARS
#define NAT_VARS dbk_vars
#define NAT_STATE_MAGIC DBK_STATE_MAGIC
#define NAT_SERIALIZED_SIZE DBK_SERIALIZED_SIZE
#define nat_model_load_starts dbk_load_starts
#define nat_model_get dbk_get
#define nat_model_set_reals dbk_set_reals
#define nat_model_check_set dbk_check_set
#define nat_model_enter_init dbk_enter_init
#define nat_model_exit_init dbk_exit_init
#define nat_model_terminate dbk_terminate
#define nat_model_step dbk_step
#define nat_model_time dbk_time
#define nat_model_is_saved dbk_is_saved
#define nat_model_serialize dbk_serialize
#define nat_model_deserialize dbk_deserialize
#define nat_model_validate dbk_validate
