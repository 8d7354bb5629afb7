/* A deterministic fuzz driver of every native build (issue 24 section 6: the brake twin and the
 * quarter vehicle, FMI 2.0 and 3.0), compiled from the FMU's own sources/ into one program
 * (this file includes fmi2_cs.c, or fmi3_cs.c with -DNAT_FMI3; -DDBK_FMI3 is the same), for
 * AddressSanitizer and UndefinedBehaviorSanitizer (tests/test_native_hostile.py and
 * tests/test_native_vehicle_hostile.py build it with
 * -fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all). It knows a model
 * only through the per-model interface the FMI layers use (nat_fmi2.c): its variable table
 * NAT_VARS[NAT_N_VARS] (value references, types, start values), NAT_GUID, NAT_SERIALIZED_SIZE
 * and nat_model_time, so every native model gets the same hostile sequences over its own
 * variables.
 *
 * usage: native_fuzz SEED SECONDS [MAX_SEQUENCES [ECHO]]
 *        native_fuzz --conversions   (the brake model's double -> integer conversions at hostile
 *                                     doubles, called directly: UBSan reports any unchecked one)
 *
 * Random but type-correct FMI call sequences from a fixed seed (xorshift64*): phases out of
 * order, valid and invalid value references, NaN/inf/1e308/subnormal/negative values, huge and
 * negative steps and communication points, FMU states got, set (some changed in memory first),
 * serialized, then truncated, oversized, random and bit-flipped before deserializing. A call that returns OK with a
 * non-finite output, a call that answers Discard or worse without logging why (at that
 * status), or a call that hangs (SIGALRM), prints the sequence as the C calls that
 * reproduce it and exits 1. Each sequence starts with "sequence N" on stderr: after a sanitizer
 * report (which ends the program), run again with MAX_SEQUENCES N+1 and ECHO N to have
 * sequence N's calls printed on stderr as they are made (the sequences depend on the seed
 * only). At the end: "sequences N calls M ok K" on stdout, exit 0.
 */
#define _POSIX_C_SOURCE 200809L
#include <float.h>
#include <signal.h>
#include <time.h>
#include <unistd.h>
#if defined(DBK_FMI3) && !defined(NAT_FMI3)
#define NAT_FMI3
#endif
#ifdef NAT_FMI3
#include "fmi3_cs.c"
#else
#include "fmi2_cs.c"
#endif

static uint64_t rng_state;
static uint64_t rnd(void) {
    rng_state ^= rng_state >> 12; rng_state ^= rng_state << 25; rng_state ^= rng_state >> 27;
    return rng_state * 2685821657736338717ULL;
}
static unsigned pick(unsigned n) { return (unsigned)(rnd() % n); }

/* the log of the current sequence, as C */
static char seq_log[1 << 16];
static size_t seq_len;
static int echo;
static void say(const char *fmt, ...) {
    va_list ap;
    if (echo) { va_start(ap, fmt); vfprintf(stderr, fmt, ap); va_end(ap); }
    va_start(ap, fmt);
    if (seq_len < sizeof seq_log - 256) {
        int k = vsnprintf(seq_log + seq_len, sizeof seq_log - seq_len, fmt, ap);
        if (k > 0) seq_len += (size_t)k;
    }
    va_end(ap);
}
static void dump(const char *why) {
    fprintf(stderr, "FUZZ FAILURE: %s\n--- reproducer (C calls) ---\n%.*s--- end ---\n", why, (int)seq_len, seq_log);
}
static void on_alarm(int sig) {
    (void)sig;
    const char m[] = "FUZZ FAILURE: a call did not return (hang)\n";
    ssize_t w = write(2, m, sizeof m - 1);
    w = write(2, seq_log, seq_len);
    (void)w;
    _exit(1);
}

