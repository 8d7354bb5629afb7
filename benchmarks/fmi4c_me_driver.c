/* A thin Model Exchange driver over fmi4c (robbr48/fmi4c), for benchmarks/me_importers.py.
 *
 * fmi4c does the importing: it unzips the FMU, parses its modelDescription (FMI 2.0 or 3.0),
 * loads the shared library and gives the FMI calls (fmi2_... / fmi3_...); this file only
 * integrates. It is here because fmi4c's own test program (fmi4ctest --mode me) integrates with
 * forward Euler, never enters event mode (it finds indicator sign changes and ignores them) and
 * prints results with "%f" (six decimals: a 1e-5 m displacement is 0.000010), so it cannot run a
 * stick-slip brake (docs/hosting.md, "Model Exchange in OMSimulator and fmi4c").
 *
 * The integration: classical RK4 at a fixed step (at most H, shortened to land on every output
 * time), and state events located by bisection on the step length (from the step's start, to
 * 1e-12 s) where an event indicator changes sign ((z > 0) differs); at the located time the
 * driver completes the step, enters event mode, calls fmi2NewDiscreteStates /
 * fmi3UpdateDiscreteStates until no new discrete states are needed, re-reads the states if
 * valuesOfContinuousStatesChanged and goes back to continuous-time mode. An enterEventMode of
 * completedIntegratorStep is handled the same way (a step event).
 *
 *   fmi4c_me_driver FMU STOP OUTPUT_INTERVAL H NAME=VALUE... -- OUTPUT...
 *
 * NAME=VALUE: start values set before initialization (Real/Float64, or Boolean as 0/1).
 * stdout: CSV "time,OUTPUT..." at 0, OUTPUT_INTERVAL, ... STOP ("%.17g");
 * stderr, last line: "events N iterations M derivatives K".
 * Exit 0 done, 2 bad arguments or an FMU fmi4c cannot load, 3 an FMI call failed. C99. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi4c.h"

#define MAXX 64
#define MAXZ 16
#define MAXV 128

static int version;  /* 2 or 3 */
static fmi2InstanceHandle *inst2;
static fmi3InstanceHandle *inst3;
static size_t nx, nz;
static long n_derivatives;

static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                    fmi2String category, fmi2String message, ...) {
    (void)env; (void)name; (void)category;
    if (status >= fmi2Warning) fprintf(stderr, "[FMU %d] %s\n", (int)status, message);
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                    fmi3String message) {
    (void)env; (void)category;
    if (status >= fmi3Warning) fprintf(stderr, "[FMU %d] %s\n", (int)status, message);
}

static void check(int status, const char *what) {
    if (status > 1) {  /* fmi2Discard/fmi3Discard and worse */
        fprintf(stderr, "failed: %s (status %d)\n", what, status);
        exit(3);
    }
}

/* --- the FMI calls of both versions, through fmi4c --------------------------------------- */
static void set_time(double t) {
    check(version == 2 ? fmi2_setTime(inst2, t) : fmi3_setTime(inst3, t), "setTime");
}
static void set_states(const double *x) {
    check(version == 2 ? fmi2_setContinuousStates(inst2, x, nx) : fmi3_setContinuousStates(inst3, x, nx),
          "setContinuousStates");
}
static void get_states(double *x) {
    check(version == 2 ? fmi2_getContinuousStates(inst2, x, nx) : fmi3_getContinuousStates(inst3, x, nx),
          "getContinuousStates");
}
static void derivatives(double t, const double *x, double *dx) {
    set_time(t);
    set_states(x);
    check(version == 2 ? fmi2_getDerivatives(inst2, dx, nx)
                       : fmi3_getContinuousStateDerivatives(inst3, dx, nx), "getDerivatives");
    n_derivatives++;
}
static void indicators(double t, const double *x, double *z) {
    set_time(t);
    set_states(x);
    if (nz) check(version == 2 ? fmi2_getEventIndicators(inst2, z, nz) : fmi3_getEventIndicators(inst3, z, nz),
                  "getEventIndicators");
}
static int completed_step(void) {
    if (version == 2) {
        fmi2Boolean enter = fmi2False, term = fmi2False;
        check(fmi2_completedIntegratorStep(inst2, fmi2True, &enter, &term), "completedIntegratorStep");
        return enter;
    }
    fmi3Boolean enter = fmi3False, term = fmi3False;
    check(fmi3_completedIntegratorStep(inst3, fmi3True, &enter, &term), "completedIntegratorStep");
    return enter;
}
/* the event iteration; returns the number of update calls, sets *changed */
static long event_iteration(int *changed) {
    long n = 0;
    *changed = 0;
    if (version == 2) {
        fmi2EventInfo info;
        do {
            check(fmi2_newDiscreteStates(inst2, &info), "newDiscreteStates");
            n++;
            *changed |= info.valuesOfContinuousStatesChanged;
            if (n > 1000) { fprintf(stderr, "event iteration does not settle\n"); exit(3); }
        } while (info.newDiscreteStatesNeeded && !info.terminateSimulation);
        return n;
    }
    fmi3Boolean need = fmi3False, term = fmi3False, nominals = fmi3False, values = fmi3False, timed = fmi3False;
    fmi3Float64 next = 0.0;
    do {
        check(fmi3_updateDiscreteStates(inst3, &need, &term, &nominals, &values, &timed, &next),
              "updateDiscreteStates");
        n++;
        *changed |= values;
        if (n > 1000) { fprintf(stderr, "event iteration does not settle\n"); exit(3); }
    } while (need && !term);
    return n;
}
static void enter_event_mode(void) {
    check(version == 2 ? fmi2_enterEventMode(inst2) : fmi3_enterEventMode(inst3), "enterEventMode");
}
static void enter_continuous_time_mode(void) {
    check(version == 2 ? fmi2_enterContinuousTimeMode(inst2) : fmi3_enterContinuousTimeMode(inst3),
          "enterContinuousTimeMode");
}
static double get_real(unsigned int vr) {
    double v = NAN;
    if (version == 2) {
        fmi2ValueReference r = vr;
        check(fmi2_getReal(inst2, &r, 1, &v), "getReal");
    } else {
        fmi3ValueReference r = vr;
        check(fmi3_getFloat64(inst3, &r, 1, &v, 1), "getFloat64");
    }
    return v;
}

