/* FMI 3.0 Co-Simulation API of the native twin (DiscBrake7DOF-fmi3.fmu), over the same
 * instance (dbk_instance.c) and model as the FMI 2.0 build: one translation unit, compile
 * fmi3_cs.c with sources/ on the include path (C99, libm; sources/buildDescription.xml).
 *
 * Variables: those of the FMI 2.0 build with the same value references (Real -> Float64,
 * Integer -> Int32, Boolean -> Boolean), plus the independent variable time at value
 * reference DBK_N_VARS. No event mode, no early return, no intermediate update, no clocks:
 * what the modelDescription does not offer is refused with fmi3Error and the reason.
 */
#include <stdlib.h>
#include "fmi3Functions.h"
#include "dbk_instance.c"

#define DBK_VR_TIME DBK_N_VARS /* the independent variable of the FMI 3.0 build */

typedef struct {
    dbk_instance base;  /* first: a dbk_instance * is an fmi3_instance * */
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} fmi3_instance;

static void fmi3_emit(nat_host *in, int status, const char *category, const char *msg) {
    const fmi3_instance *f = (const fmi3_instance *)in;
    if (f->log) f->log(f->env, (fmi3Status)status, category, msg);
}

static fmi3Status dbk3_unsupported(fmi3Instance instance, const char *what) {
    dbk_instance *in = (dbk_instance *)instance;
    if (!in) return fmi3Error;
    FAIL("%s is not supported by this FMU (no such variables or capability in its modelDescription)", what);
}