static double hostile_double(double typical) {
    static const double odd[] = {0.0, -0.0, 1.0, -1.0, 1e308, -1e308, 4.9e-324, -4.9e-324, 2.2e-308,
                                 1e-300, 1e300, 1e6, -1e6, 1e-12};
    switch (pick(8)) {
    case 0: return NAN;
    case 1: return pick(2) ? INFINITY : -INFINITY;
    case 2: case 3: return odd[pick(sizeof odd / sizeof odd[0])];
    default: return typical * (0.25 + (double)pick(1000) / 500.0);
    }
}

static unsigned hostile_vr(void) {
    unsigned r = pick(20);
    if (r == 0) return 0xFFFFFFFFu;
    if (r == 1) return (unsigned)NAT_N_VARS + pick(3);
    return pick(NAT_N_VARS);
}

/* the one exception a model may declare (nat_model_infinite_ok: the quarter vehicle's adhesion
 * utilization on a road without adhesion, +inf as in quarter_vehicle.py); never NaN */
#ifdef nat_model_infinite_ok
#define INFINITE_OK(c, vr, x) ((x) == INFINITY && nat_model_infinite_ok((const NAT_INSTANCE *)(c), (vr)))
#else
#define INFINITE_OK(c, vr, x) 0
#endif

static long calls, oks;
static void check_finite(int status, const void *c, const unsigned *vr, const double *v, size_t n, const char *what) {
    (void)c; (void)vr;
    calls++;
    if (status != 0) return;
    oks++;
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i]) && !(vr && INFINITE_OK(c, vr[i], v[i]))) {
            char m[128];
            snprintf(m, sizeof m, "%s returned OK with a non-finite value %g (index %zu)", what, v[i], i);
            dump(m);
            exit(1);
        }
}

/* every call that answers Discard, Error or Fatal has logged why, at that status at least
 * (CHK(call): the count and the worst status of the messages logged during the call) */
static long n_logs, logs_before;
static int worst_log;
static void log_begin(void) { logs_before = n_logs; worst_log = -1; }
static int log_check(int status, const char *call) {
    if (status >= 2 && (n_logs == logs_before || worst_log < status)) {
        char m[256];
        snprintf(m, sizeof m, "status %d without a logged reason of that status: %.180s", status, call);
        dump(m);
        exit(1);
    }
    return status;
}
#define CHK(call) (log_begin(), log_check((int)(call), #call))

#ifndef NAT_FMI3
static void logger2(void *env, const char *name, int status, const char *cat, const char *msg, ...) {
    (void)env; (void)name; (void)cat; (void)msg;
    n_logs++;
    if (status > worst_log) worst_log = status;
}
#endif

#ifdef NAT_FMI3
typedef fmi3Instance inst_t;
static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String cat, fmi3String msg) {
    (void)env; (void)cat; (void)msg;
    n_logs++;
    if ((int)status > worst_log) worst_log = (int)status;
}
#else
typedef fmi2Component inst_t;
#endif

#if defined(NAT_MODEL_EXCHANGE) && NAT_MODEL_EXCHANGE
#define FUZZ_ME 1 /* a model with Model Exchange (the brake twin's FMI 2.0 and 3.0 builds) */
#else
#define FUZZ_ME 0
#endif

#if FUZZ_ME
/* states near the current ones x (read with status s; zeros where they could not be read),
 * one in eight of them hostile, and the reproducer's line that sets them (setter, n) */
static void near_states(double *x, int s, const char *setter, size_t n) {
    if (s != 0) for (int i = 0; i < NAT_NX; i++) x[i] = 0.0;
    say("{ double x[] = {");
    for (int i = 0; i < NAT_NX; i++) {
        if (pick(8) == 0) x[i] = hostile_double(x[i] == 0.0 ? 1e-3 : x[i]);
        else x[i] *= 1.0 + 1e-6 * ((double)pick(200) - 100.0);
        say("%a,", x[i]);
    }
    say("}; %s(c, x, %zu); }\n", setter, n);
}
#endif

