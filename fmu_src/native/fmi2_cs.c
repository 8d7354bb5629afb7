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
#include "fmi2Functions.h"
#include "dbk_instance.c"

typedef struct {
    dbk_instance base;  /* first: a dbk_instance * is an fmi2_instance * */
    fmi2CallbackFunctions cb;
} fmi2_instance;

static void fmi2_emit(nat_host *in, int status, const char *category, const char *msg) {
    const fmi2_instance *f = (const fmi2_instance *)in;
    if (f->cb.logger) f->cb.logger(f->cb.componentEnvironment, in->name, (fmi2Status)status, category, msg);
}

#define CB(in) (((fmi2_instance *)(in))->cb)

/* ---------------------------------------------------------------- FMI functions */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)fmuResourceLocation; (void)visible;
    if (!functions || !functions->allocateMemory || !functions->freeMemory) return NULL;
    fmi2_instance probe;
    memset(&probe, 0, sizeof probe);
    probe.cb = *functions;
    probe.base.host.emit = fmi2_emit;
    snprintf(probe.base.host.name, sizeof probe.base.host.name, "%s", instanceName ? instanceName : "?");
    dbk_instance *in = &probe.base;
    if (fmuType != fmi2CoSimulation) {
        dbk_log(in, DBK_ERROR, "logStatusError", "this FMU supports Co-Simulation only");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, DBK_GUID) != 0) {
        dbk_log(in, DBK_ERROR, "logStatusError", "GUID %s does not match this FMU's %s",
                fmuGUID ? fmuGUID : "(null)", DBK_GUID);
        return NULL;
    }
    fmi2_instance *f = (fmi2_instance *)functions->allocateMemory(1, sizeof(fmi2_instance));
    if (!f) return NULL;
    *f = probe;
    f->base.host.logging = loggingOn ? 1 : 0;
    dbk_load_starts(&f->base.core);
    return f;
}

void fmi2FreeInstance(fmi2Component c) {
    dbk_instance *in = (dbk_instance *)c;
    if (in) CB(in).freeMemory(in);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String cats[]) {
    (void)n; (void)cats;
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    in->host.logging = loggingOn ? 1 : 0;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,
                               fmi2Real startTime, fmi2Boolean stopDefined, fmi2Real stopTime) {
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stopTime;
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (nat_setup_experiment(&in->host, in->core.phase, startTime, "fmi2SetupExperiment") != DBK_OK)
        return fmi2Error;
    in->core.t_start = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    return dbk_enter_init(in, "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    return dbk_exit_init(in, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    return dbk_terminate(in, "fmi2Terminate");
}

fmi2Status fmi2Reset(fmi2Component c) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    dbk_load_starts(&in->core);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (dbk_get(in, vr, n, value, 'R', "fmi2GetReal") != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < n; i++) value[i] = in->core.reals[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (dbk_get(in, vr, n, value, 'I', "fmi2GetInteger") != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < n; i++) value[i] = in->core.ints[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (dbk_get(in, vr, n, value, 'B', "fmi2GetBoolean") != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < n; i++) value[i] = in->core.ints[vr[i]] ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
    (void)value;
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    return nat_no_such_type(&in->host, vr, n, "String", "fmi2GetString");
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    return dbk_set_reals(in, vr, n, value, "fmi2SetReal");
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]) {
    (void)value;
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (dbk_check_vrs(in, vr, n, value, 'I', "fmi2SetInteger") != fmi2OK) return fmi2Error;
    if (n > 0) FAIL("%s %s", dbk_vars[vr[0]].name, "is an output");
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (dbk_check_set(in, vr, n, value, 'B', "fmi2SetBoolean") != DBK_OK) return fmi2Error;
    for (size_t i = 0; i < n; i++) in->core.ints[vr[i]] = value[i] ? 1 : 0;
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) {
    (void)value;
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    return nat_no_such_type(&in->host, vr, n, "String", "fmi2SetString");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real step,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    return dbk_step(in, currentCommunicationPoint, step, "fmi2DoStep");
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



fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (!state) FAIL("fmi2GetFMUstate: no place for the state");
    dbk_saved *s = (dbk_saved *)*state;
    if (!s) {
        s = (dbk_saved *)CB(in).allocateMemory(1, sizeof *s);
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
    if (state && *state) { CB(in).freeMemory(*state); *state = NULL; }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (!dbk_is_saved(state)) FAIL("fmi2SerializedFMUstateSize: not a state of this FMU");
    if (!size) FAIL("fmi2SerializedFMUstateSize: no place for the size");
    *size = DBK_SERIALIZED_SIZE;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (!dbk_is_saved(state)) FAIL("fmi2SerializeFMUstate: not a state of this FMU");
    if (!bytes || size < DBK_SERIALIZED_SIZE) FAIL("fmi2SerializeFMUstate: %zu bytes is too small", size);
    dbk_serialize((const dbk_saved *)state, (unsigned char *)bytes);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    dbk_instance *in = (dbk_instance *)c;
    if (!in) return fmi2Error;
    if (!state) FAIL("fmi2DeSerializeFMUstate: no place for the state");
    dbk_saved tmp;
    if (dbk_deserialize(in, (const unsigned char *)bytes, size, &tmp, "fmi2DeSerializeFMUstate") != DBK_OK)
        return fmi2Error;
    dbk_saved *s = (dbk_saved *)CB(in).allocateMemory(1, sizeof *s);
    if (!s) FAIL("fmi2DeSerializeFMUstate: out of memory");
    *s = tmp;
    *state = s;
    return fmi2OK;
}
