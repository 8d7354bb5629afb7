/* FMI 2.0 Co-Simulation plumbing of the native twin (DiscBrake7DOF-native.fmu).
 *
 * Written once, model-agnostic: the variable table (dbk_interface_gen.h, generated from
 * discbrake7dof/interface.py and the reference build's modelDescription.xml) and the model
 * (dbk_model.c, whose equations are generated from physics.py) are included here, so the
 * FMU's sources are one translation unit: compile fmi2_cs.c with sources/ on the include
 * path (C99, libm).
 *
 * Behaviour follows the pythonfmu FMU (fmu_src/fmi_slave.py, fmu_src/DiscBrake7DOF.py):
 * Reals set by the host must be finite; parameters are checked when the model starts
 * (exit of initialization mode, or a read before it); a refused call logs its reason with
 * fmi2Error status and changes nothing; outputs are brought up to date on the first read
 * after an input changed; the live eigenvalues are formed on their first read after the
 * inputs changed. The FMU state is a copy of the instance's values and model.
 */
#include <stdarg.h>
#include <stdint.h>
#include "fmi2Functions.h"
#include "dbk_model.c"
#include "dbk_interface_gen.h"

typedef enum { ST_INSTANTIATED, ST_INIT, ST_STEP, ST_TERMINATED } dbk_phase;
static const char *const dbk_phase_name[] = {"instantiated", "initialization mode", "step mode",
                                            "terminated"};

typedef struct {
    dbk_phase phase;
    int started, dirty, stab_pending, have_stab, warned_negative_pressure;
    double stab_F, stab_Omega;
    double reals[DBK_N_VARS];
    int ints[DBK_N_VARS];
    dbk_model model;
} dbk_core;  /* everything an FMU state holds */

typedef struct {
    dbk_core core;
    fmi2CallbackFunctions cb;
    char name[128];
    int logging;
} dbk_instance;

#define DBK_STATE_MAGIC 0x444b4231u /* "DKB1" */

static void dbk_log(dbk_instance *in, fmi2Status status, const char *category, const char *fmt, ...) {
    char msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (in && in->cb.logger && (in->logging || status >= fmi2Warning)) {
        /* the message is the format (hosts such as fmpy do not format it): no conversions */
        for (char *c = msg; *c; c++)
            if (*c == '%') *c = '#';
        in->cb.logger(in->cb.componentEnvironment, in->name, status, category, msg);
    }
}

#define FAIL(...) do { dbk_log(in, fmi2Error, "logStatusError", __VA_ARGS__); return fmi2Error; } while (0)