/* value references of one call: the time variable is read apart; the others must be of `type` */
static fmi3Status dbk3_split_time(dbk_instance *in, const fmi3ValueReference vr[], size_t n, size_t nValues,
                                  const char *what, int *has_time) {
    if (nValues != n) FAIL("%s: %zu values for %zu value references (all scalars here)", what, nValues, n);
    if (n > 0 && !vr) FAIL("%s: no value references", what);
    *has_time = 0;
    for (size_t i = 0; i < n; i++)
        if (vr[i] == DBK_VR_TIME) *has_time = 1;
    return fmi3OK;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    (void)nCategories; (void)categories;
    dbk_instance *in = (dbk_instance *)instance;
    if (!in) return fmi3Error;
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
    fmi3_instance probe;
    memset(&probe, 0, sizeof probe);
    probe.env = instanceEnvironment;
    probe.log = logMessage;
    probe.base.host.emit = fmi3_emit;
    snprintf(probe.base.host.name, sizeof probe.base.host.name, "%s", instanceName ? instanceName : "?");
    dbk_instance *in = &probe.base;
    if (!instantiationToken || strcmp(instantiationToken, DBK_GUID) != 0) {
        dbk_log(in, DBK_ERROR, "logStatusError", "instantiationToken %s does not match this FMU's %s",
                instantiationToken ? instantiationToken : "(null)", DBK_GUID);
        return NULL;
    }
    if (eventModeUsed) {
        dbk_log(in, DBK_ERROR, "logStatusError", "this FMU has no event mode (hasEventMode is false)");
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        dbk_log(in, DBK_ERROR, "logStatusError", "this FMU provides no intermediate updates");
        return NULL;
    }
    fmi3_instance *f = (fmi3_instance *)calloc(1, sizeof(fmi3_instance));
    if (!f) return NULL;
    *f = probe;
    f->base.host.logging = loggingOn ? 1 : 0;
    dbk_load_starts(&f->base.core);
    return f;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                               "this FMU supports Co-Simulation only");
    return NULL;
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
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                               "this FMU supports Co-Simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    dbk_instance *in = (dbk_instance *)instance;
    if (!in) return fmi3Error;
    if (!isfinite(startTime)) FAIL("start time must be finite, got %s", dbk_repr(startTime).s);
    if (dbk_enter_init(in, "fmi3EnterInitializationMode") != DBK_OK) return fmi3Error;
    in->core.t_start = startTime;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    dbk_instance *in = (dbk_instance *)instance;
    if (!in) return fmi3Error;
    return (fmi3Status)dbk_exit_init(in, "fmi3ExitInitializationMode");
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    dbk_instance *in = (dbk_instance *)instance;
    if (!in) return fmi3Error;
    if (in->core.phase != ST_STEP) FAIL("fmi3EnterStepMode called in %s", dbk_phase_name[in->core.phase]);
    return fmi3OK;  /* step mode follows initialization directly (no event mode) */
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    dbk_instance *in = (dbk_instance *)instance;
    if (!in) return fmi3Error;
    return (fmi3Status)dbk_terminate(in, "fmi3Terminate");
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    dbk_instance *in = (dbk_instance *)instance;
    if (!in) return fmi3Error;
    dbk_load_starts(&in->core);
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          fmi3Float64 values[], size_t nValues) {
    dbk_instance *in = (dbk_instance *)instance;
    if (!in) return fmi3Error;
    int has_time;
    if (dbk3_split_time(in, vr, n, nValues, "fmi3GetFloat64", &has_time) != fmi3OK) return fmi3Error;
    if (n > 0 && !values) FAIL("fmi3GetFloat64: no values array for %zu value references", n);
    if (!has_time) {
        if (dbk_get(in, vr, n, values, 'R', "fmi3GetFloat64") != DBK_OK) return fmi3Error;
    } else {
        for (size_t i = 0; i < n; i++)  /* one by one: the time is no variable of the store */
            if (vr[i] != DBK_VR_TIME && dbk_get(in, &vr[i], 1, values, 'R', "fmi3GetFloat64") != DBK_OK) return fmi3Error;
    }
    for (size_t i = 0; i < n; i++)
        values[i] = vr[i] == DBK_VR_TIME ? (in->core.started ? in->core.model.t : in->core.t_start)
                                         : in->core.reals[vr[i]];
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                        fmi3Int32 values[], size_t nValues) {
    dbk_instance *in = (dbk_instance *)instance;
    if (!in) return fmi3Error;
    if (nValues != n) FAIL("fmi3GetInt32: %zu values for %zu value references", nValues, n);
    if (dbk_get(in, vr, n, values, 'I', "fmi3GetInt32") != DBK_OK) return fmi3Error;
    for (size_t i = 0; i < n; i++) values[i] = (fmi3Int32)in->core.ints[vr[i]];
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          fmi3Boolean values[], size_t nValues) {
    dbk_instance *in = (dbk_instance *)instance;
    if (!in) return fmi3Error;
    if (nValues != n) FAIL("fmi3GetBoolean: %zu values for %zu value references", nValues, n);
    if (dbk_get(in, vr, n, values, 'B', "fmi3GetBoolean") != DBK_OK) return fmi3Error;
    for (size_t i = 0; i < n; i++) values[i] = in->core.ints[vr[i]] ? fmi3True : fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          const fmi3Float64 values[], size_t nValues) {
    dbk_instance *in = (dbk_instance *)instance;
    if (!in) return fmi3Error;
    if (nValues != n) FAIL("fmi3SetFloat64: %zu values for %zu value references", nValues, n);
    if (n > 0 && !vr) FAIL("fmi3SetFloat64: no value references");
    for (size_t i = 0; i < n; i++)
        if (vr[i] == DBK_VR_TIME) FAIL("time is the independent variable: it cannot be set");
    return (fmi3Status)dbk_set_reals(in, vr, n, values, "fmi3SetFloat64");
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                        const fmi3Int32 values[], size_t nValues) {
    (void)values; (void)nValues;
    dbk_instance *in = (dbk_instance *)instance;
    if (!in) return fmi3Error;
    if (dbk_check_vrs(in, vr, n, values, 'I', "fmi3SetInt32") != DBK_OK) return fmi3Error;
    if (n > 0) FAIL("%s is an output", dbk_vars[vr[0]].name);
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          const fmi3Boolean values[], size_t nValues) {
    dbk_instance *in = (dbk_instance *)instance;
    if (!in) return fmi3Error;
    if (nValues != n) FAIL("fmi3SetBoolean: %zu values for %zu value references", nValues, n);
    if (dbk_check_set(in, vr, n, values, 'B', "fmi3SetBoolean") != DBK_OK) return fmi3Error;
    for (size_t i = 0; i < n; i++) in->core.ints[vr[i]] = values[i] ? 1 : 0;
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    (void)noSetFMUStatePriorToCurrentPoint;
    dbk_instance *in = (dbk_instance *)instance;
    if (!in) return fmi3Error;
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    int status = dbk_step(in, currentCommunicationPoint, communicationStepSize, "fmi3DoStep");
    if (lastSuccessfulTime)  /* the FMU's time: reached by a step, kept by a refused or failed one */
        *lastSuccessfulTime = in->core.started ? in->core.model.t : currentCommunicationPoint;
    return (fmi3Status)status;
}

