/* The FMI 2.0 Co-Simulation API of every native model, written once (the brake twin's
 * fmi2_cs.c and the quarter vehicle's vehicle/fmi2_cs.c include it after their model; the FMI
 * 3.0 API over the same interface is nat_fmi3.c), and the Model Exchange API for a model that
 * defines NAT_MODEL_EXCHANGE 1 (the brake twin: see the ME section at the end; the vehicle is
 * CS only).
 *
 * The model file defines, before including this file, its instance and the calls of its
 * per-model interface (see the end of dbk_instance.c and of vehicle/qv_instance.c):
 *   NAT_INSTANCE       its instance type: { nat_host host; <core> core; ... } with core.phase,
 *                      core.t_start, core.reals[], core.ints[] (the variable store)
 *   NAT_SAVED          its FMU state type: { nat_state_header head; <core> core; }
 *   NAT_GUID, NAT_STATE_MAGIC, NAT_SERIALIZED_SIZE, NAT_HOST_MEMORY (1: memory from the host's
 *                      allocateMemory/freeMemory, 0: calloc/free; set by fmi2_cs.c)
 *   NAT_VARS, NAT_N_VARS its variable table (nat_var[NAT_N_VARS], value reference = index)
 *   nat_model_time(in)                                     the FMU's time (FMI 3.0, tools)
 *   nat_model_infinite_ok(in, vr) (optional)               may output vr be +inf with OK (tools)
 *   nat_model_load_starts(core *)                          the start values, phase instantiated
 *   nat_model_get(in, vr, n, values, type, what)           checks, then brings the store up to date
 *   nat_model_set_reals(in, vr, n, values, what)           checks, then stores
 *   nat_model_check_set(in, vr, n, values, type, what)     the checks of an Integer/Boolean set
 *   nat_model_enter_init / exit_init / terminate (in, what)
 *   nat_model_step(in, t, h, what)                          one communication step
 *   nat_model_is_saved(state), nat_model_serialize(saved *, bytes),
 *   nat_model_deserialize(in, bytes, size, saved *, what)  (validating every field)
 *   nat_model_validate(in, saved *, what)                   every field of a state from outside
 *                      checked, its caches and outputs rebuilt (deserialize, fmi2SetFMUstate)
 * each returning the FMI status (0 OK ... 3 error) with its reason logged. */
#include "fmi2Functions.h"

typedef struct {
    NAT_INSTANCE base;  /* first: a nat_host * and a NAT_INSTANCE * are an nat_fmi2_instance * */
    fmi2CallbackFunctions cb;
} nat_fmi2_instance;

static void nat_fmi2_emit(nat_host *h, int status, const char *category, const char *msg) {
    const nat_fmi2_instance *f = (const nat_fmi2_instance *)h;
    if (f->cb.logger) f->cb.logger(f->cb.componentEnvironment, h->name, (fmi2Status)status, category, msg);
}

#if NAT_HOST_MEMORY
#define NAT_CALLOC(in, size) (((nat_fmi2_instance *)(in))->cb.allocateMemory(1, (size)))
#define NAT_FREE(in, p) (((nat_fmi2_instance *)(in))->cb.freeMemory(p))
#else
#define NAT_CALLOC(in, size) ((void)(in), calloc(1, (size)))
#define NAT_FREE(in, p) ((void)(in), free(p))
#endif

#define NAT_IN(c) NAT_INSTANCE *in = (NAT_INSTANCE *)(c); if (!in) return fmi2Error

#ifndef NAT_MODEL_EXCHANGE
#define NAT_MODEL_EXCHANGE 0 /* 1: the model also provides Model Exchange (the ME section below) */
#endif