#if FUZZ_ME && defined(NAT_FMI3)
/* an FMI 3.0 Model Exchange call (an ME instance's "step"), as me_call of FMI 2.0 below; also
 * NULL results of fmi3UpdateDiscreteStates, the sizes, and the event indicators' variables */
static void me_call(fmi3Instance c, double at, double h) {
    double x[NAT_NX + 2], out[NAT_NX + 2];
    size_t n = pick(6) ? NAT_NX : pick(NAT_NX + 2);
    int s;
    fmi3Boolean b[5];
    fmi3Float64 next;
    switch (pick(11)) {
    case 0: say("fmi3EnterEventMode(c);\n"); s = CHK(fmi3EnterEventMode(c)); break;
    case 1: say("fmi3EnterContinuousTimeMode(c);\n"); s = CHK(fmi3EnterContinuousTimeMode(c)); break;
    case 2: {
        int null = pick(10) == 0;
        say("{ fmi3Boolean b[5]; fmi3Float64 t; fmi3UpdateDiscreteStates(c, &b[0], &b[1], &b[2], &b[3], %s, &t); }\n",
            null ? "NULL" : "&b[4]");
        s = CHK(fmi3UpdateDiscreteStates(c, &b[0], &b[1], &b[2], &b[3], null ? NULL : &b[4], &next));
        break;
    }
    case 3: say("fmi3SetTime(c, %a);\n", at + h); s = CHK(fmi3SetTime(c, at + h)); break;
    case 4:  /* states near the current ones, some hostile */
        near_states(x, fmi3GetContinuousStates(c, x, NAT_NX), "fmi3SetContinuousStates", n);
        s = CHK(fmi3SetContinuousStates(c, pick(20) ? x : NULL, n));
        break;
    case 5:
        say("{ double dx[%zu]; fmi3GetContinuousStateDerivatives(c, dx, %zu); }\n", n, n);
        s = CHK(fmi3GetContinuousStateDerivatives(c, out, n));
        check_finite(s, NULL, NULL, out, n, "fmi3GetContinuousStateDerivatives");
        break;
    case 6:
        n = pick(4);
        say("{ double z[%zu]; fmi3GetEventIndicators(c, z, %zu); }\n", n, n);
        s = CHK(fmi3GetEventIndicators(c, out, n));
        check_finite(s, NULL, NULL, out, n, "fmi3GetEventIndicators");
        break;
    case 7:
        say("{ double x[%zu]; fmi3GetNominalsOfContinuousStates(c, x, %zu); }\n", n, n);
        s = CHK(fmi3GetNominalsOfContinuousStates(c, out, n));
        check_finite(s, NULL, NULL, out, n, "fmi3GetNominalsOfContinuousStates");
        break;
    case 8: {  /* the sizes (NULL: refused) */
        size_t k;
        int null = pick(4) == 0;
        say("{ size_t k; fmi3GetNumberOf%s(c, %s); }\n", pick(2) ? "ContinuousStates" : "EventIndicators",
            null ? "NULL" : "&k");
        s = CHK(fmi3GetNumberOfContinuousStates(c, null ? NULL : &k));
        if (s == 0 && k != NAT_NX) { dump("fmi3GetNumberOfContinuousStates: a wrong number"); exit(1); }
        s = CHK(fmi3GetNumberOfEventIndicators(c, null ? NULL : &k));
        if (s == 0 && k != NAT_NZ) { dump("fmi3GetNumberOfEventIndicators: a wrong number"); exit(1); }
        break;
    }
    case 9: {  /* the event indicators' variables (after time) */
        fmi3ValueReference vr[2] = {NAT_VR_INDICATOR0, NAT_VR_INDICATOR0 + (fmi3ValueReference)pick(NAT_NZ + 1)};
        say("{ fmi3ValueReference vr[] = {%u, %u}; double v[2]; fmi3GetFloat64(c, vr, 2, v, 2); }\n", vr[0], vr[1]);
        s = fmi3GetFloat64(c, vr, 2, out, 2);
        check_finite(s, NULL, NULL, out, 2, "fmi3GetFloat64 of the event indicators");
        break;
    }
    default:
        say("{ fmi3Boolean e, t; fmi3CompletedIntegratorStep(c, 1, &e, &t); }\n");
        s = CHK(fmi3CompletedIntegratorStep(c, 1, &b[0], &b[1]));
        break;
    }
    (void)s;
}
#elif FUZZ_ME
/* a Model Exchange call (an ME instance's "step"): mode changes, event iterations, time, states
 * (hostile values, wrong nx, NULL), derivatives and indicators (OK means finite) */
