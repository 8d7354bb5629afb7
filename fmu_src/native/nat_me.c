/* The Model Exchange state machine and argument checks of every native model with ME, written
 * once for both FMI versions: included by nat_fmi2.c and nat_fmi3.c (each in its own translation
 * unit) when the model defines NAT_MODEL_EXCHANGE 1; the model's side is listed at the ME
 * section of nat_fmi2.c (NAT_NX, NAT_NZ, core.me_mode, nat_model_me_*).
 *
 * FMI 2.0 and 3.0 have the same ME places: after initialization an ME instance is in event
 * mode or continuous-time mode (core.me_mode); a call out of order is refused with the reason
 * logged and nothing changed. */

/* where an ME instance is: its phase, event mode and continuous-time mode told apart */
enum { NAT_ME_INSTANTIATED, NAT_ME_INIT, NAT_ME_IN_EVENT, NAT_ME_IN_CONTINUOUS, NAT_ME_TERMINATED,
       NAT_ME_ERROR, NAT_ME_N_PLACES };
static const char *const nat_me_place_name[NAT_ME_N_PLACES] = {
    "instantiated", "initialization mode", "event mode", "continuous-time mode", "terminated",
    "the error state"};
#define NAT_ME_BIT(p) (1u << (p))
#define NAT_ME_AFTER_START (NAT_ME_BIT(NAT_ME_INIT) | NAT_ME_BIT(NAT_ME_IN_EVENT) \
                            | NAT_ME_BIT(NAT_ME_IN_CONTINUOUS) | NAT_ME_BIT(NAT_ME_TERMINATED))

static int nat_me_place(const NAT_INSTANCE *in) {
    switch (in->core.phase) {
    case NAT_INSTANTIATED: return NAT_ME_INSTANTIATED;
    case NAT_INIT: return NAT_ME_INIT;
    case NAT_STEP: return in->core.me_mode == NAT_ME_CONTINUOUS ? NAT_ME_IN_CONTINUOUS : NAT_ME_IN_EVENT;
    case NAT_TERMINATED: return NAT_ME_TERMINATED;
    default: return NAT_ME_ERROR;
    }
}

/* may the ME function what be called now (allowed: NAT_ME_BITs of the places)? */
static int nat_me_check(NAT_INSTANCE *in, unsigned allowed, const char *what) {
    if (!in->host.model_exchange)
        NAT_FAIL(&in->host, "%s: this instance was instantiated for Co-Simulation, not Model Exchange", what);
    int place = nat_me_place(in);
    if (allowed & NAT_ME_BIT(place)) return NAT_OK;
    char where[256] = "";
    for (int p = 0; p < NAT_ME_N_PLACES; p++)
        if (allowed & NAT_ME_BIT(p)) {
            if (where[0]) strncat(where, ", ", sizeof where - strlen(where) - 1);
            strncat(where, nat_me_place_name[p], sizeof where - strlen(where) - 1);
        }
    NAT_FAIL(&in->host, "%s called in %s (allowed only in %s)", what, nat_me_place_name[place], where);
}

/* an array argument of n values where the model has expected */
static int nat_me_check_array(NAT_INSTANCE *in, const void *values, size_t n, size_t expected, const char *what,
                              const char *name) {
    if (n != expected)
        NAT_FAIL(&in->host, "%s: %s has %zu values, this model has %zu", what, name, n, expected);
    if (n > 0 && !values) NAT_FAIL(&in->host, "%s: no %s array", what, name);
    return NAT_OK;
}

/* the gets of the ME interface: allowed in the places given; a refused or failed get changes
 * nothing in the instance (out only written when every value is finite) */
static int nat_me_get_checked(NAT_INSTANCE *in, double *out, size_t n, size_t expected, unsigned allowed,
                              int (*get)(NAT_INSTANCE *, double *, const char *), const char *what,
                              const char *name) {
    if (nat_me_check(in, allowed, what) != NAT_OK || nat_me_check_array(in, out, n, expected, what, name) != NAT_OK)
        return NAT_ERROR;
    if (in->core.phase == NAT_TERMINATED && !in->core.started)
        NAT_FAIL(&in->host, "%s called after termination of a model that never started", what);
    double tmp[(NAT_NX > NAT_NZ ? NAT_NX : NAT_NZ) + 1];
    if (n == 0) return NAT_OK;
    if (get(in, tmp, what) != NAT_OK) return NAT_ERROR;
    if (!nat_all_finite(tmp, n)) NAT_FAIL(&in->host, "%s: the %s are not all finite at this state", what, name);
    memcpy(out, tmp, n * sizeof(double));
    return NAT_OK;
}

/* the continuous states set by the host: continuous-time mode, NAT_NX finite values */
static int nat_me_set_states_checked(NAT_INSTANCE *in, const double *x, size_t nx, const char *what) {
    if (nat_me_check(in, NAT_ME_BIT(NAT_ME_IN_CONTINUOUS), what) != NAT_OK
        || nat_me_check_array(in, x, nx, NAT_NX, what, "x") != NAT_OK)
        return NAT_ERROR;
    for (size_t i = 0; i < nx; i++)
        if (!isfinite(x[i])) NAT_FAIL(&in->host, "%s: state %zu must be finite, got %s", what, i, nat_repr(x[i]).s);
    return nat_model_me_set_states(in, x, what);
}
