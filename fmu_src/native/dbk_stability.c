/* Live stability of the native twin: the eigenvalues of the 14x14 Jacobian that
 * dbk_model_gen.c generates from physics.jacobian, by balancing, reduction to upper
 * Hessenberg form (elimination with pivoting) and the Francis double-shift QR iteration.
 * What is reported follows discbrake7dof/stability.py: n_unstable (real parts above
 * ZERO_TOL), growth_rate (the largest real part) and unstable_frequency (|Im| / 2 pi of
 * that eigenvalue); with F == 0 the matrices are taken at Omega = omega_s (no friction,
 * they do not depend on Omega); stuck (Omega == 0, F > 0): the system with the linings'
 * tangential DOFs held (caliper y plus the x-block).
 * Included into dbk_model.c (one translation unit). */

/* DBK_ZERO_TOL (stability.ZERO_TOL) and DBK_FREQUENCY_ONLY_IF_UNSTABLE (what stability.summary
 * reports as unstable_frequency when no mode is unstable: 1, 0.0; 0, the least-stable mode's
 * frequency) come with dbk_model_gen.c, read from stability.py at build time. */
#if !defined(DBK_ZERO_TOL) || !defined(DBK_FREQUENCY_ONLY_IF_UNSTABLE)
#error "dbk_model_gen.c (harness/building/native_build.py) defines the stability rules"
#endif

static void dbk_balance(int n, double *a) {
    int done = 0;
    while (!done) {
        done = 1;
        for (int i = 0; i < n; i++) {
            double r = 0.0, c = 0.0;
            for (int j = 0; j < n; j++)
                if (j != i) { c += fabs(a[j * n + i]); r += fabs(a[i * n + j]); }
            if (c == 0.0 || r == 0.0) continue;
            double g = r / 2.0, f = 1.0, s = c + r;
            while (c < g) { f *= 2.0; c *= 4.0; }
            g = r * 2.0;
            while (c > g) { f /= 2.0; c /= 4.0; }
            if ((c + r) / f < 0.95 * s) {
                done = 0;
                for (int j = 0; j < n; j++) a[i * n + j] /= f;
                for (int j = 0; j < n; j++) a[j * n + i] *= f;
            }
        }
    }
}

static void dbk_hessenberg(int n, double *a) {
    for (int m = 1; m < n - 1; m++) {
        double x = 0.0;
        int piv = m;
        for (int j = m; j < n; j++)
            if (fabs(a[j * n + m - 1]) > fabs(x)) { x = a[j * n + m - 1]; piv = j; }
        if (piv != m) {
            for (int j = m - 1; j < n; j++) { double t = a[piv * n + j]; a[piv * n + j] = a[m * n + j]; a[m * n + j] = t; }
            for (int j = 0; j < n; j++) { double t = a[j * n + piv]; a[j * n + piv] = a[j * n + m]; a[j * n + m] = t; }
        }
        if (x == 0.0) continue;
        for (int i = m + 1; i < n; i++) {
            double y = a[i * n + m - 1];
            if (y == 0.0) continue;
            y /= x;
            a[i * n + m - 1] = 0.0;
            for (int j = m; j < n; j++) a[i * n + j] -= y * a[m * n + j];
            for (int j = 0; j < n; j++) a[j * n + m] += y * a[j * n + i];
        }
    }
    for (int i = 2; i < n; i++)
        for (int j = 0; j < i - 1; j++) a[i * n + j] = 0.0;
}

#define DBK_SIGN(a, b) ((b) >= 0.0 ? fabs(a) : -fabs(a))