static void me_call(fmi2Component c, double at, double h) {
    double x[NAT_NX + 2], out[NAT_NX + 2];
    size_t n = pick(6) ? NAT_NX : pick(NAT_NX + 2);
    int s;
    fmi2EventInfo info;
    fmi2Boolean e, term;
    switch (pick(9)) {
    case 0: say("fmi2EnterEventMode(c);\n"); s = CHK(fmi2EnterEventMode(c)); break;
    case 1: say("fmi2EnterContinuousTimeMode(c);\n"); s = CHK(fmi2EnterContinuousTimeMode(c)); break;
    case 2:
        say("{ fmi2EventInfo i; fmi2NewDiscreteStates(c, &i); }\n");
        s = CHK(fmi2NewDiscreteStates(c, pick(10) ? &info : NULL));
        break;
    case 3: say("fmi2SetTime(c, %a);\n", at + h); s = CHK(fmi2SetTime(c, at + h)); break;
    case 4:  /* states near the current ones, some hostile */
        near_states(x, fmi2GetContinuousStates(c, x, NAT_NX), "fmi2SetContinuousStates", n);
        s = CHK(fmi2SetContinuousStates(c, pick(20) ? x : NULL, n));
        break;
    case 5:
        say("{ double dx[%zu]; fmi2GetDerivatives(c, dx, %zu); }\n", n, n);
        s = CHK(fmi2GetDerivatives(c, out, n));
        check_finite(s, NULL, NULL, out, n, "fmi2GetDerivatives");
        break;
    case 6:
        n = pick(4);
        say("{ double z[%zu]; fmi2GetEventIndicators(c, z, %zu); }\n", n, n);
        s = CHK(fmi2GetEventIndicators(c, out, n));
        check_finite(s, NULL, NULL, out, n, "fmi2GetEventIndicators");
        break;
    case 7:
        say("{ double x[%zu]; fmi2GetNominalsOfContinuousStates(c, x, %zu); }\n", n, n);
        s = CHK(fmi2GetNominalsOfContinuousStates(c, out, n));
        check_finite(s, NULL, NULL, out, n, "fmi2GetNominalsOfContinuousStates");
        break;
    default:
        say("{ fmi2Boolean e, t; fmi2CompletedIntegratorStep(c, 1, &e, &t); }\n");
        s = CHK(fmi2CompletedIntegratorStep(c, 1, &e, &term));
        break;
    }
    (void)s;
}
#endif

