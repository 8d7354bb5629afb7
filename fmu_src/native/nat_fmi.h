/* The FMI plumbing every native model shares (the brake twin's dbk_instance.c, the quarter
 * vehicle's vehicle/qv_instance.c, and nat_fmi2.c and nat_fmi3.c, the FMI 2.0 and 3.0 APIs
 * written once over a per-model interface): the phases of the FMI state
 * machine and the checks of each call's phase, the checks of value references and argument
 * arrays, of what the host may set in which phase, of a communication step, logging to the
 * host, the messages' number format and the header of a serialized FMU state. Written once so
 * that every native model refuses the same hostile calls with the same words; each model keeps
 * only its variables, parameter checks, start, step, outputs and the validation of its state.
 *
 * Header-only (static functions), included once into each FMU's single translation unit;
 * C99, libc and libm. Nothing here runs in a model's substep loop. Status numbers are FMI's
 * (0 OK, 1 warning, 2 discard, 3 error: the same in FMI 2.0 and 3.0). */
#ifndef NAT_FMI_H
#define NAT_FMI_H
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* a helper one API layer may not call (FMI 3.0 has no fmi2SetupExperiment) */
#if defined(__GNUC__)
#define NAT_MAYBE_UNUSED __attribute__((unused))
#else
#define NAT_MAYBE_UNUSED
#endif

#define NAT_OK 0
#define NAT_WARNING 1
#define NAT_DISCARD 2
#define NAT_ERROR 3

typedef unsigned int nat_vr; /* fmi2ValueReference, fmi3ValueReference (uint32_t) */

/* one variable of a model's generated table; type 'R', 'I' or 'B'; causality 'i'nput,
 * 'o'utput or 'p'arameter (fixed: settable only before the end of initialization mode) */
typedef struct { const char *name; char type, causality; double start; } nat_var;

/* NAT_ERROR: a step failed in the model (not a refused call, which changes nothing): only
 * reads, FMU state calls, reset and free are allowed, as the FMI standards' state machines say */
typedef enum { NAT_INSTANTIATED, NAT_INIT, NAT_STEP, NAT_TERMINATED, NAT_ERROR_STATE } nat_phase;
#define NAT_N_PHASES 5
static const char *const nat_phase_name[NAT_N_PHASES] = {"instantiated", "initialization mode",
                                                         "step mode", "terminated", "the error state"};
static int nat_is_phase(int p) { return p >= NAT_INSTANTIATED && p <= NAT_ERROR_STATE; }

/* a communication point may differ from the FMU's time by this, relative to the larger of
 * the time and the step (a host's sum of steps against its product n * h) */
#define NAT_TIME_TOL 1e-9

/* who to tell: the instance's name, whether logging is on, and the API layer's way of passing
 * a message to the host's logger (first member of every native instance) */
typedef struct nat_host nat_host;
struct nat_host {
    char name[128];
    int logging;
    int model_exchange;  /* instantiated for Model Exchange (FMI 2.0: nat_fmi2.c) */
    void (*emit)(nat_host *h, int status, const char *category, const char *msg);
};

static void nat_log(nat_host *h, int status, const char *category, const char *fmt, ...) {
    char msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (h && h->emit && (h->logging || status >= NAT_WARNING)) {
        /* the message is the format (hosts such as fmpy do not format it): no conversions */
        for (char *c = msg; *c; c++)
            if (*c == '%') *c = '#';
        h->emit(h, status, category, msg);
    }
}

#define NAT_FAIL(h, ...) do { nat_log((h), NAT_ERROR, "logStatusError", __VA_ARGS__); return NAT_ERROR; } while (0)

/* a double as Python's repr writes it (the shortest text that reads back), for messages */
typedef struct { char s[40]; } nat_text;
static nat_text nat_repr(double v) {
    nat_text t;
    if (isnan(v)) { snprintf(t.s, sizeof t.s, "nan"); return t; }
    if (isinf(v)) { snprintf(t.s, sizeof t.s, v > 0 ? "inf" : "-inf"); return t; }
    for (int prec = 1; prec <= 17; prec++) {
        snprintf(t.s, sizeof t.s, "%.*g", prec, v);
        if (strtod(t.s, NULL) == v) break;
    }
    if (!strpbrk(t.s, ".e")) strncat(t.s, ".0", sizeof t.s - strlen(t.s) - 1);
    return t;
}