/* eigenvalues (wr, wi) of the upper Hessenberg a (destroyed); 0, or -1 if QR did not converge */
static int dbk_hqr(int n, double *a, double *wr, double *wi) {
#define H(i, j) a[(i) * n + (j)]
    double anorm = 0.0, t = 0.0, p = 0.0, q = 0.0, r = 0.0, s, w, x, y, z;
    for (int i = 0; i < n; i++)
        for (int j = i > 0 ? i - 1 : 0; j < n; j++) anorm += fabs(H(i, j));
    int nn = n - 1;
    while (nn >= 0) {
        int its = 0, l;
        do {
            for (l = nn; l >= 1; l--) {
                s = fabs(H(l - 1, l - 1)) + fabs(H(l, l));
                if (s == 0.0) s = anorm;
                if (fabs(H(l, l - 1)) + s == s) { H(l, l - 1) = 0.0; break; }
            }
            x = H(nn, nn);
            if (l == nn) {
                wr[nn] = x + t; wi[nn] = 0.0; nn--;
            } else {
                y = H(nn - 1, nn - 1);
                w = H(nn, nn - 1) * H(nn - 1, nn);
                if (l == nn - 1) {
                    p = 0.5 * (y - x);
                    q = p * p + w;
                    z = sqrt(fabs(q));
                    x += t;
                    if (q >= 0.0) {
                        z = p + DBK_SIGN(z, p);
                        wr[nn - 1] = wr[nn] = x + z;
                        if (z != 0.0) wr[nn] = x - w / z;
                        wi[nn - 1] = wi[nn] = 0.0;
                    } else {
                        wr[nn - 1] = wr[nn] = x + p;
                        wi[nn - 1] = z; wi[nn] = -z;
                    }
                    nn -= 2;
                } else {
                    int m;
                    if (its == 60) return -1;
                    if (its == 10 || its == 20) { /* exceptional shift */
                        t += x;
                        for (int i = 0; i <= nn; i++) H(i, i) -= x;
                        s = fabs(H(nn, nn - 1)) + fabs(H(nn - 1, nn - 2));
                        y = x = 0.75 * s;
                        w = -0.4375 * s * s;
                    }
                    ++its;
                    for (m = nn - 2; m >= l; m--) {
                        z = H(m, m);
                        r = x - z;
                        s = y - z;
                        p = (r * s - w) / H(m + 1, m) + H(m, m + 1);
                        q = H(m + 1, m + 1) - z - r - s;
                        r = H(m + 2, m + 1);
                        s = fabs(p) + fabs(q) + fabs(r);
                        p /= s; q /= s; r /= s;
                        if (m == l) break;
                        double u = fabs(H(m, m - 1)) * (fabs(q) + fabs(r));
                        double v = fabs(p) * (fabs(H(m - 1, m - 1)) + fabs(z) + fabs(H(m + 1, m + 1)));
                        if (u + v == v) break;
                    }
                    for (int i = m + 2; i <= nn; i++) {
                        H(i, i - 2) = 0.0;
                        if (i != m + 2) H(i, i - 3) = 0.0;
                    }
                    for (int k = m; k <= nn - 1; k++) {
                        if (k != m) {
                            p = H(k, k - 1);
                            q = H(k + 1, k - 1);
                            r = k != nn - 1 ? H(k + 2, k - 1) : 0.0;
                            if ((x = fabs(p) + fabs(q) + fabs(r)) != 0.0) { p /= x; q /= x; r /= x; }
                        }
                        if ((s = DBK_SIGN(sqrt(p * p + q * q + r * r), p)) != 0.0) {
                            if (k == m) {
                                if (l != m) H(k, k - 1) = -H(k, k - 1);
                            } else {
                                H(k, k - 1) = -s * x;
                            }
                            p += s;
                            x = p / s; y = q / s; z = r / s;
                            q /= p; r /= p;
                            for (int j = k; j <= nn; j++) {
                                p = H(k, j) + q * H(k + 1, j);
                                if (k != nn - 1) { p += r * H(k + 2, j); H(k + 2, j) -= p * z; }
                                H(k + 1, j) -= p * y;
                                H(k, j) -= p * x;
                            }
                            int mmin = nn < k + 3 ? nn : k + 3;
                            for (int i = l; i <= mmin; i++) {
                                p = x * H(i, k) + y * H(i, k + 1);
                                if (k != nn - 1) { p += z * H(i, k + 2); H(i, k + 2) -= p * r; }
                                H(i, k + 1) -= p * q;
                                H(i, k) -= p;
                            }
                        }
                    }
                }
            }
        } while (l < nn - 1);
    }
    return 0;
#undef H
}

/* the eigenvalues of the linearization at (F, Omega); returns how many (14 or 10), -1 on failure */
static int dbk_eigenvalues(const dbk_params *p, double F, double Omega, double *wr, double *wi) {
    double J[196], a[196];
    gen_jacobian(p, F, F != 0.0 ? Omega : p->omega_s, J);
    int keep[14], n = 0;
    int stuck = Omega == 0.0 && F > 0.0;
    for (int i = 0; i < 14; i++)
        if (!(stuck && (i == 0 || i == 1 || i == 7 || i == 8))) keep[n++] = i;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) a[i * n + j] = J[keep[i] * 14 + keep[j]];
    for (int i = 0; i < n * n; i++)
        if (!isfinite(a[i])) return -1;
    dbk_balance(n, a);
    dbk_hessenberg(n, a);
    return dbk_hqr(n, a, wr, wi) == 0 ? n : -1;
}

/* stability.live_outputs: 0, or -1 when the eigenvalues cannot be found */
static int dbk_live_outputs(const dbk_params *p, double F, double Omega, int *n_unstable,
                            double *growth_rate, double *frequency) {
    double wr[14] = {0}, wi[14] = {0};
    int n = dbk_eigenvalues(p, F, Omega, wr, wi);
    if (n <= 0) return -1;
    int count = 0, top = 0;
    for (int i = 0; i < n; i++) {
        if (wr[i] > DBK_ZERO_TOL) count++;
        if (wr[i] > wr[top]) top = i;
    }
    *n_unstable = count;
    *growth_rate = wr[top];
    *frequency = (count > 0 || !DBK_FREQUENCY_ONLY_IF_UNSTABLE) ? fabs(wi[top]) / (2.0 * 3.141592653589793) : 0.0;
    return 0;
}
