/* The FMI 3.0 Co-Simulation API of every native model, written once (the brake twin's
 * fmi3_cs.c and the quarter vehicle's vehicle/fmi3_cs.c include it after their model), over
 * the same per-model interface as nat_fmi2.c (see there): NAT_INSTANCE, NAT_SAVED, NAT_GUID
 * (the instantiationToken), NAT_STATE_MAGIC, NAT_SERIALIZED_SIZE and the nat_model_* calls,
 * plus two that only FMI 3.0 needs:
 *   NAT_N_VARS             the number of the model's variables: the independent variable time
 *                          has value reference NAT_N_VARS (after them)
 *   nat_model_time(in)     the FMU's time [s] (the start time until the model starts)
 * Memory comes from calloc/free (FMI 3.0 has no host allocator).
 *
 * Variables: the model's, Real -> Float64, Integer -> Int32, Boolean -> Boolean, plus time.
 * No event mode, no early return, no intermediate update, no clocks, no Model Exchange or
 * Scheduled Execution: what the modelDescription does not offer is refused with fmi3Error and
 * the reason. Every call checks its instance, phase and arrays as nat_fmi2.c does: a refused
 * call logs why and changes nothing. */
#include "fmi3Functions.h"

#ifndef NAT_MODEL_EXCHANGE
#define NAT_MODEL_EXCHANGE 0 /* 1: the model also provides Model Exchange (the ME section below) */
#endif

typedef struct {
    NAT_INSTANCE base;  /* first: a nat_host * and a NAT_INSTANCE * are an nat_fmi3_instance * */
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} nat_fmi3_instance;

#define NAT_VR_TIME ((fmi3ValueReference)NAT_N_VARS) /* the independent variable */
#if NAT_MODEL_EXCHANGE /* the event indicators' variables (<EventIndicator>) after time */
#define NAT_VR_INDICATOR0 ((fmi3ValueReference)NAT_N_VARS + 1)
#define NAT3_IS_INDICATOR(vr) ((vr) >= NAT_VR_INDICATOR0 && (vr) < NAT_VR_INDICATOR0 + NAT_NZ)
#else
#define NAT3_IS_INDICATOR(vr) 0
#endif
#define NAT3_IS_EXTRA(vr) ((vr) == NAT_VR_TIME || NAT3_IS_INDICATOR(vr)) /* no variable of the store */

static void nat_fmi3_emit(nat_host *h, int status, const char *category, const char *msg) {
    const nat_fmi3_instance *f = (const nat_fmi3_instance *)h;
    if (f->log) f->log(f->env, (fmi3Status)status, category, msg);
}

#if NAT_MODEL_EXCHANGE
#include "nat_me.c" /* the ME state machine and checks, shared with nat_fmi2.c */
#endif

#define NAT3_IN(c) NAT_INSTANCE *in = (NAT_INSTANCE *)(c); if (!in) return fmi3Error
#define NAT3_FAIL(...) NAT_FAIL(&in->host, __VA_ARGS__)

static fmi3Status nat3_unsupported(fmi3Instance instance, const char *what) {
    NAT3_IN(instance);
    NAT3_FAIL("%s is not supported by this FMU (no such variables or capability in its modelDescription)", what);
}

/* the counts of a get or set (every variable a scalar), and whether vr holds the time (or an
 * event indicator) */
static int nat3_counts(NAT_INSTANCE *in, const fmi3ValueReference vr[], size_t n, size_t nValues,
                       const char *what, int *has_time) {
    if (nValues != n) NAT3_FAIL("%s: %zu values for %zu value references (all scalars here)", what, nValues, n);
    if (n > 0 && !vr) NAT3_FAIL("%s: no value references", what);
    *has_time = 0;
    for (size_t i = 0; i < n; i++)
        if (NAT3_IS_EXTRA(vr[i])) *has_time = 1;
    return NAT_OK;
}