/* ---------------------------------------------------------------- FMI functions */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)fmuResourceLocation; (void)visible;
    if (!functions) return NULL;  /* no logger to say why either */
    if (NAT_HOST_MEMORY && (!functions->allocateMemory || !functions->freeMemory)) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName ? instanceName : "?", fmi2Error,
                              "logStatusError", "fmi2Instantiate: the callback functions have no "
                              "allocateMemory or no freeMemory (FMI 2.0 requires both)");
        return NULL;
    }
    nat_fmi2_instance probe;
    memset(&probe, 0, sizeof probe);
    probe.cb = *functions;
    probe.base.host.emit = nat_fmi2_emit;
    snprintf(probe.base.host.name, sizeof probe.base.host.name, "%s", instanceName ? instanceName : "?");
    nat_host *h = &probe.base.host;
    if (fmuType != fmi2CoSimulation && !(NAT_MODEL_EXCHANGE && fmuType == fmi2ModelExchange)) {
        nat_log(h, NAT_ERROR, "logStatusError", NAT_MODEL_EXCHANGE
                ? "fmuType must be fmi2ModelExchange or fmi2CoSimulation" : "this FMU supports Co-Simulation only");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, NAT_GUID) != 0) {
        nat_log(h, NAT_ERROR, "logStatusError", "GUID %s does not match this FMU's %s",
                fmuGUID ? fmuGUID : "(null)", NAT_GUID);
        return NULL;
    }
    nat_fmi2_instance *f = (nat_fmi2_instance *)NAT_CALLOC(&probe, sizeof(nat_fmi2_instance));
    if (!f) {
        nat_log(h, NAT_ERROR, "logStatusError", "fmi2Instantiate: out of memory (%zu bytes)",
                sizeof(nat_fmi2_instance));
        return NULL;
    }
    *f = probe;
    f->base.host.logging = loggingOn ? 1 : 0;
    f->base.host.model_exchange = fmuType == fmi2ModelExchange;
    nat_model_load_starts(&f->base.core);
    return f;
}