static void dbk_load_starts(dbk_core *c) {
    for (int vr = 0; vr < DBK_N_VARS; vr++) {
        c->reals[vr] = dbk_vars[vr].type == 'R' ? dbk_vars[vr].start : 0.0;
        c->ints[vr] = dbk_vars[vr].type != 'R' ? (int)dbk_vars[vr].start : 0;
    }
    c->started = 0; c->dirty = 1; c->stab_pending = 0; c->have_stab = 0;
    c->warned_negative_pressure = 0;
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

/* write the outputs of the model at the stored inputs (stepper.outputs + the slave's _publish) */
static void dbk_publish(dbk_core *c) {
    double F = dbk_clamp(c), Omega = c->reals[DBK_VR_DISC_SPEED], row[DBK_N_ROW];
    dbk_outputs(&c->model, F, Omega, row);
    for (int i = 0; i < DBK_N_ROW; i++) c->reals[DBK_VR_ROW0 + i] = row[i];
    c->reals[DBK_VR_CLAMP_FORCE] = F;
    gen_brake_torque(&c->model.p, row[21], row[22], &c->reals[DBK_VR_BRAKE_TORQUE]);
    c->ints[DBK_VR_STUCK1] = c->model.modes[0] == DBK_STICK && F > 0.0;
    c->ints[DBK_VR_STUCK2] = c->model.modes[1] == DBK_STICK && F > 0.0;
    if (!c->have_stab || c->stab_F != F || c->stab_Omega != Omega) {
        c->have_stab = 1; c->stab_F = F; c->stab_Omega = Omega; c->stab_pending = 1;
    }
    c->dirty = 0;
}

/* _start: check the parameters, make the model and place the initial state */
static fmi2Status dbk_start(dbk_instance *in) {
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
    dbk_set_initial(&m, z, 0.0);
    c->model = m;
    c->started = 1;
    c->have_stab = 0;
    dbk_publish(c);
    return fmi2OK;
}

static fmi2Status dbk_refresh(dbk_instance *in) {
    if (!in->core.started) return dbk_start(in);
    if (in->core.dirty) dbk_publish(&in->core);
    return fmi2OK;
}

static fmi2Status dbk_form_stability(dbk_instance *in) {
    dbk_core *c = &in->core;
    if (!c->stab_pending) return fmi2OK;
    int n;
    double g, f;
    if (dbk_live_outputs(&c->model.p, c->stab_F, c->stab_Omega, &n, &g, &f) != 0)
        FAIL("the eigenvalues of the linearization at F = %.17g N, disc_speed = %.17g rad/s "
             "could not be found", c->stab_F, c->stab_Omega);
    c->ints[DBK_VR_N_UNSTABLE] = n;
    c->reals[DBK_VR_GROWTH_RATE] = g;
    c->reals[DBK_VR_UNSTABLE_FREQUENCY] = f;
    c->stab_pending = 0;
    return fmi2OK;
}

static int dbk_is_stability(fmi2ValueReference vr) {
    return vr == DBK_VR_N_UNSTABLE || vr == DBK_VR_GROWTH_RATE || vr == DBK_VR_UNSTABLE_FREQUENCY;
}

/* ---------------------------------------------------------------- FMI functions */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)fmuResourceLocation; (void)visible;
    if (!functions || !functions->allocateMemory || !functions->freeMemory) return NULL;
    dbk_instance probe;
    memset(&probe, 0, sizeof probe);
    probe.cb = *functions;
    snprintf(probe.name, sizeof probe.name, "%s", instanceName ? instanceName : "?");
    dbk_instance *in = &probe;
    if (fmuType != fmi2CoSimulation) {
        dbk_log(in, fmi2Error, "logStatusError", "this FMU supports Co-Simulation only");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, DBK_GUID) != 0) {
        dbk_log(in, fmi2Error, "logStatusError", "GUID %s does not match this FMU's %s",
                fmuGUID ? fmuGUID : "(null)", DBK_GUID);
        return NULL;
    }
    in = (dbk_instance *)functions->allocateMemory(1, sizeof(dbk_instance));
    if (!in) return NULL;
    *in = probe;
    in->logging = loggingOn ? 1 : 0;
    dbk_load_starts(&in->core);
    return in;
}

void fmi2FreeInstance(fmi2Component c) {
    dbk_instance *in = (dbk_instance *)c;
    if (in) in->cb.freeMemory(in);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String cats[]) {
    (void)n; (void)cats;
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    in->logging = loggingOn ? 1 : 0;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,
                               fmi2Real startTime, fmi2Boolean stopDefined, fmi2Real stopTime) {
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stopTime;
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (in->core.phase != ST_INSTANTIATED)
        FAIL("fmi2SetupExperiment called in %s (only after fmi2Instantiate)", dbk_phase_name[in->core.phase]);
    if (!isfinite(startTime)) FAIL("start time must be finite, got %.17g", startTime);
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (in->core.phase != ST_INSTANTIATED)
        FAIL("fmi2EnterInitializationMode called in %s", dbk_phase_name[in->core.phase]);
    in->core.phase = ST_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (in->core.phase != ST_INIT)
        FAIL("fmi2ExitInitializationMode called in %s", dbk_phase_name[in->core.phase]);
    dbk_core saved = in->core;
    if (dbk_start(in) != fmi2OK) { in->core = saved; return fmi2Error; }
    in->core.phase = ST_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (in->core.phase != ST_STEP && in->core.phase != ST_INIT)
        FAIL("fmi2Terminate called in %s", dbk_phase_name[in->core.phase]);
    in->core.phase = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    dbk_load_starts(&in->core);
    return fmi2OK;
}

static fmi2Status dbk_check_vrs(dbk_instance *in, const fmi2ValueReference vr[], size_t n, char type,
                                const char *what) {
    if (n > 0 && !vr) FAIL("%s: no value references", what);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= DBK_N_VARS) FAIL("%s: no variable with valueReference=%u", what, (unsigned)vr[i]);
        char t = dbk_vars[vr[i]].type;
        if (!(t == type || (type == 'I' && t == 'I') || (type == 'B' && t == 'B')))
            FAIL("variable with valueReference=%u is not of type %s", (unsigned)vr[i],
                 type == 'R' ? "Real" : type == 'I' ? "Integer" : "Boolean");
    }
    return fmi2OK;
}