/* ---------------------------------------------------------------- instances */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    (void)nCategories; (void)categories;
    NAT3_IN(instance);
    in->host.logging = loggingOn ? 1 : 0;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath; (void)visible; (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    nat_fmi3_instance probe;
    memset(&probe, 0, sizeof probe);
    probe.env = instanceEnvironment;
    probe.log = logMessage;
    probe.base.host.emit = nat_fmi3_emit;
    snprintf(probe.base.host.name, sizeof probe.base.host.name, "%s", instanceName ? instanceName : "?");
    nat_host *h = &probe.base.host;
    if (!instantiationToken || strcmp(instantiationToken, NAT_GUID) != 0) {
        nat_log(h, NAT_ERROR, "logStatusError", "instantiationToken %s does not match this FMU's %s",
                instantiationToken ? instantiationToken : "(null)", NAT_GUID);
        return NULL;
    }
    if (eventModeUsed) {
        nat_log(h, NAT_ERROR, "logStatusError", "this FMU has no event mode (hasEventMode is false)");
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        nat_log(h, NAT_ERROR, "logStatusError", "this FMU provides no intermediate updates");
        return NULL;
    }
    nat_fmi3_instance *f = (nat_fmi3_instance *)calloc(1, sizeof *f);
    if (!f) {
        nat_log(h, NAT_ERROR, "logStatusError", "fmi3Instantiate: out of memory (%zu bytes)", sizeof *f);
        return NULL;
    }
    *f = probe;
    f->base.host.logging = loggingOn ? 1 : 0;
    nat_model_load_starts(&f->base.core);
    return f;
}

static void nat3_co_simulation_only(fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage) {
    if (logMessage)
        logMessage(env, fmi3Error, "logStatusError", NAT_MODEL_EXCHANGE
                   ? "this FMU supports Co-Simulation and Model Exchange only"
                   : "this FMU supports Co-Simulation only");
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
#if NAT_MODEL_EXCHANGE
    nat_fmi3_instance *f = (nat_fmi3_instance *)fmi3InstantiateCoSimulation(
        instanceName, instantiationToken, resourcePath, visible, loggingOn, fmi3False, fmi3False, NULL, 0,
        instanceEnvironment, logMessage, NULL);
    if (f) f->base.host.model_exchange = 1;
    return f;
#else
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    nat3_co_simulation_only(instanceEnvironment, logMessage);
    return NULL;
#endif
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    nat3_co_simulation_only(instanceEnvironment, logMessage);
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

/* ---------------------------------------------------------------- phases */

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    NAT3_IN(instance);
    if (!isfinite(startTime)) NAT3_FAIL("start time must be finite, got %s", nat_repr(startTime).s);
    if (nat_model_enter_init(in, "fmi3EnterInitializationMode") != NAT_OK) return fmi3Error;
    in->core.t_start = startTime;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    NAT3_IN(instance);
    fmi3Status status = (fmi3Status)nat_model_exit_init(in, "fmi3ExitInitializationMode");
#if NAT_MODEL_EXCHANGE
    if (status <= fmi3Warning && in->host.model_exchange) {  /* initialization mode -> event mode */
        in->core.me_mode = NAT_ME_EVENT;
        nat_model_me_enter_event(in);
    }
#endif
    return status;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    NAT3_IN(instance);
    if (in->host.model_exchange)
        NAT3_FAIL("fmi3EnterStepMode: this instance was instantiated for Model Exchange (no step mode)");
    if (in->core.phase != NAT_STEP) NAT3_FAIL("fmi3EnterStepMode called in %s", nat_phase_name[in->core.phase]);
    return fmi3OK;  /* step mode follows initialization directly (no event mode) */
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    NAT3_IN(instance);
    return (fmi3Status)nat_model_terminate(in, "fmi3Terminate");
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    NAT3_IN(instance);
    nat_model_load_starts(&in->core);
    return fmi3OK;
}