static int nat_all_finite(const double *v, size_t n) {
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

static int nat_is_flag(int v) { return v == 0 || v == 1; }

/* ---------------------------------------------------------------- arguments */

/* the value references and arrays of a get or set of type ('R', 'I', 'B') */
static int nat_check_vrs(nat_host *h, const nat_var *vars, unsigned n_vars, const nat_vr vr[], size_t n,
                         const void *values, char type, const char *what) {
    if (n > 0 && !vr) NAT_FAIL(h, "%s: no value references", what);
    if (n > 0 && !values) NAT_FAIL(h, "%s: no values array for %zu value references", what, n);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= n_vars) NAT_FAIL(h, "%s: no variable with valueReference=%u", what, (unsigned)vr[i]);
        if (vars[vr[i]].type != type)
            NAT_FAIL(h, "variable with valueReference=%u is not of type %s", (unsigned)vr[i],
                     type == 'R' ? "Real" : type == 'I' ? "Integer" : "Boolean");
    }
    return NAT_OK;
}

/* a get or set of a type the model has no variables of (String): refused */
NAT_MAYBE_UNUSED static int nat_no_such_type(nat_host *h, const nat_vr vr[], size_t n, const char *type, const char *what) {
    if (n == 0) return NAT_OK;
    if (!vr) NAT_FAIL(h, "%s: no value references", what);
    NAT_FAIL(h, "variable with valueReference=%u is not of type %s", (unsigned)vr[0], type);
}

/* the API of a call named what ("fmi2...", "fmi3..."), for the messages that name another call */
static int nat_is_fmi3(const char *what) { return what && strncmp(what, "fmi3", 4) == 0; }
#define NAT_API(what) (nat_is_fmi3(what) ? "fmi3" : "fmi2")

/* may the host set variable v in this phase (in the call what)? NULL if so, else why not */
static const char *nat_settable(nat_phase phase, const nat_var *v, const char *what) {
    if (v->causality == 'o') return "is an output";
    if (phase == NAT_ERROR_STATE) return "cannot be set in the error state (after a failed step: "
                                          "reset the instance or set an FMU state first)";
    if (phase == NAT_TERMINATED)
        return nat_is_fmi3(what) ? "cannot be set after fmi3Terminate" : "cannot be set after fmi2Terminate";
    if (v->causality == 'p' && phase == NAT_STEP)
        return nat_is_fmi3(what) ? "is a fixed parameter: it can be set only before fmi3ExitInitializationMode"
                                 : "is a fixed parameter: it can be set only before fmi2ExitInitializationMode";
    return NULL;
}

/* all of vr settable now, and (Reals) every value finite; a refused call changes nothing */
static int nat_check_set(nat_host *h, const nat_var *vars, unsigned n_vars, nat_phase phase, const nat_vr vr[],
                         size_t n, const void *values, char type, const char *what) {
    if (nat_check_vrs(h, vars, n_vars, vr, n, values, type, what) != NAT_OK) return NAT_ERROR;
    for (size_t i = 0; i < n; i++) {
        const nat_var *v = &vars[vr[i]];
        const char *why = nat_settable(phase, v, what);
        if (why) NAT_FAIL(h, "%s %s", v->name, why);
        if (type == 'R' && !isfinite(((const double *)values)[i]))
            NAT_FAIL(h, "%s %s must be finite, got %s", v->causality == 'i' ? "input" : "parameter",
                     v->name, nat_repr(((const double *)values)[i]).s);
    }
    return NAT_OK;
}

/* ---------------------------------------------------------------- phases */

NAT_MAYBE_UNUSED static int nat_setup_experiment(nat_host *h, nat_phase phase, double start_time, const char *what) {
    if (phase != NAT_INSTANTIATED)
        NAT_FAIL(h, "%s called in %s (only after fmi2Instantiate)", what, nat_phase_name[phase]);
    if (!isfinite(start_time)) NAT_FAIL(h, "start time must be finite, got %.17g", start_time);
    return NAT_OK;
}