/* a variable by name through fmi4c's modelDescription parser: its value reference, and
 * whether it is a Boolean */
static int lookup(fmuHandle *fmu, const char *name, unsigned int *vr, int *boolean) {
    if (version == 2) {
        fmi2VariableHandle *v = fmi2_getVariableByName(fmu, name);
        if (!v) return 0;
        *vr = (unsigned int)fmi2_getVariableValueReference(v);
        *boolean = fmi2_getVariableDataType(v) == fmi2DataTypeBoolean;
        return 1;
    }
    fmi3VariableHandle *v = fmi3_getVariableByName(fmu, name);
    if (!v) return 0;
    *vr = fmi3_getVariableValueReference(v);
    *boolean = fmi3_getVariableDataType(v) == fmi3DataTypeBoolean;
    return 1;
}

static void rk4(double t, const double *x, double h, double *out) {
    double k[4][MAXX], xs[MAXX];
    static const double a[4] = {0.0, 0.5, 0.5, 1.0};
    for (int s = 0; s < 4; s++) {
        for (size_t i = 0; i < nx; i++) xs[i] = x[i] + (s ? a[s] * h * k[s - 1][i] : 0.0);
        derivatives(t + a[s] * h, xs, k[s]);
    }
    for (size_t i = 0; i < nx; i++) out[i] = x[i] + h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
}

static int crossed(const double *z0, const double *z1) {
    for (size_t i = 0; i < nz; i++)
        if ((z0[i] > 0.0) != (z1[i] > 0.0)) return 1;
    return 0;
}