/* ---------------------------------------------------------------- values */

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          fmi3Float64 values[], size_t nValues) {
    NAT3_IN(instance);
    int has_time;
    if (nat3_counts(in, vr, n, nValues, "fmi3GetFloat64", &has_time) != NAT_OK) return fmi3Error;
    if (n > 0 && !values) NAT3_FAIL("fmi3GetFloat64: no values array for %zu value references", n);
    if (!has_time) {
        if (nat_model_get(in, vr, n, values, 'R', "fmi3GetFloat64") != NAT_OK) return fmi3Error;
    } else {
        for (size_t i = 0; i < n; i++)  /* one by one: time and indicators are no variables of the store */
            if (!NAT3_IS_EXTRA(vr[i]) && nat_model_get(in, &vr[i], 1, values, 'R', "fmi3GetFloat64") != NAT_OK)
                return fmi3Error;
    }
#if NAT_MODEL_EXCHANGE
    double g[NAT_NZ + 1];
    for (size_t i = 0; i < n; i++)
        if (NAT3_IS_INDICATOR(vr[i])) {
            const char *what = "fmi3GetFloat64 of an event indicator";
            if (in->host.model_exchange) {  /* where fmi3GetEventIndicators may be called */
                if (nat_me_get_checked(in, g, NAT_NZ, NAT_NZ, NAT_ME_AFTER_START, nat_model_me_indicators, what,
                                       "event indicators") != NAT_OK)
                    return fmi3Error;
            } else {  /* CS: the guards of the stepper's lining modes, read like any variable */
                if (nat_model_get(in, vr, 0, values, 'R', what) != NAT_OK) return fmi3Error; /* up to date */
                if (nat_model_me_indicators(in, g, what) != NAT_OK) return fmi3Error;
                if (!nat_all_finite(g, NAT_NZ)) NAT3_FAIL("%s: not finite at this state", what);
            }
            break;
        }
    for (size_t i = 0; i < n; i++)
        values[i] = vr[i] == NAT_VR_TIME ? nat_model_time(in)
                    : NAT3_IS_INDICATOR(vr[i]) ? g[vr[i] - NAT_VR_INDICATOR0] : in->core.reals[vr[i]];
#else
    for (size_t i = 0; i < n; i++)
        values[i] = vr[i] == NAT_VR_TIME ? nat_model_time(in) : in->core.reals[vr[i]];
#endif
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                        fmi3Int32 values[], size_t nValues) {
    NAT3_IN(instance);
    if (nValues != n) NAT3_FAIL("fmi3GetInt32: %zu values for %zu value references", nValues, n);
    if (nat_model_get(in, vr, n, values, 'I', "fmi3GetInt32") != NAT_OK) return fmi3Error;
    for (size_t i = 0; i < n; i++) values[i] = (fmi3Int32)in->core.ints[vr[i]];
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          fmi3Boolean values[], size_t nValues) {
    NAT3_IN(instance);
    if (nValues != n) NAT3_FAIL("fmi3GetBoolean: %zu values for %zu value references", nValues, n);
    if (nat_model_get(in, vr, n, values, 'B', "fmi3GetBoolean") != NAT_OK) return fmi3Error;
    for (size_t i = 0; i < n; i++) values[i] = in->core.ints[vr[i]] ? fmi3True : fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          const fmi3Float64 values[], size_t nValues) {
    NAT3_IN(instance);
    int has_time;
    if (nat3_counts(in, vr, n, nValues, "fmi3SetFloat64", &has_time) != NAT_OK) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == NAT_VR_TIME) NAT3_FAIL("time is the independent variable: it cannot be set");
        if (NAT3_IS_INDICATOR(vr[i])) NAT3_FAIL("fmi3SetFloat64: an event indicator cannot be set");
    }
    return (fmi3Status)nat_model_set_reals(in, vr, n, values, "fmi3SetFloat64");
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                        const fmi3Int32 values[], size_t nValues) {
    NAT3_IN(instance);
    if (nValues != n) NAT3_FAIL("fmi3SetInt32: %zu values for %zu value references", nValues, n);
    if (nat_model_check_set(in, vr, n, values, 'I', "fmi3SetInt32") != NAT_OK) return fmi3Error;
    for (size_t i = 0; i < n; i++) in->core.ints[vr[i]] = values[i];
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          const fmi3Boolean values[], size_t nValues) {
    NAT3_IN(instance);
    if (nValues != n) NAT3_FAIL("fmi3SetBoolean: %zu values for %zu value references", nValues, n);
    if (n > 0 && values) {  /* read as bytes: a host's byte other than 0 or 1 is no C bool */
        const unsigned char *raw = (const unsigned char *)values;
        for (size_t i = 0; i < n; i++)
            if (raw[i] > 1) NAT3_FAIL("fmi3SetBoolean: value %u (value %zu) is not a Boolean: 0 or 1",
                                     (unsigned)raw[i], i);
    }
    if (nat_model_check_set(in, vr, n, values, 'B', "fmi3SetBoolean") != NAT_OK) return fmi3Error;
    for (size_t i = 0; i < n; i++) in->core.ints[vr[i]] = ((const unsigned char *)values)[i] ? 1 : 0;
    return fmi3OK;
}

/* ---------------------------------------------------------------- stepping */

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    (void)noSetFMUStatePriorToCurrentPoint;
    NAT3_IN(instance);
    if (in->host.model_exchange)
        NAT3_FAIL("fmi3DoStep: this instance was instantiated for Model Exchange (the host integrates it)");
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    int status = nat_model_step(in, currentCommunicationPoint, communicationStepSize, "fmi3DoStep");
    if (lastSuccessfulTime)  /* the FMU's time: reached by a step, kept by a refused or failed one */
        *lastSuccessfulTime = nat_model_time(in);
    return (fmi3Status)status;
}