static int nat_enter_init(nat_host *h, nat_phase *phase, const char *what) {
    if (*phase != NAT_INSTANTIATED) NAT_FAIL(h, "%s called in %s", what, nat_phase_name[*phase]);
    *phase = NAT_INIT;
    return NAT_OK;
}

/* may initialization mode end now? (the model then starts; the caller sets NAT_STEP) */
static int nat_may_exit_init(nat_host *h, nat_phase phase, const char *what) {
    if (phase != NAT_INIT) NAT_FAIL(h, "%s called in %s", what, nat_phase_name[phase]);
    return NAT_OK;
}

static int nat_terminate(nat_host *h, nat_phase *phase, const char *what) {
    if (*phase != NAT_STEP && *phase != NAT_INIT) NAT_FAIL(h, "%s called in %s", what, nat_phase_name[*phase]);
    *phase = NAT_TERMINATED;
    return NAT_OK;
}

/* may a communication step from t by step be taken now, the FMU being at time now? */
static int nat_check_step(nat_host *h, nat_phase phase, double t, double now, double step, const char *what) {
    if (phase != NAT_STEP)
        NAT_FAIL(h, "%s called in %s (only after the end of initialization mode%s)", what, nat_phase_name[phase],
                 phase == NAT_ERROR_STATE ? "; after a failed step reset the instance or set an FMU state first" : "");
    if (!(0.0 < step && step < INFINITY))
        NAT_FAIL(h, "communication step size must be finite and > 0, got %s", nat_repr(step).s);
    if (!isfinite(t)) NAT_FAIL(h, "communication point must be finite, got %s", nat_repr(t).s);
    if (!isfinite(t + step))  /* the FMU's time after the step (FMI 3.0's time, lastSuccessfulTime) */
        NAT_FAIL(h, "%s: a step of %s s from %s s ends at a time that is not finite", what, nat_repr(step).s,
                 nat_repr(t).s);
    if (fabs(t - now) > NAT_TIME_TOL * fmax(fabs(now), step))
        NAT_FAIL(h, "%s: currentCommunicationPoint %s s is not the FMU's time %s s", what, nat_repr(t).s,
                 nat_repr(now).s);
    return NAT_OK;
}

/* ---------------------------------------------------------------- FMU states */

/* a saved state starts with this header (the model, its size, the build: a hash of the GUID);
 * serialized, it follows the build's GUID. A state in memory is the host's too: its header says
 * only whose it claims to be, and every field behind it is checked again when it is set */
typedef struct { uint32_t magic, size, build, unused; } nat_state_header;

static uint32_t nat_build_id(const char *guid) {  /* FNV-1a of the GUID */
    uint32_t x = 2166136261u;
    for (const unsigned char *p = (const unsigned char *)guid; *p; p++) x = (x ^ *p) * 16777619u;
    return x;
}

static int nat_is_state(const void *state, uint32_t magic, size_t size, const char *guid) {
    const nat_state_header *s = (const nat_state_header *)state;
    return s && s->magic == magic && s->size == size && s->build == nat_build_id(guid);
}

static void nat_stamp_state(void *state, uint32_t magic, size_t size, const char *guid) {
    nat_state_header *s = (nat_state_header *)state;
    s->magic = magic; s->size = (uint32_t)size; s->build = nat_build_id(guid); s->unused = 0;
}

/* bytes of a serialized state (guid, then the saved struct of size bytes) into out; NAT_OK if
 * they are one of this build and model (the caller then validates every field) */
static int nat_deserialize_header(nat_host *h, const unsigned char *bytes, size_t n_bytes, const char *guid,
                                  void *out, uint32_t magic, size_t size, const char *what) {
    size_t g = strlen(guid) + 1;
    if (!bytes || n_bytes != g + size || memcmp(bytes, guid, g) != 0)
        NAT_FAIL(h, "%s: these %zu bytes are not a state of this FMU build", what, n_bytes);
    memcpy(out, bytes + g, size);
    if (!nat_is_state(out, magic, size, guid)) NAT_FAIL(h, "%s: not a state of this FMU", what);
    return NAT_OK;
}

static void nat_serialize(const void *state, size_t size, const char *guid, unsigned char *bytes) {
    size_t g = strlen(guid) + 1;
    memcpy(bytes, guid, g);
    memcpy(bytes + g, state, size);
}
#endif
