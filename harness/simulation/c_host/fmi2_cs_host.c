/* Independent FMI 2.0 Co-Simulation host (C, no FMI library): loads an FMU's extracted
 * shared library, sets Real start values of inputs/parameters before initialization,
 * steps with a fixed communication step and prints the requested Real outputs as CSV
 * (time first, %.17g) on stdout. Exit 0 on success, 1 when any FMI call returns worse
 * than fmi2Warning (the call and status are printed on stderr), 2 on bad usage.
 *
 * usage: fmi2_cs_host [--time] [--cycles N] LIB.so RESOURCE_URI GUID STOP_TIME STEP N_SET VR VALUE ... VR_OUT...
 *
 * --time: print no rows; print "us_per_step X" (wall time of the stepping loop, the outputs
 *         still read every step) on stdout.
 * --cycles N: N refuse/reset cycles on one instance: set the start values (a refused set is
 *         counted, not fatal), initialize (a refused fmi2ExitInitializationMode is counted,
 *         then fmi2Reset and the next cycle), step to STOP_TIME, fmi2Reset; print
 *         "cycles N refused K" on stdout (for memory checkers: valgrind, ASan).
 *
 * For a pythonfmu FMU, preload the shared libpython (LD_PRELOAD) and set PYTHONHOME to
 * that Python's prefix (see docs/hosting.md). The host never dlcloses the FMU.
 *
 * The same source builds for Windows (x86_64-w64-mingw32-gcc; LIB.dll loaded with
 * LoadLibrary): importers.compile_c_host(..., windows=True), run under wine by
 * harness.simulation.wine. Numbers are read with strtod, not atof: msvcrt's atof reads "nan"
 * and "inf" as 0, mingw-w64's strtod (like glibc's) reads them.
 */
#ifndef _WIN32
#define _POSIX_C_SOURCE 199309L
#endif
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"
#ifdef _WIN32  /* one source for both: LoadLibrary/GetProcAddress, QueryPerformanceCounter */
#include <windows.h>
typedef HMODULE lib_handle;
static lib_handle lib_open(const char *path) { return LoadLibraryA(path); }
/* via void (*)(void): FARPROC to the FMI function types without a cast warning */
#define lib_symbol(lib, name) ((void (*)(void))GetProcAddress(lib, name))
static void lib_error(const char *path) {
    fprintf(stderr, "LoadLibrary %s: error %lu\n", path, (unsigned long)GetLastError());
}
#else
#include <dlfcn.h>
#include <time.h>
typedef void *lib_handle;
static lib_handle lib_open(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
#define lib_symbol(lib, name) dlsym(lib, name)
static void lib_error(const char *path) { (void)path; fprintf(stderr, "dlopen: %s\n", dlerror()); }
#endif

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env; (void)category;
    fprintf(stderr, "[%s status %d] %s\n", name, (int)status, message);
}

