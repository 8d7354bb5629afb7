/* A minimal FMI 2.0 Co-Simulation host for the tests: loads an extracted FMU's shared
 * library, sets the two inputs, initializes, steps with a fixed communication step and
 * prints the requested Real outputs as CSV (time first) on stdout. Exit 0 on success,
 * 1 on any FMI status worse than warning (the status and call are printed on stderr).
 *
 * usage: host LIB.so RESOURCE_URI GUID STOP_TIME STEP VR_PRESSURE PRESSURE VR_SPEED SPEED VR_OUT...
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env; (void)category;
    fprintf(stderr, "[%s status %d] %s\n", name, (int)status, message);
}

#define LOAD(T, name) T name = (T)dlsym(lib, #name); \
    if (!name) { fprintf(stderr, "missing symbol %s\n", #name); return 1; }
#define CHECK(call) do { fmi2Status s_ = (call); if (s_ > fmi2Warning) { \
    fprintf(stderr, "%s failed with status %d\n", #call, (int)s_); return 1; } } while (0)

int main(int argc, char **argv) {
    if (argc < 11) { fprintf(stderr, "usage: %s LIB URI GUID STOP STEP VRP P VRW W VR...\n", argv[0]); return 2; }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 1; }
    LOAD(fmi2InstantiateTYPE *, fmi2Instantiate)
    LOAD(fmi2SetupExperimentTYPE *, fmi2SetupExperiment)
    LOAD(fmi2EnterInitializationModeTYPE *, fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationModeTYPE *, fmi2ExitInitializationMode)
    LOAD(fmi2SetRealTYPE *, fmi2SetReal)
    LOAD(fmi2GetRealTYPE *, fmi2GetReal)
    LOAD(fmi2DoStepTYPE *, fmi2DoStep)
    LOAD(fmi2TerminateTYPE *, fmi2Terminate)
    LOAD(fmi2FreeInstanceTYPE *, fmi2FreeInstance)

    double stop = atof(argv[4]), h = atof(argv[5]);
    fmi2ValueReference vr_in[2] = {(fmi2ValueReference)atoi(argv[6]), (fmi2ValueReference)atoi(argv[8])};
    fmi2Real in[2] = {atof(argv[7]), atof(argv[9])};
    int n_out = argc - 10;
    fmi2ValueReference *vr_out = malloc(sizeof(fmi2ValueReference) * n_out);
    fmi2Real *out = malloc(sizeof(fmi2Real) * n_out);
    for (int i = 0; i < n_out; i++) vr_out[i] = (fmi2ValueReference)atoi(argv[10 + i]);

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("c_host", fmi2CoSimulation, argv[3], argv[2], &cb, fmi2False, fmi2True);
    if (!c) { fprintf(stderr, "fmi2Instantiate failed\n"); return 1; }
    CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, stop));
    CHECK(fmi2EnterInitializationMode(c));
    CHECK(fmi2SetReal(c, vr_in, 2, in));
    CHECK(fmi2ExitInitializationMode(c));
    long n = (long)(stop / h + 0.5);
    for (long k = 0; k <= n; k++) {
        double t = k * h;
        if (k > 0) CHECK(fmi2DoStep(c, (k - 1) * h, h, fmi2True));
        CHECK(fmi2GetReal(c, vr_out, n_out, out));
        printf("%.17g", t);
        for (int i = 0; i < n_out; i++) printf(",%.17g", out[i]);
        printf("\n");
    }
    CHECK(fmi2Terminate(c));
    fmi2FreeInstance(c);
    free(vr_out); free(out);
    return 0;
}