int main(int argc, char **argv) {
    if (argc < 6) {
        fprintf(stderr, "usage: fmi4c_me_driver FMU STOP OUTPUT_INTERVAL H NAME=VALUE... -- OUTPUT...\n");
        return 2;
    }
    const double stop = atof(argv[2]), dt_out = atof(argv[3]), h_max = atof(argv[4]);
    if (!(stop > 0.0 && dt_out > 0.0 && h_max > 0.0)) { fprintf(stderr, "STOP, OUTPUT_INTERVAL, H must be > 0\n"); return 2; }
    int sep = 5;
    while (sep < argc && strcmp(argv[sep], "--")) sep++;
    if (sep >= argc - 1) { fprintf(stderr, "no outputs after --\n"); return 2; }

    fmuHandle *fmu = fmi4c_loadFmu(argv[1], "fmi4c_me_driver");
    if (!fmu) { fprintf(stderr, "fmi4c could not load %s\n", argv[1]); return 2; }
    fmiVersion_t v = fmi4c_getFmiVersion(fmu);
    version = v == fmiVersion2 ? 2 : v == fmiVersion3 ? 3 : 0;
    if (!version) { fprintf(stderr, "not an FMI 2.0 or 3.0 FMU\n"); return 2; }
    if (version == 2 && !fmi2_getSupportsModelExchange(fmu)) { fprintf(stderr, "no FMI 2.0 ModelExchange\n"); return 2; }
    if (version == 3 && !fmi3_supportsModelExchange(fmu)) { fprintf(stderr, "no FMI 3.0 ModelExchange\n"); return 2; }

    unsigned int out_vr[MAXV];
    int n_out = argc - sep - 1, dummy;
    if (n_out > MAXV) { fprintf(stderr, "too many outputs\n"); return 2; }
    for (int i = 0; i < n_out; i++)
        if (!lookup(fmu, argv[sep + 1 + i], &out_vr[i], &dummy)) { fprintf(stderr, "no variable %s\n", argv[sep + 1 + i]); return 2; }

    if (version == 2) {
        inst2 = fmi2_instantiate(fmu, fmi2ModelExchange, logger2, calloc, free, NULL, NULL, fmi2False, fmi2False);
        if (!inst2) { fprintf(stderr, "fmi2Instantiate failed\n"); return 3; }
        check(fmi2_setupExperiment(inst2, fmi2False, 0.0, 0.0, fmi2True, stop), "setupExperiment");
    } else {
        inst3 = fmi3_instantiateModelExchange(fmu, fmi3False, fmi3False, NULL, logger3);
        if (!inst3) { fprintf(stderr, "fmi3InstantiateModelExchange failed\n"); return 3; }
    }
    for (int i = 5; i < sep; i++) {  /* start values, before initialization */
        char name[256];
        const char *eq = strchr(argv[i], '=');
        if (!eq || eq == argv[i] || (size_t)(eq - argv[i]) >= sizeof name) { fprintf(stderr, "bad start value %s\n", argv[i]); return 2; }
        memcpy(name, argv[i], (size_t)(eq - argv[i]));
        name[eq - argv[i]] = 0;
        unsigned int vr;
        int boolean;
        if (!lookup(fmu, name, &vr, &boolean)) { fprintf(stderr, "no variable %s\n", name); return 2; }
        double value = atof(eq + 1);
        if (version == 2) {
            fmi2ValueReference r = vr;
            if (boolean) { fmi2Boolean b = value != 0.0; check(fmi2_setBoolean(inst2, &r, 1, &b), name); }
            else check(fmi2_setReal(inst2, &r, 1, &value), name);
        } else {
            fmi3ValueReference r = vr;
            if (boolean) { fmi3Boolean b = value != 0.0; check(fmi3_setBoolean(inst3, &r, 1, &b, 1), name); }
            else check(fmi3_setFloat64(inst3, &r, 1, &value, 1), name);
        }
    }
    if (version == 2) {
        check(fmi2_enterInitializationMode(inst2), "enterInitializationMode");
        check(fmi2_exitInitializationMode(inst2), "exitInitializationMode");
        nx = (size_t)fmi2_getNumberOfContinuousStates(fmu);
        nz = (size_t)fmi2_getNumberOfEventIndicators(fmu);
    } else {
        check(fmi3_enterInitializationMode(inst3, fmi3False, 0.0, 0.0, fmi3True, stop), "enterInitializationMode");
        check(fmi3_exitInitializationMode(inst3), "exitInitializationMode");  /* -> event mode */
        check(fmi3_getNumberOfContinuousStates(inst3, &nx), "getNumberOfContinuousStates");
        check(fmi3_getNumberOfEventIndicators(inst3, &nz), "getNumberOfEventIndicators");
    }
    if (nx > MAXX || nz > MAXZ) { fprintf(stderr, "nx %zu or nz %zu too large\n", nx, nz); return 2; }

    long events = 0, iterations = 0;
    int changed;
    iterations += event_iteration(&changed);  /* the initial event iteration */
    enter_continuous_time_mode();

    double t = 0.0, x[MAXX], x1[MAXX], xm[MAXX], z[MAXZ], z1[MAXZ], zm[MAXZ];
    get_states(x);
    indicators(t, x, z);

    long n_points = (long)floor(stop / dt_out + 0.5);
    printf("time");
    for (int i = 0; i < n_out; i++) printf(",%s", argv[sep + 1 + i]);
    printf("\n");
    for (long k = 0; k <= n_points; k++) {
        const double t_out = k * dt_out;
        while (t < t_out - 1e-12 * dt_out) {
            double h = t_out - t < h_max * (1.0 + 1e-9) ? t_out - t : h_max;
            rk4(t, x, h, x1);
            indicators(t + h, x1, z1);
            int state_event = crossed(z, z1);
            if (state_event) {  /* locate: the shortest step over which an indicator changes sign */
                double lo = 0.0, hi = h;
                while (hi - lo > 1e-12) {
                    double mid = 0.5 * (lo + hi);
                    rk4(t, x, mid, xm);
                    indicators(t + mid, xm, zm);
                    if (crossed(z, zm)) hi = mid; else lo = mid;
                }
                if (hi < h) {
                    rk4(t, x, hi, x1);
                    indicators(t + hi, x1, z1);
                }
                h = hi;
            }
            t = (h == t_out - t) ? t_out : t + h;
            memcpy(x, x1, nx * sizeof *x);
            memcpy(z, z1, nz * sizeof *z);
            set_time(t);
            set_states(x);
            int step_event = completed_step();
            if (state_event || step_event) {
                events++;
                enter_event_mode();
                iterations += event_iteration(&changed);
                enter_continuous_time_mode();
                if (changed) get_states(x);
                indicators(t, x, z);
            }
        }
        printf("%.17g", t_out);
        for (int i = 0; i < n_out; i++) printf(",%.17g", get_real(out_vr[i]));
        printf("\n");
    }
    if (version == 2) { check(fmi2_terminate(inst2), "terminate"); fmi2_freeInstance(inst2); }
    else { check(fmi3_terminate(inst3), "terminate"); fmi3_freeInstance(inst3); }
    fmi4c_freeFmu(fmu);
    fprintf(stderr, "events %ld iterations %ld derivatives %ld\n", events, iterations, n_derivatives);
    return 0;
}