#define LOAD(T, name) T name = (T)lib_symbol(lib, #name); \
    if (!name) { fprintf(stderr, "missing symbol %s\n", #name); return 1; }
#define CHECK(call) do { fmi2Status s_ = (call); if (s_ > fmi2Warning) { \
    fprintf(stderr, "%s failed with status %d\n", #call, (int)s_); return 1; } } while (0)

static double now(void) {
#ifdef _WIN32
    LARGE_INTEGER count, freq;
    QueryPerformanceCounter(&count);
    QueryPerformanceFrequency(&freq);
    return (double)count.QuadPart / (double)freq.QuadPart;
#else
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
#endif
}

int main(int argc, char **argv) {
    int timing = 0;
    long cycles = 0;
    while (argc > 1 && strncmp(argv[1], "--", 2) == 0) {  /* options, then the positional arguments */
        if (strcmp(argv[1], "--time") == 0) { timing = 1; argv++; argc--; }
        else if (strcmp(argv[1], "--cycles") == 0 && argc > 2) { cycles = atol(argv[2]); argv += 2; argc -= 2; }
        else { fprintf(stderr, "unknown option %s\n", argv[1]); return 2; }
    }
    if (argc < 7) { fprintf(stderr, "usage: %s LIB URI GUID STOP STEP N_SET [VR VALUE]... VR_OUT...\n", argv[0]); return 2; }
    int n_set = atoi(argv[6]);
    int first_out = 7 + 2 * n_set;
    if (n_set < 0 || argc <= first_out) { fprintf(stderr, "bad argument count\n"); return 2; }
    lib_handle lib = lib_open(argv[1]);
    if (!lib) { lib_error(argv[1]); return 1; }
    LOAD(fmi2InstantiateTYPE *, fmi2Instantiate)
    LOAD(fmi2SetupExperimentTYPE *, fmi2SetupExperiment)
    LOAD(fmi2EnterInitializationModeTYPE *, fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationModeTYPE *, fmi2ExitInitializationMode)
    LOAD(fmi2SetRealTYPE *, fmi2SetReal)
    LOAD(fmi2GetRealTYPE *, fmi2GetReal)
    LOAD(fmi2DoStepTYPE *, fmi2DoStep)
    LOAD(fmi2TerminateTYPE *, fmi2Terminate)
    LOAD(fmi2FreeInstanceTYPE *, fmi2FreeInstance)
    LOAD(fmi2ResetTYPE *, fmi2Reset)

    double stop = strtod(argv[4], NULL), h = strtod(argv[5], NULL);
    int n_out = argc - first_out;
    fmi2ValueReference *vr_out = malloc(sizeof(fmi2ValueReference) * n_out);
    fmi2Real *out = malloc(sizeof(fmi2Real) * n_out);
    for (int i = 0; i < n_out; i++) vr_out[i] = (fmi2ValueReference)strtoul(argv[first_out + i], NULL, 10);

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("c_host", fmi2CoSimulation, argv[3], argv[2], &cb, fmi2False, fmi2True);  /* loggingOn: pythonfmu logs nothing otherwise */
    if (!c) { fprintf(stderr, "fmi2Instantiate failed\n"); return 1; }
    long n = (long)(stop / h + 0.5);
    if (cycles > 0) {  /* refuse/reset cycles: refusals are counted, never fatal */
        long refused = 0;
        for (long cyc = 0; cyc < cycles; cyc++) {
            CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, stop));
            for (int i = 0; i < n_set; i++) {
                fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[7 + 2 * i], NULL, 10);
                fmi2Real v = strtod(argv[8 + 2 * i], NULL);
                if (fmi2SetReal(c, &vr, 1, &v) > fmi2Warning) refused++;
            }
            CHECK(fmi2EnterInitializationMode(c));
            if (fmi2ExitInitializationMode(c) > fmi2Warning) { refused++; CHECK(fmi2Reset(c)); continue; }
            for (long k = 0; k < n; k++) {
                if (fmi2DoStep(c, k * h, h, fmi2True) > fmi2Warning) { refused++; break; }
                if (fmi2GetReal(c, vr_out, n_out, out) > fmi2Warning) { refused++; break; }
            }
            CHECK(fmi2Reset(c));
        }
        printf("cycles %ld refused %ld\n", cycles, refused);
        fmi2FreeInstance(c);
        free(vr_out); free(out);
        return 0;
    }
    CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, stop));
    for (int i = 0; i < n_set; i++) {   /* start values, before initialization */
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[7 + 2 * i], NULL, 10);
        fmi2Real v = strtod(argv[8 + 2 * i], NULL);
        CHECK(fmi2SetReal(c, &vr, 1, &v));
    }
    CHECK(fmi2EnterInitializationMode(c));
    CHECK(fmi2ExitInitializationMode(c));
    if (timing) {  /* the stepping loop alone, the outputs read every step */
        CHECK(fmi2GetReal(c, vr_out, n_out, out));
        double t0 = now();
        for (long k = 0; k < n; k++) {
            CHECK(fmi2DoStep(c, k * h, h, fmi2True));
            CHECK(fmi2GetReal(c, vr_out, n_out, out));
        }
        double t1 = now();
        printf("us_per_step %.6g\n", n > 0 ? 1e6 * (t1 - t0) / n : 0.0);
        CHECK(fmi2Terminate(c));
        fmi2FreeInstance(c);
        free(vr_out); free(out);
        return 0;
    }
    for (long k = 0; k <= n; k++) {
        if (k > 0) CHECK(fmi2DoStep(c, (k - 1) * h, h, fmi2True));
        CHECK(fmi2GetReal(c, vr_out, n_out, out));
        printf("%.17g", k * h);
        for (int i = 0; i < n_out; i++) printf(",%.17g", out[i]);
        printf("\n");
    }
    CHECK(fmi2Terminate(c));
    fmi2FreeInstance(c);
    free(vr_out); free(out);
    return 0;
}