static inst_t make(void) {
#ifdef NAT_FMI3
#if FUZZ_ME
    if (pick(2)) {  /* one FMU, both interfaces */
        say("c = fmi3InstantiateModelExchange(\"f\", NAT_GUID, NULL, 0, 0, NULL, logger);\n");
        return fmi3InstantiateModelExchange("f", NAT_GUID, NULL, 0, 0, NULL, logger3);
    }
#else
    if (pick(16) == 0) {  /* a CS-only model must refuse Model Exchange */
        say("c = fmi3InstantiateModelExchange(\"f\", NAT_GUID, NULL, 0, 0, NULL, logger); /* NULL */\n");
        fmi3Instance me = fmi3InstantiateModelExchange("f", NAT_GUID, NULL, 0, 0, NULL, logger3);
        if (me) { dump("a CS-only model instantiated Model Exchange"); exit(1); }
    }
#endif
    say("c = fmi3InstantiateCoSimulation(\"f\", NAT_GUID, NULL, 0, 0, 0, 0, NULL, 0, NULL, logger, NULL);\n");
    return fmi3InstantiateCoSimulation("f", NAT_GUID, NULL, 0, 0, 0, 0, NULL, 0, NULL, logger3, NULL);
#else
    static fmi2CallbackFunctions cb;
    cb.logger = (fmi2CallbackLogger)logger2; cb.allocateMemory = calloc; cb.freeMemory = free;
#if FUZZ_ME
    fmi2Type type = pick(2) ? fmi2CoSimulation : fmi2ModelExchange;  /* one FMU, both interfaces */
#else
    fmi2Type type = fmi2CoSimulation;
    if (pick(16) == 0) {  /* a CS-only model must refuse Model Exchange */
        say("c = fmi2Instantiate(\"f\", fmi2ModelExchange, NAT_GUID, \"\", &cb, 0, 0); /* NULL */\n");
        fmi2Component me = fmi2Instantiate("f", fmi2ModelExchange, NAT_GUID, "", &cb, 0, 0);
        if (me) { dump("a CS-only model instantiated Model Exchange"); exit(1); }
    }
#endif
    say("c = fmi2Instantiate(\"f\", %s, NAT_GUID, \"\", &cb, 0, 0);\n",
        type == fmi2CoSimulation ? "fmi2CoSimulation" : "fmi2ModelExchange");
    return fmi2Instantiate("f", type, NAT_GUID, "", &cb, 0, 0);
#endif
}

