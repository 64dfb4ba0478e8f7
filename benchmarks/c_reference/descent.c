/*
 * A plain C reference of parafmu's three-body descent (a capsule under N canopy
 * particles on elastic risers), integrated with classical RK4 at a fixed step: the
 * baseline the batch path's speed is measured against (benchmarks/montecarlo_bench.py).
 *
 * The equations are those of model/dynamics.py and model/aerodynamics.py for the
 * settings it covers: constant density, a constant wind plus a step shear, the linear
 * normal-force law C_N = C_N0 + C_Na (alpha - alpha_trim) with its C_Nadot damping,
 * the "geometric" (Appendix K) or "wind" angle of attack (with the wind definition's
 * turn to the drag along the relative wind beyond the linear range), canopies open
 * from the start, no reefing, no air mass. NED axes, SI:
 *
 *   d_i = r_i - r_0, e_i = d_i / |d_i|, edot_i = (w_i - (w_i.e_i) e_i) / |d_i|, w_i = v_i - v_0
 *   T_i = max(0, k (|d_i| - l_i) + c (w_i.e_i)) while |d_i| > l_i, else 0
 *   F_i = q S (C_A e_i + C_N n_i) (+ the damping term), plus m_i g
 *   m_i a_i = F_i - T_i e_i,   m_0 a_0 = m_0 g + sum T_i e_i
 *
 * Written from the equations, not translated from the model's code; it keeps the
 * model's order of the RK4 sums so that the two agree to rounding.
 */
#include <math.h>
#include <stddef.h>

#define MAX_CHUTES 16
#define TINY 1e-12

/* Global parameters, in this order. */
enum { P_M0, P_G, P_RHO, P_QFIXED, P_ANGLE, P_LINEAR_LIMIT, P_WN, P_WE, P_WD,
       P_SHEAR_T, P_SHEAR_N, P_SHEAR_E, P_SHEAR_D, P_COUNT };
/* Per-canopy parameters, in this order. */
enum { C_MASS, C_AREA, C_CA, C_CN0, C_CNA, C_TRIM, C_DAMP_GAIN, C_LENGTH, C_K, C_C,
       C_COUNT };
enum { GEOMETRIC = 1 };