/* ---------------------------------------------------------------- FMU state */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *state) {
    dbk_instance *in = (dbk_instance *)instance;
    if (!in) return fmi3Error;
    if (!state) FAIL("fmi3GetFMUState: no place for the state");
    dbk_saved *s = (dbk_saved *)*state;
    if (!s) {
        s = (dbk_saved *)calloc(1, sizeof *s);
        if (!s) FAIL("fmi3GetFMUState: out of memory");
    } else if (!dbk_is_saved(s)) {
        FAIL("fmi3GetFMUState: the state given was not made by this FMU");
    }
    s->magic = DBK_STATE_MAGIC; s->size = (uint32_t)sizeof *s; s->core = in->core;
    *state = s;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState state) {
    dbk_instance *in = (dbk_instance *)instance;
    if (!in) return fmi3Error;
    if (!dbk_is_saved(state)) FAIL("fmi3SetFMUState: not a state of this FMU");
    in->core = ((const dbk_saved *)state)->core;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *state) {
    (void)instance;
    if (state && *state) { free(*state); *state = NULL; }
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState state, size_t *size) {
    dbk_instance *in = (dbk_instance *)instance;
    if (!in) return fmi3Error;
    if (!dbk_is_saved(state)) FAIL("fmi3SerializedFMUStateSize: not a state of this FMU");
    if (!size) FAIL("fmi3SerializedFMUStateSize: no place for the size");
    *size = DBK_SERIALIZED_SIZE;
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState state, fmi3Byte bytes[], size_t size) {
    dbk_instance *in = (dbk_instance *)instance;
    if (!in) return fmi3Error;
    if (!dbk_is_saved(state)) FAIL("fmi3SerializeFMUState: not a state of this FMU");
    if (!bytes || size < DBK_SERIALIZED_SIZE) FAIL("fmi3SerializeFMUState: %zu bytes is too small", size);
    dbk_serialize((const dbk_saved *)state, (unsigned char *)bytes);
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte bytes[], size_t size,
                                   fmi3FMUState *state) {
    dbk_instance *in = (dbk_instance *)instance;
    if (!in) return fmi3Error;
    if (!state) FAIL("fmi3DeserializeFMUState: no place for the state");
    dbk_saved tmp;
    if (dbk_deserialize(in, (const unsigned char *)bytes, size, &tmp, "fmi3DeserializeFMUState") != DBK_OK)
        return fmi3Error;
    dbk_saved *s = (dbk_saved *)calloc(1, sizeof *s);
    if (!s) FAIL("fmi3DeserializeFMUState: out of memory");
    *s = tmp;
    *state = s;
    return fmi3OK;
}

/* ---------------------------------------------------------------- what this FMU does not offer */

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    return dbk3_unsupported(instance, "fmi3EnterEventMode");
}

fmi3Status fmi3GetFloat32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Float32 values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)values; (void)nValues;
    return dbk3_unsupported(instance, "fmi3GetFloat32");
}

fmi3Status fmi3GetInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Int8 values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)values; (void)nValues;
    return dbk3_unsupported(instance, "fmi3GetInt8");
}

fmi3Status fmi3GetUInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt8 values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)values; (void)nValues;
    return dbk3_unsupported(instance, "fmi3GetUInt8");
}

fmi3Status fmi3GetInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Int16 values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)values; (void)nValues;
    return dbk3_unsupported(instance, "fmi3GetInt16");
}

fmi3Status fmi3GetUInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt16 values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)values; (void)nValues;
    return dbk3_unsupported(instance, "fmi3GetUInt16");
}

fmi3Status fmi3GetUInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt32 values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)values; (void)nValues;
    return dbk3_unsupported(instance, "fmi3GetUInt32");
}

fmi3Status fmi3GetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Int64 values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)values; (void)nValues;
    return dbk3_unsupported(instance, "fmi3GetInt64");
}

fmi3Status fmi3GetUInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt64 values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)values; (void)nValues;
    return dbk3_unsupported(instance, "fmi3GetUInt64");
}

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3String values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)values; (void)nValues;
    return dbk3_unsupported(instance, "fmi3GetString");
}

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)valueSizes; (void)values; (void)nValues;
    return dbk3_unsupported(instance, "fmi3GetBinary");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Clock values[]) {
    (void)valueReferences; (void)nValueReferences; (void)values;
    return dbk3_unsupported(instance, "fmi3GetClock");
}

fmi3Status fmi3SetFloat32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Float32 values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)values; (void)nValues;
    return dbk3_unsupported(instance, "fmi3SetFloat32");
}

fmi3Status fmi3SetInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Int8 values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)values; (void)nValues;
    return dbk3_unsupported(instance, "fmi3SetInt8");
}

fmi3Status fmi3SetUInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt8 values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)values; (void)nValues;
    return dbk3_unsupported(instance, "fmi3SetUInt8");
}

fmi3Status fmi3SetInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Int16 values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)values; (void)nValues;
    return dbk3_unsupported(instance, "fmi3SetInt16");
}

fmi3Status fmi3SetUInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt16 values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)values; (void)nValues;
    return dbk3_unsupported(instance, "fmi3SetUInt16");
}

fmi3Status fmi3SetUInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt32 values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)values; (void)nValues;
    return dbk3_unsupported(instance, "fmi3SetUInt32");
}