static void one_sequence(void) {
    seq_len = 0;
    inst_t c = make();
    if (!c) { dump("instantiate refused"); exit(1); }
    void *states[3] = {NULL, NULL, NULL};
    unsigned char blob[NAT_SERIALIZED_SIZE + 64];
    int have_blob = 0;
    double t = 0.0, start = 0.0;
    unsigned n_calls = 5 + pick(60);
    for (unsigned k = 0; k < n_calls; k++) {
        unsigned what = pick(16);
        int s;
        if (what == 0) {
            start = pick(4) ? (double)pick(3) : hostile_double(1.0);
            t = start;
#ifdef NAT_FMI3
            say("fmi3EnterInitializationMode(c, 0, 0, %a, 0, 0);\n", start);
            s = CHK(fmi3EnterInitializationMode(c, 0, 0.0, start, 0, 0.0));
#else
            say("fmi2SetupExperiment(c, 0, 0, %a, 0, 0);\n", start);
            s = CHK(fmi2SetupExperiment(c, 0, 0.0, start, 0, 0.0));
            say("fmi2EnterInitializationMode(c);\n");
            s = CHK(fmi2EnterInitializationMode(c));
#endif
            (void)s;
        } else if (what == 1) {
#ifdef NAT_FMI3
            say("fmi3ExitInitializationMode(c);\n");
            s = CHK(fmi3ExitInitializationMode(c));
#else
            say("fmi2ExitInitializationMode(c);\n");
            s = CHK(fmi2ExitInitializationMode(c));
#endif
            (void)s;
        } else if (what <= 4) {  /* set Reals */
            unsigned n = 1 + pick(3), vr[3];
            double v[3];
            for (unsigned i = 0; i < n; i++) {
                vr[i] = hostile_vr();
                v[i] = hostile_double(vr[i] < NAT_N_VARS && NAT_VARS[vr[i]].start != 0.0 ? NAT_VARS[vr[i]].start : 1.0);
                say("{ unsigned vr[] = {%u}; double v[] = {%a}; ", vr[i], v[i]);
#ifdef NAT_FMI3
                say("fmi3SetFloat64(c, vr, 1, v, 1); }\n");
#else
                say("fmi2SetReal(c, vr, 1, v); }\n");
#endif
            }
#ifdef NAT_FMI3
            s = fmi3SetFloat64(c, vr, n, v, n);
#else
            s = CHK(fmi2SetReal(c, vr, n, v));
#endif
            (void)s;
        } else if (what <= 7) {  /* get Reals: OK means finite */
            unsigned n = 1 + pick(NAT_N_VARS), vr[NAT_N_VARS + 1];
            double v[NAT_N_VARS + 1];
            say("{ unsigned vr[] = {");
            for (unsigned i = 0; i < n; i++) { vr[i] = pick(8) ? pick(NAT_N_VARS) : hostile_vr(); say("%u,", vr[i]); }
#ifdef NAT_FMI3
            say("}; double v[%u]; fmi3GetFloat64(c, vr, %u, v, %u); }\n", n, n, n);
            s = fmi3GetFloat64(c, vr, n, v, n);
#else
            say("}; double v[%u]; fmi2GetReal(c, vr, %u, v); }\n", n, n);
            s = CHK(fmi2GetReal(c, vr, n, v));
#endif
            check_finite(s, c, vr, v, n, "get");
        } else if (what <= 10) {  /* step */
            static const double steps[] = {1e-4, 1e-4, 1e-3, 2.5e-4, 1e-2, 1.0, 150.0, 1e308, -1e-4, 0.0, 4.9e-324, NAN, INFINITY};
            double h = steps[pick(sizeof steps / sizeof steps[0])];
            double at = pick(6) ? t : hostile_double(t == 0.0 ? 1.0 : t);
#ifdef NAT_FMI3
#if FUZZ_ME
            if (((NAT_INSTANCE *)c)->host.model_exchange && pick(4)) {
                me_call(c, at, h);
                calls++;
                continue;
            }
#endif
            fmi3Boolean e, term, early; fmi3Float64 last;
            say("{ fmi3Boolean e, term, early; fmi3Float64 last; fmi3DoStep(c, %a, %a, 1, &e, &term, &early, &last); }\n", at, h);
            s = CHK(fmi3DoStep(c, at, h, 1, &e, &term, &early, &last));
            if (s == 0) t = last;
#else
#if FUZZ_ME
            if (((NAT_INSTANCE *)c)->host.model_exchange && pick(4)) {
                me_call(c, at, h);
            } else
#endif
            {
                say("fmi2DoStep(c, %a, %a, 1);\n", at, h);
                s = CHK(fmi2DoStep(c, at, h, 1));
                if (s == 0) t = at + h;
            }
#endif
            calls++;
        } else if (what == 11) {  /* get / set a state */
            unsigned i = pick(3);
            if (pick(2)) {
#ifdef NAT_FMI3
                say("fmi3GetFMUState(c, &st[%u]);\n", i);
                s = CHK(fmi3GetFMUState(c, &states[i]));
#else
                say("fmi2GetFMUstate(c, &st[%u]);\n", i);
                s = CHK(fmi2GetFMUstate(c, &states[i]));
#endif
            } else if (states[i]) {
                if (pick(3) == 0) {  /* the host changes the state in its own memory first */
                    unsigned char *mem = (unsigned char *)states[i];
                    size_t head = sizeof(nat_state_header), body = sizeof(NAT_SAVED) - head;
                    if (pick(2)) {
                        size_t at = head + pick((unsigned)body);
                        mem[at] ^= (unsigned char)(1u << pick(8));
                        say("((unsigned char *)st[%u])[%zu] ^= ...;\n", i, at);
                    } else {
                        size_t at = head + 4 * pick((unsigned)(body / 4));
                        int32_t v = (int32_t)rnd();
                        memcpy(mem + at, &v, 4);
                        say("*(int32_t *)((char *)st[%u] + %zu) = %d;\n", i, at, (int)v);
                    }
                }
#ifdef NAT_FMI3
                say("fmi3SetFMUState(c, st[%u]);\n", i);
                s = CHK(fmi3SetFMUState(c, states[i]));
#else
                say("fmi2SetFMUstate(c, st[%u]);\n", i);
                s = CHK(fmi2SetFMUstate(c, states[i]));
#endif
                if (s == 0) t = nat_model_time((const NAT_INSTANCE *)c);
            }
        } else if (what == 12) {  /* serialize a state */
            unsigned i = pick(3);
            if (states[i]) {
#ifdef NAT_FMI3
                say("fmi3SerializeFMUState(c, st[%u], blob, sizeof blob);\n", i);
                have_blob = CHK(fmi3SerializeFMUState(c, states[i], (fmi3Byte *)blob, NAT_SERIALIZED_SIZE)) == 0;
#else
                say("fmi2SerializeFMUstate(c, st[%u], blob, sizeof blob);\n", i);
                have_blob = CHK(fmi2SerializeFMUstate(c, states[i], (fmi2Byte *)blob, NAT_SERIALIZED_SIZE)) == 0;
#endif
            }
        } else if (what == 13 && have_blob) {  /* deserialize a mutated copy */
            unsigned char m[sizeof blob];
            memcpy(m, blob, sizeof blob);
            size_t size = NAT_SERIALIZED_SIZE;
            unsigned how = pick(6);
            if (how == 0) size = pick(NAT_SERIALIZED_SIZE);
            else if (how == 1) size = NAT_SERIALIZED_SIZE + 1 + pick(63);
            else if (how == 2) for (size_t b = sizeof NAT_GUID + sizeof(nat_state_header); b < NAT_SERIALIZED_SIZE; b++) m[b] = (unsigned char)rnd();
            else if (how == 3) { unsigned nb = 1 + pick(8); for (unsigned b = 0; b < nb; b++) { size_t at = sizeof NAT_GUID + sizeof(nat_state_header) + pick(NAT_SERIALIZED_SIZE - sizeof NAT_GUID - sizeof(nat_state_header)); m[at] ^= (unsigned char)(1u << pick(8)); say("blob[%zu] ^= ...;\n", at); } }
            else if (how == 4) { size_t at = sizeof NAT_GUID + sizeof(nat_state_header) + 4 * pick((NAT_SERIALIZED_SIZE - sizeof NAT_GUID - sizeof(nat_state_header)) / 4); int32_t v = (int32_t)rnd(); memcpy(m + at, &v, 4); say("*(int32_t *)&blob[%zu] = %d;\n", at, (int)v); }
            unsigned i = pick(3);
            void *st = NULL;
            say("fmi%sDeserializeFMUstate(c, blob /* mutated: %u */, %zu, &st);\n",
#ifdef NAT_FMI3
                "3", how, size);
            s = CHK(fmi3DeserializeFMUState(c, (const fmi3Byte *)m, size, &st));
#else
                "2", how, size);
            s = CHK(fmi2DeSerializeFMUstate(c, (const fmi2Byte *)m, size, &st));
#endif
            if (s == 0) {
#ifdef NAT_FMI3
                fmi3FreeFMUState(c, &states[i]);
#else
                fmi2FreeFMUstate(c, &states[i]);
#endif
                states[i] = st;
            }
        } else if (what == 14) {
#ifdef NAT_FMI3
            say("fmi3Reset(c);\n");
            s = CHK(fmi3Reset(c));
#else
            say("fmi2Reset(c);\n");
            s = CHK(fmi2Reset(c));
#endif
            t = 0.0;
            (void)s;
        } else if (what == 15) {
            if (pick(4) == 0) {
#ifdef NAT_FMI3
                say("fmi3Terminate(c);\n");
                s = CHK(fmi3Terminate(c));
#else
                say("fmi2Terminate(c);\n");
                s = CHK(fmi2Terminate(c));
#endif
            } else {  /* the integer and boolean outputs and settings */
                unsigned vr[2] = {hostile_vr(), hostile_vr()};
#ifdef NAT_FMI3
                fmi3Int32 iv[2]; fmi3Boolean bv[2] = {1, 0};
                say("{ unsigned vr[] = {%u, %u}; fmi3Int32 iv[2]; fmi3GetInt32(c, vr, 2, iv, 2); fmi3SetBoolean(c, vr, 2, bv, 2); }\n", vr[0], vr[1]);
                s = fmi3GetInt32(c, vr, 2, iv, 2);
                s = CHK(fmi3SetBoolean(c, vr, 2, bv, 2));
#else
                fmi2Integer iv[2]; fmi2Boolean bv[2] = {1, 0};
                say("{ unsigned vr[] = {%u, %u}; fmi2Integer iv[2]; fmi2GetInteger(c, vr, 2, iv); fmi2SetBoolean(c, vr, 2, bv); }\n", vr[0], vr[1]);
                s = CHK(fmi2GetInteger(c, vr, 2, iv));
                s = CHK(fmi2SetBoolean(c, vr, 2, bv));
#endif
                (void)s;
            }
        }
    }
    for (int i = 0; i < 3; i++) {
#ifdef NAT_FMI3
        fmi3FreeFMUState(c, &states[i]);
#else
        fmi2FreeFMUstate(c, &states[i]);
#endif
    }