/* ---------------------------------------------------------------- FMU state */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *state) {
    NAT3_IN(instance);
    if (!state) NAT3_FAIL("fmi3GetFMUState: no place for the state");
    NAT_SAVED *s = (NAT_SAVED *)*state;
    if (!s) {
        s = (NAT_SAVED *)calloc(1, sizeof *s);
        if (!s) NAT3_FAIL("fmi3GetFMUState: out of memory");
    } else if (!nat_model_is_saved(s)) {
        NAT3_FAIL("fmi3GetFMUState: the state given was not made by this FMU");
    }
    nat_stamp_state(s, NAT_STATE_MAGIC, sizeof *s, NAT_GUID);
    s->core = in->core;
    *state = s;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState state) {
    NAT3_IN(instance);
    if (!nat_model_is_saved(state)) NAT3_FAIL("fmi3SetFMUState: not a state of this FMU");
    NAT_SAVED tmp = *(const NAT_SAVED *)state;  /* the host's memory: checked as bytes from a file are */
    if (nat_model_validate(in, &tmp, "fmi3SetFMUState") != NAT_OK) return fmi3Error;
    in->core = tmp.core;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *state) {
    NAT3_IN(instance);
    if (state && *state) {
        if (!nat_model_is_saved(*state)) NAT3_FAIL("fmi3FreeFMUState: not a state of this FMU (not freed)");
        ((nat_state_header *)*state)->magic = 0;  /* a dangling copy of it no longer looks like a state */
        free(*state);
        *state = NULL;
    }
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState state, size_t *size) {
    NAT3_IN(instance);
    if (!nat_model_is_saved(state)) NAT3_FAIL("fmi3SerializedFMUStateSize: not a state of this FMU");
    if (!size) NAT3_FAIL("fmi3SerializedFMUStateSize: no place for the size");
    *size = NAT_SERIALIZED_SIZE;
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState state, fmi3Byte bytes[], size_t size) {
    NAT3_IN(instance);
    if (!nat_model_is_saved(state)) NAT3_FAIL("fmi3SerializeFMUState: not a state of this FMU");
    if (!bytes || size < NAT_SERIALIZED_SIZE) NAT3_FAIL("fmi3SerializeFMUState: %zu bytes is too small", size);
    nat_model_serialize((const NAT_SAVED *)state, (unsigned char *)bytes);
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte bytes[], size_t size,
                                   fmi3FMUState *state) {
    NAT3_IN(instance);
    if (!state) NAT3_FAIL("fmi3DeserializeFMUState: no place for the state");
    NAT_SAVED tmp;
    if (nat_model_deserialize(in, (const unsigned char *)bytes, size, &tmp, "fmi3DeserializeFMUState") != NAT_OK)
        return fmi3Error;
    NAT_SAVED *s = (NAT_SAVED *)calloc(1, sizeof *s);
    if (!s) NAT3_FAIL("fmi3DeserializeFMUState: out of memory");
    *s = tmp;
    *state = s;
    return fmi3OK;
}

/* ---------------------------------------------------------------- what no native model offers */

/* a get and a set of a variable type no native model has (every value a scalar array) */
#define NAT3_NO_TYPE(T)                                                                              \
    fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],          \
                          size_t nValueReferences, fmi3##T values[], size_t nValues) {               \
        (void)valueReferences; (void)nValueReferences; (void)values; (void)nValues;                  \
        return nat3_unsupported(instance, "fmi3Get" #T);                                             \
    }                                                                                                \
    fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],          \
                          size_t nValueReferences, const fmi3##T values[], size_t nValues) {         \
        (void)valueReferences; (void)nValueReferences; (void)values; (void)nValues;                  \
        return nat3_unsupported(instance, "fmi3Set" #T);                                             \
    }
NAT3_NO_TYPE(Float32)
NAT3_NO_TYPE(Int8)
NAT3_NO_TYPE(UInt8)
NAT3_NO_TYPE(Int16)
NAT3_NO_TYPE(UInt16)
NAT3_NO_TYPE(UInt32)
NAT3_NO_TYPE(Int64)
NAT3_NO_TYPE(UInt64)
NAT3_NO_TYPE(String)