static void rhs(double t, const double *x, double *xdot, int n, const double *p,
                const double *c, double *tension)
{
    const double m0 = p[P_M0], g = p[P_G], rho = p[P_RHO], q_fixed = p[P_QFIXED];
    const int geometric = (int)p[P_ANGLE] == GEOMETRIC;
    double wn = p[P_WN], we = p[P_WE], wd = p[P_WD];
    if (t >= p[P_SHEAR_T]) { wn += p[P_SHEAR_N]; we += p[P_SHEAR_E]; wd += p[P_SHEAR_D]; }
    double pull[3] = {0.0, 0.0, 0.0};
    for (int j = 0; j < 3; j++) xdot[j] = x[3 + j];
    for (int i = 0; i < n; i++) {
        const double *ci = c + i * C_COUNT;
        const double *xi = x + 6 * (i + 1);
        double d[3], w[3], e[3], r[3];
        for (int j = 0; j < 3; j++) { d[j] = xi[j] - x[j]; w[j] = xi[3 + j] - x[3 + j]; }
        double dist = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        double radial = 0.0;
        if (dist == 0.0) {
            e[0] = e[1] = 0.0; e[2] = -1.0; r[0] = r[1] = r[2] = 0.0;
        } else {
            for (int j = 0; j < 3; j++) e[j] = d[j] * (1.0 / dist);
            radial = w[0] * e[0] + w[1] * e[1] + w[2] * e[2];
            for (int j = 0; j < 3; j++) r[j] = (w[j] - radial * e[j]) * (1.0 / dist);
        }
        /* the flow: canopy velocity relative to the air */
        double vn = xi[3] - wn, ve = xi[4] - we, vd = xi[5] - wd;
        double cos_a, pn[3], q;
        int moving = 1, behind;
        if (geometric) {
            cos_a = -e[2];
            pn[0] = -cos_a * e[0]; pn[1] = -cos_a * e[1]; pn[2] = -1.0 - cos_a * e[2];
            if (q_fixed > 0.0) { q = q_fixed; behind = 0; }
            else {
                double speed = sqrt(vn * vn + ve * ve + vd * vd);
                q = 0.5 * rho * speed * speed;
                behind = vn * e[0] + ve * e[1] + vd * e[2] > 0.0;
            }
        } else {
            double speed = sqrt(vn * vn + ve * ve + vd * vd);
            moving = speed >= TINY;
            double inv = moving ? 1.0 / speed : 0.0;
            double f0 = -vn * inv, f1 = -ve * inv, f2 = -vd * inv;
            cos_a = f0 * e[0] + f1 * e[1] + f2 * e[2];
            pn[0] = f0 - cos_a * e[0]; pn[1] = f1 - cos_a * e[1]; pn[2] = f2 - cos_a * e[2];
            q = q_fixed > 0.0 ? q_fixed : 0.5 * rho * speed * speed;
            behind = cos_a < 0.0;
        }
        double sin_a = sqrt(pn[0] * pn[0] + pn[1] * pn[1] + pn[2] * pn[2]);
        double alpha = atan2(sin_a, cos_a);
        double force[3] = {0.0, 0.0, 0.0};
        if (moving) {
            double ca = ci[C_CA], cn = ci[C_CN0] + ci[C_CNA] * (alpha - ci[C_TRIM]);
            if (behind) ca = -ca;
            if (!geometric && alpha > p[P_LINEAR_LIMIT]) {   /* toward the drag along the wind */
                double lim = p[P_LINEAR_LIMIT];
                double s = fmin((alpha - lim) / (2.0 * lim), 1.0);
                s = s * s * (3.0 - 2.0 * s);
                ca = (1.0 - s) * ca + s * ci[C_CA] * cos(alpha);
                cn = (1.0 - s) * cn + s * ci[C_CA] * sin(alpha);
            }
            double damping = 0.0;
            if (ci[C_DAMP_GAIN] != 0.0 && q > 0.0) {
                double v_ref = sqrt(2.0 * q / rho);
                if (v_ref > 0.0) damping = ci[C_DAMP_GAIN] / (2.0 * v_ref);
            }
            double qs = q * ci[C_AREA];
            double axial = qs * ca;
            for (int j = 0; j < 3; j++) force[j] = axial * e[j];
            int vector_damping = damping != 0.0;
            if (sin_a > TINY) {
                double nn[3];
                for (int j = 0; j < 3; j++) nn[j] = pn[j] * (1.0 / sin_a);
                if (geometric) {
                    if (damping != 0.0) cn -= damping * (r[0] * nn[0] + r[1] * nn[1] + r[2] * nn[2]);
                    vector_damping = 0;
                }
                double normal = qs * cn;
                for (int j = 0; j < 3; j++) force[j] += normal * nn[j];
            }
            if (vector_damping)
                for (int j = 0; j < 3; j++) force[j] -= qs * damping * r[j];
        }
        force[2] += ci[C_MASS] * g;
        /* the elastic riser */
        double stretch = dist - ci[C_LENGTH], ti = 0.0;
        if (stretch > 0.0) ti = fmax(0.0, ci[C_K] * stretch + ci[C_C] * radial);
        tension[i] = ti;
        double *fi = xdot + 6 * (i + 1);
        for (int j = 0; j < 3; j++) {
            fi[j] = xi[3 + j];
            fi[3 + j] = (force[j] - ti * e[j]) * (1.0 / ci[C_MASS]);
            pull[j] += ti * e[j];
        }
    }
    xdot[3] = pull[0] / m0;
    xdot[4] = pull[1] / m0;
    xdot[5] = g + pull[2] / m0;
}

/*
 * `steps` communication steps of dt from t0 (one RK4 step each), the state x (6 (n+1)
 * values) advanced in place; after step k the state and the riser tensions at its end
 * are written to history[k * (6 (n+1) + n) ...] (NULL: not recorded).
 */
int descent_run(double t0, double *x, double dt, long steps, int n, const double *p,
                const double *c, double *history)
{
    if (n < 1 || n > MAX_CHUTES) return -1;
    const int size = 6 * (n + 1);
    double k[6 * (MAX_CHUTES + 1)], stage[6 * (MAX_CHUTES + 1)], incr[6 * (MAX_CHUTES + 1)];
    double tension[MAX_CHUTES];
    static const double A[4] = {0.0, 0.5, 0.5, 1.0};
    static const double B[4] = {1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0};
    double t = t0;
    int have_rate = 0;   /* k holds f(t, x): the end of the step before, for its tensions */
    for (long s = 0; s < steps; s++) {
        double h = (t0 + (double)(s + 1) * dt) - t;
        for (int j = 0; j < size; j++) { stage[j] = x[j]; incr[j] = 0.0; }
        for (int m = 0; m < 4; m++) {
            if (m > 0) {
                double step = A[m] * h;
                for (int j = 0; j < size; j++) stage[j] = x[j] + step * k[j];
            }
            if (m > 0 || !have_rate) rhs(t + A[m] * h, stage, k, n, p, c, tension);
            for (int j = 0; j < size; j++) incr[j] += B[m] * k[j];
        }
        for (int j = 0; j < size; j++) x[j] += h * incr[j];
        t += h;
        have_rate = 0;
        if (history != NULL) {
            double *row = history + s * (size + n);
            rhs(t, x, k, n, p, c, tension);   /* the tensions at the step's end */
            have_rate = 1;                    /* and the next step's first stage */
            for (int j = 0; j < size; j++) row[j] = x[j];
            for (int i = 0; i < n; i++) row[size + i] = tension[i];
        }
    }
    return 0;
}
