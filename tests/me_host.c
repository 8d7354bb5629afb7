/* A minimal FMI 2.0 Model Exchange host, for tests/test_native_me.py: loads an FMU's shared
 * library (dlopen), integrates its states with classical RK4 at a fixed step, and handles state
 * events where an event indicator changes sign over a step (no location: the event is taken at
 * the step's end), with the event iteration of the standard. Before running it checks that the
 * FMU refuses event indicators before initialization, NaN states and a wrong nx.
 *
 *   me_host LIB.so GUID VR_PRESSURE PRESSURE VR_SPEED SPEED STOP STEP
 *
 * prints "refused 3 events N iterations M" and the states at STOP. C99 + POSIX dlopen. */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env; (void)name; (void)category;
    if (status >= fmi2Warning) fprintf(stderr, "[%d] %s\n", (int)status, message);
}

#define LOAD(type, fn) type fn = (type)dlsym(lib, #fn); if (!fn) { fprintf(stderr, "no %s\n", #fn); return 2; }
#define CHECK(call) do { if ((call) > fmi2Warning) { fprintf(stderr, "failed: %s\n", #call); return 3; } } while (0)
#define NX 14
#define NZ 2

int main(int argc, char **argv) {
    if (argc != 9) { fprintf(stderr, "usage: me_host LIB GUID VR_P P VR_W W STOP STEP\n"); return 2; }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    LOAD(fmi2InstantiateTYPE *, fmi2Instantiate)
    LOAD(fmi2FreeInstanceTYPE *, fmi2FreeInstance)
    LOAD(fmi2SetupExperimentTYPE *, fmi2SetupExperiment)
    LOAD(fmi2EnterInitializationModeTYPE *, fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationModeTYPE *, fmi2ExitInitializationMode)
    LOAD(fmi2TerminateTYPE *, fmi2Terminate)
    LOAD(fmi2SetRealTYPE *, fmi2SetReal)
    LOAD(fmi2NewDiscreteStatesTYPE *, fmi2NewDiscreteStates)
    LOAD(fmi2EnterEventModeTYPE *, fmi2EnterEventMode)
    LOAD(fmi2EnterContinuousTimeModeTYPE *, fmi2EnterContinuousTimeMode)
    LOAD(fmi2CompletedIntegratorStepTYPE *, fmi2CompletedIntegratorStep)
    LOAD(fmi2SetTimeTYPE *, fmi2SetTime)
    LOAD(fmi2SetContinuousStatesTYPE *, fmi2SetContinuousStates)
    LOAD(fmi2GetContinuousStatesTYPE *, fmi2GetContinuousStates)
    LOAD(fmi2GetDerivativesTYPE *, fmi2GetDerivatives)
    LOAD(fmi2GetEventIndicatorsTYPE *, fmi2GetEventIndicators)

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("me_host", fmi2ModelExchange, argv[2], "", &cb, fmi2False, fmi2False);
    if (!c) { fprintf(stderr, "fmi2Instantiate failed\n"); return 3; }
    const fmi2ValueReference vr[2] = {(fmi2ValueReference)atoi(argv[3]), (fmi2ValueReference)atoi(argv[5])};
    const fmi2Real start[2] = {atof(argv[4]), atof(argv[6])};
    const double stop = atof(argv[7]), h = atof(argv[8]);
    double x[NX], k[4][NX], xs[NX], z[NZ], z_old[NZ];
    int refused = 0;
    /* refusals a host may meet: each must be fmi2Error, never a crash */
    refused += fmi2GetEventIndicators(c, z, NZ) == fmi2Error;  /* before initialization */
    CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    CHECK(fmi2SetReal(c, vr, 2, start));
    CHECK(fmi2EnterInitializationMode(c));
    CHECK(fmi2ExitInitializationMode(c));
    fmi2EventInfo info;
    long events = 0, iterations = 0;
    do { CHECK(fmi2NewDiscreteStates(c, &info)); iterations++; } while (info.newDiscreteStatesNeeded);
    CHECK(fmi2EnterContinuousTimeMode(c));
    CHECK(fmi2GetContinuousStates(c, x, NX));
    memcpy(xs, x, sizeof x);
    xs[0] = NAN;
    refused += fmi2SetContinuousStates(c, xs, NX) == fmi2Error;
    refused += fmi2SetContinuousStates(c, x, NX - 1) == fmi2Error;
    CHECK(fmi2GetEventIndicators(c, z_old, NZ));
    long n = (long)floor(stop / h + 0.5);
    for (long step = 0; step < n; step++) {
        double t = step * h;
        static const double a[4] = {0.0, 0.5, 0.5, 1.0};
        for (int s = 0; s < 4; s++) {
            for (int i = 0; i < NX; i++) xs[i] = x[i] + (s ? a[s] * h * k[s - 1][i] : 0.0);
            CHECK(fmi2SetTime(c, t + a[s] * h));
            CHECK(fmi2SetContinuousStates(c, xs, NX));
            CHECK(fmi2GetDerivatives(c, k[s], NX));
        }
        for (int i = 0; i < NX; i++) x[i] += h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
        CHECK(fmi2SetTime(c, t + h));
        CHECK(fmi2SetContinuousStates(c, x, NX));
        fmi2Boolean enter = fmi2False, terminate = fmi2False;
        CHECK(fmi2CompletedIntegratorStep(c, fmi2True, &enter, &terminate));
        CHECK(fmi2GetEventIndicators(c, z, NZ));
        int crossed = enter;
        for (int i = 0; i < NZ; i++) crossed |= (z_old[i] > 0.0) != (z[i] > 0.0);
        if (crossed) {
            events++;
            CHECK(fmi2EnterEventMode(c));
            int changed = 0;
            do {
                CHECK(fmi2NewDiscreteStates(c, &info));
                iterations++;
                changed |= info.valuesOfContinuousStatesChanged;
            } while (info.newDiscreteStatesNeeded);
            CHECK(fmi2EnterContinuousTimeMode(c));
            if (changed) CHECK(fmi2GetContinuousStates(c, x, NX));
            CHECK(fmi2GetEventIndicators(c, z, NZ));
        }
        memcpy(z_old, z, sizeof z);
    }
    CHECK(fmi2Terminate(c));
    fmi2FreeInstance(c);
    dlclose(lib);
    printf("refused %d events %ld iterations %ld\n", refused, events, iterations);
    for (int i = 0; i < NX; i++) printf("%.17g\n", x[i]);
    return 0;
}