/* a call of a capability no native model has, with no argument but the instance */
#define NAT3_NO_CALL(name) \
    fmi3Status name(fmi3Instance instance) { return nat3_unsupported(instance, #name); }
NAT3_NO_CALL(fmi3EnterConfigurationMode)
NAT3_NO_CALL(fmi3ExitConfigurationMode)
NAT3_NO_CALL(fmi3EvaluateDiscreteStates)
#if !NAT_MODEL_EXCHANGE
NAT3_NO_CALL(fmi3EnterEventMode)
NAT3_NO_CALL(fmi3EnterContinuousTimeMode)
#endif

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)valueSizes; (void)values; (void)nValues;
    return nat3_unsupported(instance, "fmi3GetBinary");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)valueSizes; (void)values; (void)nValues;
    return nat3_unsupported(instance, "fmi3SetBinary");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[]) {
    (void)valueReferences; (void)nValueReferences; (void)values;
    return nat3_unsupported(instance, "fmi3GetClock");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[]) {
    (void)valueReferences; (void)nValueReferences; (void)values;
    return nat3_unsupported(instance, "fmi3SetClock");
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference; (void)nDependencies;
    return nat3_unsupported(instance, "fmi3GetNumberOfVariableDependencies");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds; (void)nDependencies;
    return nat3_unsupported(instance, "fmi3GetVariableDependencies");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    return nat3_unsupported(instance, "fmi3GetDirectionalDerivative");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    return nat3_unsupported(instance, "fmi3GetAdjointDerivative");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences; (void)nValueReferences; (void)intervals; (void)qualifiers;
    return nat3_unsupported(instance, "fmi3GetIntervalDecimal");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions; (void)qualifiers;
    return nat3_unsupported(instance, "fmi3GetIntervalFraction");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[]) {
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return nat3_unsupported(instance, "fmi3GetShiftDecimal");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return nat3_unsupported(instance, "fmi3GetShiftFraction");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[]) {
    (void)valueReferences; (void)nValueReferences; (void)intervals;
    return nat3_unsupported(instance, "fmi3SetIntervalDecimal");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return nat3_unsupported(instance, "fmi3SetIntervalFraction");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[]) {
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return nat3_unsupported(instance, "fmi3SetShiftDecimal");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return nat3_unsupported(instance, "fmi3SetShiftFraction");
}

#if !NAT_MODEL_EXCHANGE
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate; (void)terminateSimulation; (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged; (void)nextEventTimeDefined; (void)nextEventTime;
    return nat3_unsupported(instance, "fmi3UpdateDiscreteStates");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return nat3_unsupported(instance, "fmi3CompletedIntegratorStep");
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    return nat3_unsupported(instance, "fmi3SetTime");
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates; (void)nContinuousStates;
    return nat3_unsupported(instance, "fmi3SetContinuousStates");
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    (void)derivatives; (void)nContinuousStates;
    return nat3_unsupported(instance, "fmi3GetContinuousStateDerivatives");
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    (void)eventIndicators; (void)nEventIndicators;
    return nat3_unsupported(instance, "fmi3GetEventIndicators");
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates) {
    (void)continuousStates; (void)nContinuousStates;
    return nat3_unsupported(instance, "fmi3GetContinuousStates");
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    (void)nominals; (void)nContinuousStates;
    return nat3_unsupported(instance, "fmi3GetNominalsOfContinuousStates");
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    (void)nEventIndicators;
    return nat3_unsupported(instance, "fmi3GetNumberOfEventIndicators");
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    (void)nContinuousStates;
    return nat3_unsupported(instance, "fmi3GetNumberOfContinuousStates");
}

#endif

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)orders; (void)values; (void)nValues;
    return nat3_unsupported(instance, "fmi3GetOutputDerivatives");
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference; (void)activationTime;
    return nat3_unsupported(instance, "fmi3ActivateModelPartition");
}

#if NAT_MODEL_EXCHANGE
/* ---------------------------------------------------------------- Model Exchange
 *
 * The FMI 3.0 ME API over the same per-model interface as nat_fmi2.c's (see there) and the same
 * state machine (nat_me.c): after initialization an ME instance is in event mode, then
 * continuous-time mode after fmi3EnterContinuousTimeMode, and back by fmi3EnterEventMode. */