static fmi2Status dbk_get(dbk_instance *in, const fmi2ValueReference vr[], size_t n, char type,
                          const char *what) {
    if (dbk_check_vrs(in, vr, n, type, what) != fmi2OK) return fmi2Error;
    if (in->core.phase == ST_TERMINATED && !in->core.started)
        FAIL("%s called after fmi2Terminate of a model that never started", what);
    int needs_outputs = 0, needs_stab = 0;
    for (size_t i = 0; i < n; i++) {
        if (dbk_vars[vr[i]].causality == 'o') needs_outputs = 1;
        if (dbk_is_stability(vr[i])) needs_stab = 1;
    }
    (void)needs_outputs;  /* outputs are up to date unless the model is not started or dirty */
    if (!in->core.started || in->core.dirty || (needs_stab && in->core.stab_pending)) {
        dbk_core saved = in->core;  /* a refused read changes nothing */
        if (dbk_refresh(in) != fmi2OK) { in->core = saved; return fmi2Error; }
        if (needs_stab && dbk_form_stability(in) != fmi2OK) { in->core = saved; return fmi2Error; }
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (dbk_get(in, vr, n, 'R', "fmi2GetReal") != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < n; i++) value[i] = in->core.reals[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (dbk_get(in, vr, n, 'I', "fmi2GetInteger") != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < n; i++) value[i] = in->core.ints[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (dbk_get(in, vr, n, 'B', "fmi2GetBoolean") != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < n; i++) value[i] = in->core.ints[vr[i]] ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
    (void)value;
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (n == 0) return fmi2OK;
    FAIL("variable with valueReference=%u is not of type String", (unsigned)vr[0]);
}

/* may the host set variable vr now? NULL if so, else why not */
static const char *dbk_settable(const dbk_instance *in, fmi2ValueReference vr) {
    char caus = dbk_vars[vr].causality;
    if (caus == 'o') return "is an output";
    if (in->core.phase == ST_TERMINATED) return "cannot be set after fmi2Terminate";
    if (caus == 'p' && in->core.phase == ST_STEP)
        return "is a fixed parameter: it can be set only before fmi2ExitInitializationMode";
    return NULL;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (dbk_check_vrs(in, vr, n, 'R', "fmi2SetReal") != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < n; i++) {  /* check all first: a refused call changes nothing */
        const char *why = dbk_settable(in, vr[i]);
        if (why) FAIL("%s %s", dbk_vars[vr[i]].name, why);
        if (!isfinite(value[i]))
            FAIL("%s %s must be finite, got %s", dbk_vars[vr[i]].causality == 'i' ? "input" : "parameter",
                 dbk_vars[vr[i]].name, dbk_repr(value[i]).s);
    }
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == DBK_VR_BRAKE_PRESSURE && value[i] < 0.0 && !in->core.warned_negative_pressure) {
            in->core.warned_negative_pressure = 1;
            dbk_log(in, fmi2Warning, "logStatusWarning", "brake_pressure %s Pa < 0 is treated as 0 "
                    "(brake released); this warning is given once", dbk_repr(value[i]).s);
        }
        in->core.reals[vr[i]] = value[i];
        if (dbk_vars[vr[i]].causality == 'i') in->core.dirty = 1;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]) {
    (void)value;
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (dbk_check_vrs(in, vr, n, 'I', "fmi2SetInteger") != fmi2OK) return fmi2Error;
    if (n > 0) FAIL("%s %s", dbk_vars[vr[0]].name, "is an output");
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (dbk_check_vrs(in, vr, n, 'B', "fmi2SetBoolean") != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        const char *why = dbk_settable(in, vr[i]);
        if (why) FAIL("%s %s", dbk_vars[vr[i]].name, why);
    }
    for (size_t i = 0; i < n; i++) in->core.ints[vr[i]] = value[i] ? 1 : 0;
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) {
    (void)value;
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (n == 0) return fmi2OK;
    FAIL("variable with valueReference=%u is not of type String", (unsigned)vr[0]);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real step,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (in->core.phase != ST_STEP)
        FAIL("fmi2DoStep called in %s (only after fmi2ExitInitializationMode)", dbk_phase_name[in->core.phase]);
    if (!(0.0 < step && step < INFINITY))
        FAIL("communication step size must be finite and > 0, got %s", dbk_repr(step).s);
    if (!isfinite(currentCommunicationPoint))
        FAIL("communication point must be finite, got %.17g", currentCommunicationPoint);
    dbk_core *core = &in->core;
    char msg[512];
    double F = dbk_clamp(core), Omega = core->reals[DBK_VR_DISC_SPEED];
    if (dbk_advance(&core->model, step, F, Omega, msg, sizeof msg) != 0) {  /* restores its state */
        FAIL("do_step at t = %s s, step %s s: %s", dbk_repr(currentCommunicationPoint).s,
             dbk_repr(step).s, msg);
    }
    dbk_publish(core);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    FAIL("fmi2CancelStep: steps are never asynchronous here");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    FAIL("fmi2SetRealInputDerivatives is not supported (canInterpolateInputs is false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    FAIL("fmi2GetRealOutputDerivatives is not supported (maxOutputDerivativeOrder is 0)");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real du[],
                                        fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    FAIL("fmi2GetDirectionalDerivative is not supported");
}

static fmi2Status dbk_status_query(fmi2Component c, const char *what) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    dbk_log(in, fmi2Discard, "logStatusDiscard", "%s: no asynchronous steps", what);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value; return dbk_status_query(c, "fmi2GetStatus");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    (void)s; (void)value; return dbk_status_query(c, "fmi2GetRealStatus");
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value; return dbk_status_query(c, "fmi2GetIntegerStatus");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)s; (void)value; return dbk_status_query(c, "fmi2GetBooleanStatus");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value; return dbk_status_query(c, "fmi2GetStringStatus");
}