#ifdef NAT_FMI3
    fmi3FreeInstance(c);
#else
    fmi2FreeInstance(c);
#endif
}

/* dbk_expm and dbk_plan at steps and matrices no host should pass: they must return (an error
 * or NaN) without converting a double that does not fit to an integer (the brake's model) */
#ifdef DBK_GUID
static int conversions(void) {
    static dbk_model m;
    double A[81], E[81];
    const double odd[] = {INFINITY, -INFINITY, NAN, 1e308, DBL_MAX, 4.9e-324};
    for (size_t i = 0; i < sizeof odd / sizeof odd[0]; i++) {
        for (int j = 0; j < 81; j++) A[j] = j % 10 == 0 ? odd[i] : 1.0;
        dbk_expm(9, A, E);
        printf("expm(%g): E[0] = %g\n", odd[i], E[0]);
    }
    dbk_params p;
    memset(&p, 0, sizeof p);
    const double steps[] = {1e308, DBL_MAX, INFINITY, NAN, 1e12, -1e308};
    for (size_t i = 0; i < sizeof steps / sizeof steps[0]; i++) {
        memset(&m, 0, sizeof m);
        for (int j = 0; j < 81; j++) m.A9[j] = 1e3;
        m.max_step = 1e-7;
        dbk_plan(&m, steps[i]);  /* (an int in the fixed sources, void before) */
        printf("plan(%g): %ld substeps\n", steps[i], (long)m.plan_n);
        char msg[256];
        printf("advance(%g) = %d\n", steps[i], dbk_advance(&m, steps[i], 0.0, 0.0, msg, sizeof msg));
    }
    return 0;
}
#else
static int conversions(void) {
    fprintf(stderr, "--conversions: the brake twin's model only\n");
    return 2;
}
#endif

int main(int argc, char **argv) {
    if (argc == 2 && strcmp(argv[1], "--conversions") == 0) return conversions();
    if (argc < 3) { fprintf(stderr, "usage: native_fuzz SEED SECONDS [MAX_SEQUENCES]\n"); return 2; }
    rng_state = strtoull(argv[1], NULL, 10) * 0x9E3779B97F4A7C15ULL + 1;
    double seconds = strtod(argv[2], NULL);
    long max_seq = argc > 3 ? strtol(argv[3], NULL, 10) : -1;
    long echo_at = argc > 4 ? strtol(argv[4], NULL, 10) : -1;
    signal(SIGALRM, on_alarm);
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    long n = 0;
    for (;; n++) {
        clock_gettime(CLOCK_MONOTONIC, &t1);
        if ((double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec) > seconds) break;
        if (max_seq >= 0 && n >= max_seq) break;
        fprintf(stderr, "sequence %ld\n", n);
        echo = n == echo_at;
        alarm(20);
        one_sequence();
        alarm(0);
    }
    printf("sequences %ld calls %ld ok %ld\n", n, calls, oks);
    return 0;
}