void fmi2FreeInstance(fmi2Component c) {
    if (c) NAT_FREE(c, c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String cats[]) {
    (void)n; (void)cats;
    NAT_IN(c);
    in->host.logging = loggingOn ? 1 : 0;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,
                               fmi2Real startTime, fmi2Boolean stopDefined, fmi2Real stopTime) {
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stopTime;
    NAT_IN(c);
    if (nat_setup_experiment(&in->host, in->core.phase, startTime, "fmi2SetupExperiment") != NAT_OK)
        return fmi2Error;
    in->core.t_start = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    NAT_IN(c);
    return (fmi2Status)nat_model_enter_init(in, "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    NAT_IN(c);
    fmi2Status status = (fmi2Status)nat_model_exit_init(in, "fmi2ExitInitializationMode");
#if NAT_MODEL_EXCHANGE
    if (status <= fmi2Warning && in->host.model_exchange) {  /* initialization mode -> event mode */
        in->core.me_mode = NAT_ME_EVENT;
        nat_model_me_enter_event(in);
    }
#endif
    return status;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    NAT_IN(c);
    return (fmi2Status)nat_model_terminate(in, "fmi2Terminate");
}

fmi2Status fmi2Reset(fmi2Component c) {
    NAT_IN(c);
    nat_model_load_starts(&in->core);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    NAT_IN(c);
    if (nat_model_get(in, vr, n, value, 'R', "fmi2GetReal") != NAT_OK) return fmi2Error;
    for (size_t i = 0; i < n; i++) value[i] = in->core.reals[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) {
    NAT_IN(c);
    if (nat_model_get(in, vr, n, value, 'I', "fmi2GetInteger") != NAT_OK) return fmi2Error;
    for (size_t i = 0; i < n; i++) value[i] = in->core.ints[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    NAT_IN(c);
    if (nat_model_get(in, vr, n, value, 'B', "fmi2GetBoolean") != NAT_OK) return fmi2Error;
    for (size_t i = 0; i < n; i++) value[i] = in->core.ints[vr[i]] ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
    (void)value;
    NAT_IN(c);
    return (fmi2Status)nat_no_such_type(&in->host, vr, n, "String", "fmi2GetString");
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    NAT_IN(c);
    return (fmi2Status)nat_model_set_reals(in, vr, n, value, "fmi2SetReal");
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]) {
    NAT_IN(c);
    if (nat_model_check_set(in, vr, n, value, 'I', "fmi2SetInteger") != NAT_OK) return fmi2Error;
    for (size_t i = 0; i < n; i++) in->core.ints[vr[i]] = value[i];
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) {
    NAT_IN(c);
    if (nat_model_check_set(in, vr, n, value, 'B', "fmi2SetBoolean") != NAT_OK) return fmi2Error;
    for (size_t i = 0; i < n; i++) in->core.ints[vr[i]] = value[i] ? 1 : 0;
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) {
    (void)value;
    NAT_IN(c);
    return (fmi2Status)nat_no_such_type(&in->host, vr, n, "String", "fmi2SetString");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real step,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    NAT_IN(c);
    if (in->host.model_exchange)
        NAT_FAIL(&in->host, "fmi2DoStep: this instance was instantiated for Model Exchange (the host integrates it)");
    return (fmi2Status)nat_model_step(in, currentCommunicationPoint, step, "fmi2DoStep");
}

static fmi2Status nat_fmi2_refuse(fmi2Component c, const char *why) {
    NAT_IN(c);
    nat_log(&in->host, NAT_ERROR, "logStatusError", "%s", why);
    return fmi2Error;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return nat_fmi2_refuse(c, "fmi2CancelStep: steps are never asynchronous here");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    return nat_fmi2_refuse(c, "fmi2SetRealInputDerivatives is not supported (canInterpolateInputs is false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    return nat_fmi2_refuse(c, "fmi2GetRealOutputDerivatives is not supported (maxOutputDerivativeOrder is 0)");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real du[],
                                        fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    return nat_fmi2_refuse(c, "fmi2GetDirectionalDerivative is not supported");
}

static fmi2Status nat_fmi2_status_query(fmi2Component c, const char *what) {
    NAT_IN(c);
    nat_log(&in->host, NAT_DISCARD, "logStatusDiscard", "%s: no asynchronous steps", what);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value; return nat_fmi2_status_query(c, "fmi2GetStatus");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    (void)s; (void)value; return nat_fmi2_status_query(c, "fmi2GetRealStatus");
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value; return nat_fmi2_status_query(c, "fmi2GetIntegerStatus");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)s; (void)value; return nat_fmi2_status_query(c, "fmi2GetBooleanStatus");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value; return nat_fmi2_status_query(c, "fmi2GetStringStatus");
}

/* ---------------------------------------------------------------- FMU state */

#define NAT_REFUSE(...) do { nat_log(&in->host, NAT_ERROR, "logStatusError", __VA_ARGS__); return fmi2Error; } while (0)

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    NAT_IN(c);
    if (!state) NAT_REFUSE("fmi2GetFMUstate: no place for the state");
    NAT_SAVED *s = (NAT_SAVED *)*state;
    if (!s) {
        s = (NAT_SAVED *)NAT_CALLOC(in, sizeof *s);
        if (!s) NAT_REFUSE("fmi2GetFMUstate: out of memory");
    } else if (!nat_model_is_saved(s)) {  /* its header: this model, its size, this build */
        NAT_REFUSE("fmi2GetFMUstate: the state given was not made by this FMU");
    }
    nat_stamp_state(s, NAT_STATE_MAGIC, sizeof *s, NAT_GUID);
    s->core = in->core;
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    NAT_IN(c);
    if (!nat_model_is_saved(state)) NAT_REFUSE("fmi2SetFMUstate: not a state of this FMU");
    NAT_SAVED tmp = *(const NAT_SAVED *)state;  /* the host's memory: checked as bytes from a file are */
    if (nat_model_validate(in, &tmp, "fmi2SetFMUstate") != NAT_OK) return fmi2Error;
    in->core = tmp.core;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    NAT_IN(c);
    if (state && *state) {
        if (!nat_model_is_saved(*state)) NAT_REFUSE("fmi2FreeFMUstate: not a state of this FMU (not freed)");
        ((nat_state_header *)*state)->magic = 0;  /* a dangling copy of it no longer looks like a state */
        NAT_FREE(in, *state);
        *state = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    NAT_IN(c);
    if (!nat_model_is_saved(state)) NAT_REFUSE("fmi2SerializedFMUstateSize: not a state of this FMU");
    if (!size) NAT_REFUSE("fmi2SerializedFMUstateSize: no place for the size");
    *size = NAT_SERIALIZED_SIZE;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    NAT_IN(c);
    if (!nat_model_is_saved(state)) NAT_REFUSE("fmi2SerializeFMUstate: not a state of this FMU");
    if (!bytes || size < NAT_SERIALIZED_SIZE) NAT_REFUSE("fmi2SerializeFMUstate: %zu bytes is too small", size);
    nat_model_serialize((const NAT_SAVED *)state, (unsigned char *)bytes);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    NAT_IN(c);
    if (!state) NAT_REFUSE("fmi2DeSerializeFMUstate: no place for the state");
    NAT_SAVED tmp;
    if (nat_model_deserialize(in, (const unsigned char *)bytes, size, &tmp, "fmi2DeSerializeFMUstate") != NAT_OK)
        return fmi2Error;
    NAT_SAVED *s = (NAT_SAVED *)NAT_CALLOC(in, sizeof *s);
    if (!s) NAT_REFUSE("fmi2DeSerializeFMUstate: out of memory");
    *s = tmp;
    *state = s;
    return fmi2OK;
}

#if NAT_MODEL_EXCHANGE
/* ---------------------------------------------------------------- Model Exchange
 *
 * The FMI 2.0 ME state machine over the model's phases: after initialization (phase NAT_STEP)
 * an ME instance is in event mode or continuous-time mode (core.me_mode); every ME function is
 * refused, with the reason logged and nothing changed, in a phase the standard does not allow it
 * in, in a Co-Simulation instance, or with arrays of the wrong size or non-finite values. The
 * model defines, besides the CS interface (see the top of this file):
 *   NAT_NX, NAT_NZ                      number of continuous states and event indicators
 *   core.me_mode                        NAT_ME_EVENT or NAT_ME_CONTINUOUS (saved in FMU states)
 *   nat_model_me_set_time(in, t, what), nat_model_me_set_states(in, x, what) (x: NAT_NX finite),
 *   nat_model_me_get_states / derivatives / indicators / nominals(in, out, what),
 *   nat_model_me_update(in, int *needed, int *values_changed, what)   one event iteration
 *   nat_model_me_enter_event(in)                                       a new event mode */

#include "nat_me.c" /* the ME state machine and checks, shared with nat_fmi3.c */

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    NAT_IN(c);
    if (nat_me_check(in, NAT_ME_BIT(NAT_ME_IN_CONTINUOUS), "fmi2EnterEventMode") != NAT_OK) return fmi2Error;
    in->core.me_mode = NAT_ME_EVENT;
    nat_model_me_enter_event(in);
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    NAT_IN(c);
    if (nat_me_check(in, NAT_ME_BIT(NAT_ME_IN_EVENT), "fmi2NewDiscreteStates") != NAT_OK) return fmi2Error;
    if (!info) NAT_FAIL(&in->host, "fmi2NewDiscreteStates: no fmi2EventInfo to fill");
    int needed = 0, values_changed = 0;
    if (nat_model_me_update(in, &needed, &values_changed, "fmi2NewDiscreteStates") != NAT_OK) return fmi2Error;
    info->newDiscreteStatesNeeded = needed ? fmi2True : fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = values_changed ? fmi2True : fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    NAT_IN(c);
    if (nat_me_check(in, NAT_ME_BIT(NAT_ME_IN_EVENT), "fmi2EnterContinuousTimeMode") != NAT_OK) return fmi2Error;
    in->core.me_mode = NAT_ME_CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    NAT_IN(c);
    if (nat_me_check(in, NAT_ME_BIT(NAT_ME_IN_CONTINUOUS), "fmi2CompletedIntegratorStep") != NAT_OK)
        return fmi2Error;
    if (!enterEventMode || !terminateSimulation)
        NAT_FAIL(&in->host, "fmi2CompletedIntegratorStep: no place for enterEventMode or terminateSimulation");
    *enterEventMode = fmi2False;  /* every event of the model is a state event (its indicators) */
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    NAT_IN(c);
    if (nat_me_check(in, NAT_ME_BIT(NAT_ME_IN_EVENT) | NAT_ME_BIT(NAT_ME_IN_CONTINUOUS), "fmi2SetTime") != NAT_OK)
        return fmi2Error;
    return (fmi2Status)nat_model_me_set_time(in, time, "fmi2SetTime");
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    NAT_IN(c);
    return (fmi2Status)nat_me_set_states_checked(in, x, nx, "fmi2SetContinuousStates");
}

static fmi2Status nat_me_get(fmi2Component c, double *out, size_t n, size_t expected, unsigned allowed,
                             int (*get)(NAT_INSTANCE *, double *, const char *), const char *what, const char *name) {
    NAT_IN(c);
    return (fmi2Status)nat_me_get_checked(in, out, n, expected, allowed, get, what, name);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    return nat_me_get(c, derivatives, nx, NAT_NX, NAT_ME_AFTER_START, nat_model_me_derivatives,
                      "fmi2GetDerivatives", "derivatives");
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    return nat_me_get(c, eventIndicators, ni, NAT_NZ, NAT_ME_AFTER_START, nat_model_me_indicators,
                      "fmi2GetEventIndicators", "event indicators");
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    return nat_me_get(c, x, nx, NAT_NX, NAT_ME_AFTER_START, nat_model_me_get_states,
                      "fmi2GetContinuousStates", "states");
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    return nat_me_get(c, x_nominal, nx, NAT_NX, NAT_ME_BIT(NAT_ME_INSTANTIATED) | NAT_ME_AFTER_START,
                      nat_model_me_nominals, "fmi2GetNominalsOfContinuousStates", "nominals");
}
#endif