/* ---------------------------------------------------------------- FMU state */

typedef struct { uint32_t magic, size; dbk_core core; } dbk_saved;

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (!state) FAIL("fmi2GetFMUstate: no place for the state");
    dbk_saved *s = (dbk_saved *)*state;
    if (!s) {
        s = (dbk_saved *)in->cb.allocateMemory(1, sizeof *s);
        if (!s) FAIL("fmi2GetFMUstate: out of memory");
    } else if (s->magic != DBK_STATE_MAGIC) {
        FAIL("fmi2GetFMUstate: the state given was not made by this FMU");
    }
    s->magic = DBK_STATE_MAGIC; s->size = (uint32_t)sizeof *s; s->core = in->core;
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    const dbk_saved *s = (const dbk_saved *)state;
    if (!s || s->magic != DBK_STATE_MAGIC || s->size != sizeof *s)
        FAIL("fmi2SetFMUstate: not a state of this FMU");
    in->core = s->core;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (state && *state) { in->cb.freeMemory(*state); *state = NULL; }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    const dbk_saved *s = (const dbk_saved *)state;
    if (!s || s->magic != DBK_STATE_MAGIC) FAIL("fmi2SerializedFMUstateSize: not a state of this FMU");
    *size = sizeof *s + sizeof DBK_GUID;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    const dbk_saved *s = (const dbk_saved *)state;
    if (!s || s->magic != DBK_STATE_MAGIC) FAIL("fmi2SerializeFMUstate: not a state of this FMU");
    if (size < sizeof *s + sizeof DBK_GUID) FAIL("fmi2SerializeFMUstate: %zu bytes is too small", size);
    memcpy(bytes, DBK_GUID, sizeof DBK_GUID);
    memcpy(bytes + sizeof DBK_GUID, s, sizeof *s);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    dbk_saved tmp;
    if (!bytes || size != sizeof tmp + sizeof DBK_GUID || memcmp(bytes, DBK_GUID, sizeof DBK_GUID) != 0)
        FAIL("fmi2DeSerializeFMUstate: these %zu bytes are not a state of this FMU build", size);
    memcpy(&tmp, bytes + sizeof DBK_GUID, sizeof tmp);
    if (tmp.magic != DBK_STATE_MAGIC || tmp.size != sizeof tmp)
        FAIL("fmi2DeSerializeFMUstate: not a state of this FMU");
    dbk_saved *s = (dbk_saved *)in->cb.allocateMemory(1, sizeof *s);
    if (!s) FAIL("fmi2DeSerializeFMUstate: out of memory");
    *s = tmp;
    *state = s;
    return fmi2OK;
}