#define NAT3_ME_IN(c, allowed, what) \
    NAT3_IN(c); if (nat_me_check(in, (allowed), (what)) != NAT_OK) return fmi3Error

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    NAT3_ME_IN(instance, NAT_ME_BIT(NAT_ME_IN_CONTINUOUS), "fmi3EnterEventMode");
    in->core.me_mode = NAT_ME_EVENT;
    nat_model_me_enter_event(in);
    return fmi3OK;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    NAT3_ME_IN(instance, NAT_ME_BIT(NAT_ME_IN_EVENT), "fmi3UpdateDiscreteStates");
    if (!discreteStatesNeedUpdate || !terminateSimulation || !nominalsOfContinuousStatesChanged
        || !valuesOfContinuousStatesChanged || !nextEventTimeDefined || !nextEventTime)
        NAT3_FAIL("fmi3UpdateDiscreteStates: a NULL pointer for one of its six results");
    int needed = 0, values_changed = 0;
    if (nat_model_me_update(in, &needed, &values_changed, "fmi3UpdateDiscreteStates") != NAT_OK) return fmi3Error;
    *discreteStatesNeedUpdate = needed ? fmi3True : fmi3False;
    *terminateSimulation = fmi3False;
    *nominalsOfContinuousStatesChanged = fmi3False;
    *valuesOfContinuousStatesChanged = values_changed ? fmi3True : fmi3False;
    *nextEventTimeDefined = fmi3False;  /* every event of the model is a state event */
    *nextEventTime = 0.0;
    return fmi3OK;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    NAT3_ME_IN(instance, NAT_ME_BIT(NAT_ME_IN_EVENT), "fmi3EnterContinuousTimeMode");
    in->core.me_mode = NAT_ME_CONTINUOUS;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    NAT3_ME_IN(instance, NAT_ME_BIT(NAT_ME_IN_CONTINUOUS), "fmi3CompletedIntegratorStep");
    if (!enterEventMode || !terminateSimulation)
        NAT3_FAIL("fmi3CompletedIntegratorStep: no place for enterEventMode or terminateSimulation");
    *enterEventMode = fmi3False;  /* every event of the model is a state event (its indicators) */
    *terminateSimulation = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    NAT3_ME_IN(instance, NAT_ME_BIT(NAT_ME_IN_EVENT) | NAT_ME_BIT(NAT_ME_IN_CONTINUOUS), "fmi3SetTime");
    return (fmi3Status)nat_model_me_set_time(in, time, "fmi3SetTime");
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    NAT3_IN(instance);
    return (fmi3Status)nat_me_set_states_checked(in, continuousStates, nContinuousStates, "fmi3SetContinuousStates");
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    NAT3_IN(instance);
    return (fmi3Status)nat_me_get_checked(in, derivatives, nContinuousStates, NAT_NX, NAT_ME_AFTER_START,
                                          nat_model_me_derivatives, "fmi3GetContinuousStateDerivatives",
                                          "derivatives");
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    NAT3_IN(instance);
    return (fmi3Status)nat_me_get_checked(in, eventIndicators, nEventIndicators, NAT_NZ, NAT_ME_AFTER_START,
                                          nat_model_me_indicators, "fmi3GetEventIndicators", "event indicators");
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates) {
    NAT3_IN(instance);
    return (fmi3Status)nat_me_get_checked(in, continuousStates, nContinuousStates, NAT_NX, NAT_ME_AFTER_START,
                                          nat_model_me_get_states, "fmi3GetContinuousStates", "states");
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    NAT3_IN(instance);
    return (fmi3Status)nat_me_get_checked(in, nominals, nContinuousStates, NAT_NX,
                                          NAT_ME_BIT(NAT_ME_INSTANTIATED) | NAT_ME_AFTER_START,
                                          nat_model_me_nominals, "fmi3GetNominalsOfContinuousStates", "nominals");
}

/* the sizes: allowed in every place of an ME instance */
static fmi3Status nat3_me_count(fmi3Instance instance, size_t *out, size_t value, const char *what) {
    NAT3_IN(instance);
    if (!in->host.model_exchange)
        NAT3_FAIL("%s: this instance was instantiated for Co-Simulation, not Model Exchange", what);
    if (!out) NAT3_FAIL("%s: no place for the number", what);
    *out = value;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    return nat3_me_count(instance, nEventIndicators, NAT_NZ, "fmi3GetNumberOfEventIndicators");
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    return nat3_me_count(instance, nContinuousStates, NAT_NX, "fmi3GetNumberOfContinuousStates");
}
#endif