fmi3Status fmi3SetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Int64 values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)values; (void)nValues;
    return dbk3_unsupported(instance, "fmi3SetInt64");
}

fmi3Status fmi3SetUInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt64 values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)values; (void)nValues;
    return dbk3_unsupported(instance, "fmi3SetUInt64");
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3String values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)values; (void)nValues;
    return dbk3_unsupported(instance, "fmi3SetString");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)valueSizes; (void)values; (void)nValues;
    return dbk3_unsupported(instance, "fmi3SetBinary");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Clock values[]) {
    (void)valueReferences; (void)nValueReferences; (void)values;
    return dbk3_unsupported(instance, "fmi3SetClock");
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference, size_t* nDependencies) {
    (void)valueReference; (void)nDependencies;
    return dbk3_unsupported(instance, "fmi3GetNumberOfVariableDependencies");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent, size_t elementIndicesOfDependent[], fmi3ValueReference independents[], size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[], size_t nDependencies) {
    (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents; (void)dependencyKinds; (void)nDependencies;
    return dbk3_unsupported(instance, "fmi3GetVariableDependencies");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity; (void)nSensitivity;
    return dbk3_unsupported(instance, "fmi3GetDirectionalDerivative");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity; (void)nSensitivity;
    return dbk3_unsupported(instance, "fmi3GetAdjointDerivative");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return dbk3_unsupported(instance, "fmi3EnterConfigurationMode");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return dbk3_unsupported(instance, "fmi3ExitConfigurationMode");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences; (void)nValueReferences; (void)intervals; (void)qualifiers;
    return dbk3_unsupported(instance, "fmi3GetIntervalDecimal");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions; (void)qualifiers;
    return dbk3_unsupported(instance, "fmi3GetIntervalFraction");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Float64 shifts[]) {
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return dbk3_unsupported(instance, "fmi3GetShiftDecimal");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return dbk3_unsupported(instance, "fmi3GetShiftFraction");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Float64 intervals[]) {
    (void)valueReferences; (void)nValueReferences; (void)intervals;
    return dbk3_unsupported(instance, "fmi3SetIntervalDecimal");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return dbk3_unsupported(instance, "fmi3SetIntervalFraction");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Float64 shifts[]) {
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return dbk3_unsupported(instance, "fmi3SetShiftDecimal");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return dbk3_unsupported(instance, "fmi3SetShiftFraction");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    return dbk3_unsupported(instance, "fmi3EvaluateDiscreteStates");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean* discreteStatesNeedUpdate, fmi3Boolean* terminateSimulation, fmi3Boolean* nominalsOfContinuousStatesChanged, fmi3Boolean* valuesOfContinuousStatesChanged, fmi3Boolean* nextEventTimeDefined, fmi3Float64* nextEventTime) {
    (void)discreteStatesNeedUpdate; (void)terminateSimulation; (void)nominalsOfContinuousStatesChanged; (void)valuesOfContinuousStatesChanged; (void)nextEventTimeDefined; (void)nextEventTime;
    return dbk3_unsupported(instance, "fmi3UpdateDiscreteStates");
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    return dbk3_unsupported(instance, "fmi3EnterContinuousTimeMode");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean* enterEventMode, fmi3Boolean* terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return dbk3_unsupported(instance, "fmi3CompletedIntegratorStep");
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    return dbk3_unsupported(instance, "fmi3SetTime");
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[], size_t nContinuousStates) {
    (void)continuousStates; (void)nContinuousStates;
    return dbk3_unsupported(instance, "fmi3SetContinuousStates");
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[], size_t nContinuousStates) {
    (void)derivatives; (void)nContinuousStates;
    return dbk3_unsupported(instance, "fmi3GetContinuousStateDerivatives");
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    (void)eventIndicators; (void)nEventIndicators;
    return dbk3_unsupported(instance, "fmi3GetEventIndicators");
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates) {
    (void)continuousStates; (void)nContinuousStates;
    return dbk3_unsupported(instance, "fmi3GetContinuousStates");
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t nContinuousStates) {
    (void)nominals; (void)nContinuousStates;
    return dbk3_unsupported(instance, "fmi3GetNominalsOfContinuousStates");
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t* nEventIndicators) {
    (void)nEventIndicators;
    return dbk3_unsupported(instance, "fmi3GetNumberOfEventIndicators");
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t* nContinuousStates) {
    (void)nContinuousStates;
    return dbk3_unsupported(instance, "fmi3GetNumberOfContinuousStates");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)orders; (void)values; (void)nValues;
    return dbk3_unsupported(instance, "fmi3GetOutputDerivatives");
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference, fmi3Float64 activationTime) {
    (void)clockReference; (void)activationTime;
    return dbk3_unsupported(instance, "fmi3ActivateModelPartition");
}
