/* The equations of motion against Lagrange's equations evaluated by finite
 * differences of independently computed energies (test_physics_util.c:
 * kinetic energy from the spec's masses and finite-difference frame rates,
 * potentials of gravity and springs, Rayleigh dissipation):
 *   d/dt dT/dq'_j - dT/dq_j + dV/dq_j + dD/dq'_j = tau_j (engine)
 * and the mass matrix against the Hessian of T in q', at random states of
 * the reference crane and of a small-angle and a rigid variant. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "test_physics_util.h"

/* Variant 0: the reference crane. 1: small angles, damped SDEs, a joint
 * spring-damper on the hanger. 2: rigid base at a tilted, shifted pose, an
 * inertia tensor with products, a load with inertia on the arm. */
static cd_model *variant(int v) {
  cJSON *root = pu_ref_json();
  cJSON *base = cJSON_GetObjectItem(root, "base");
  if (v == 1) {
    pu_set_str(base, "angles", "small");
    pu_scale_sdes(root, 1, 3000);
    cJSON *sp = cJSON_CreateObject();
    cJSON_AddNumberToObject(sp, "c", 800);
    cJSON_AddNumberToObject(sp, "b", 60);
    cJSON_AddNumberToObject(sp, "q0", -80);
    cJSON_AddItemToObject(pu_link(root, "hanger"), "spring", sp);
  } else if (v == 2) {
    pu_set_str(base, "support", "rigid");
    cJSON *in = cJSON_CreateObject();
    const double q0[6] = {0.3, -0.2, 0.1, 20, 4, -3};
    pu_set_vec(in, "q", q0, 6);
    cJSON_AddItemToObject(base, "initial", in);
    const double Ib[6] = {7.5, 670.4, 670.4, 0.5, -0.3, 1.2};
    pu_set_vec(pu_link(root, "boom"), "inertia", Ib, 6);
    cJSON *pt = cJSON_CreateObject();
    cJSON_AddStringToObject(pt, "name", "Carm");
    cJSON_AddStringToObject(pt, "link", "arm");
    const double at[3] = {0.1, -2.0, 0.05};
    pu_set_vec(pt, "at", at, 3);
    cJSON_AddItemToArray(cJSON_GetObjectItem(root, "points"), pt);
    cJSON *ld = cJSON_CreateObject();
    cJSON_AddStringToObject(ld, "name", "tool");
    cJSON_AddStringToObject(ld, "point", "Carm");
    cJSON_AddNumberToObject(ld, "mass", 80);
    const double Il[6] = {1, 2, 2.5, 0.1, 0.2, -0.1};
    pu_set_vec(ld, "inertia", Il, 6);
    cJSON_AddItemToArray(cJSON_GetObjectItem(root, "loads"), ld);
  }
  cd_model *m = pu_model(root);
  cJSON_Delete(root);
  return m;
}

/* A random state: base near its pose (large angles up to 0.3 rad), joints
 * anywhere, the telescope within its stroke; rates and accelerations of
 * order one. */
static void random_state(const cd_model *m, unsigned long long *rs, double *q, double *qd,
                         double *qdd) {
  for (int i = 0; i < m->nq; i++) {
    const double u = pu_rand(rs);
    if (i < 3 && m->nb)
      q[i] = 0.05 * u;
    else if (i < m->nb)
      q[i] = (m->small ? 0.05 : 0.3) * u;
    else if (m->prismatic[i - m->nb + 1])
      q[i] = 2 + 1.5 * u;
    else
      q[i] = M_PI * u;
    qd[i] = 0.5 * pu_rand(rs);
    qdd[i] = pu_rand(rs);
  }
}

/* Which parts of the Lagrangian enter: inertia only, or everything. */
enum { INERTIA, ALL };

/* Generalised force j by finite differences of the energies:
 * d/dt dT/dq'_j along q(t) = q + t q' + t^2/2 q'', q'(t) = q' + t q''
 * (5-point, step DT), dT/dq'_j exact by a central difference (T is
 * quadratic in q'), dT/dq_j and dV/dq_j by 5-point differences (step DQ). */
static double lagrange_force(const cd_model *m, int parts, const double *q, const double *qd,
                             const double *qdd, int j) {
  /* steps: truncations ~DT^4/30 |p^(5)| ~ 1e-13 relative; T itself is good
   * to ~1e-12 relative (the frame rates), so each difference quotient (one
   * over S DT, one over DQ) errs by ~1e-12 T / 1e-3 ~ 1e-5 N for T ~ 1e4 J */
  const double DT = 1e-3, DQ = 1e-3, S = 1;
  static const double w[5] = {1, -8, 0, 8, -1};
  double qs[T_MAX_COORDS], vs[T_MAX_COORDS];
  double ddt = 0, dq = 0;
  for (int k = 0; k < 5; k++) {
    if (k == 2) continue;
    const double t = (k - 2) * DT;
    for (int i = 0; i < m->nq; i++) {
      qs[i] = q[i] + t * qd[i] + 0.5 * t * t * qdd[i];
      vs[i] = qd[i] + t * qdd[i];
    }
    vs[j] += S;
    double p = pu_kinetic_H(m, qs, vs);
    vs[j] -= 2 * S;
    p -= pu_kinetic_H(m, qs, vs);
    ddt += w[k] * p / (2 * S) / (12 * DT);
    memcpy(qs, q, sizeof(double) * m->nq);
    qs[j] += (k - 2) * DQ;
    double L = -pu_kinetic_H(m, qs, qd);
    if (parts == ALL) L += pu_gravity(m, qs) + pu_springs(m, qs);
    dq += w[k] * L / (12 * DQ);
  }
  double dD = 0;
  if (parts == ALL) {
    memcpy(vs, qd, sizeof(double) * m->nq);
    vs[j] += S;
    dD = pu_dissipation(m, q, vs);
    vs[j] -= 2 * S;
    dD = (dD - pu_dissipation(m, q, vs)) / (2 * S);
  }
  return ddt + dq + dD;
}

/* Engine's tau at (q, q', q''): inertia (+ gravity + supports for ALL). */
static void engine_force(const cd_model *m, int parts, const double *q, const double *qd,
                         const double *qdd, double *tau) {
  TU_KIN(k, m);
  memset(tau, 0, sizeof(double) * m->nq);
  cd_kin_motion(m, q, qd, qdd, parts == ALL, &k);
  cd_dyn_forces(m, &k, tau);
  if (parts == ALL) cd_supports_forces(m, q, qd, &k, tau, NULL, NULL, NULL);
}

/* Largest |a - b| over n entries, and the largest |b| into *scale. */
static double max_diff(const double *a, const double *b, int n, double *scale) {
  double d = 0, s = 0;
  for (int i = 0; i < n; i++) d = fmax(d, fabs(a[i] - b[i])), s = fmax(s, fabs(b[i]));
  *scale = s;
  return d;
}

TEST(physics_lagrange_equations_of_motion) {
  static const char *const name[3] = {"reference", "small+damped", "rigid"};
  for (int v = 0; v < 3; v++) {
    cd_model *m = variant(v);
    if (!m) return;
    const int n = m->nq;
    unsigned long long rs = 0x9e3779b97f4a7c15ULL + v;
    double worst[3] = {0}; /* all, inertia, velocity terms: relative */
    for (int trial = 0; trial < 3; trial++) {
      double q[T_MAX_COORDS], qd[T_MAX_COORDS], qdd[T_MAX_COORDS], zero[T_MAX_COORDS] = {0};
      double te[T_MAX_COORDS], tl[T_MAX_COORDS], sc, d;
      random_state(m, &rs, q, qd, qdd);
      /* the whole equation: scale ~1e5..1e6 N, N m (gravity moments); the
       * differences are good to ~1e-5 N, 1e-10 of it (steps above); 1e-8
       * still sees a velocity term (~1e3) wrong by 0.1 % */
      engine_force(m, ALL, q, qd, qdd, te);
      for (int j = 0; j < n; j++) tl[j] = lagrange_force(m, ALL, q, qd, qdd, j);
      d = max_diff(te, tl, n, &sc);
      worst[0] = fmax(worst[0], d / sc);
      CHECK_MSG(d <= 1e-8 * sc, "%s: full equation off by %.3g (scale %.3g)", name[v], d, sc);
      /* inertia and velocity terms alone (no gravity, supports): scale
       * ~1e4..1e5 (A q''), the same 1e-5 N error: 1e-8 */
      engine_force(m, INERTIA, q, qd, qdd, te);
      for (int j = 0; j < n; j++) tl[j] = lagrange_force(m, INERTIA, q, qd, qdd, j);
      d = max_diff(te, tl, n, &sc);
      worst[1] = fmax(worst[1], d / sc);
      CHECK_MSG(d <= 1e-8 * sc, "%s: inertia forces off by %.3g (scale %.3g)", name[v], d, sc);
      /* velocity terms alone (q'' = 0): their own scale ~1e3, so ~1e-8 of
       * it from the differences; 1e-7 */
      engine_force(m, INERTIA, q, qd, zero, te);
      for (int j = 0; j < n; j++) tl[j] = lagrange_force(m, INERTIA, q, qd, zero, j);
      d = max_diff(te, tl, n, &sc);
      worst[2] = fmax(worst[2], d / sc);
      CHECK_MSG(d <= 1e-7 * sc, "%s: velocity terms off by %.3g (scale %.3g)", name[v], d, sc);
    }
    printf("    %-13s rel. error: full %.2e, inertia %.2e, velocity terms %.2e\n", name[v],
           worst[0], worst[1], worst[2]);
    cd_model_free(m);
  }
}

/* Cholesky pivots of a symmetric n x n matrix (own code); returns the
 * smallest pivot divided by the largest diagonal entry (<= 0: not PD). */
static double min_pivot_ratio(const double *A, int n) {
  double L[T_MAX_COORDS * T_MAX_COORDS], dmax = 0, pmin = INFINITY;
  memcpy(L, A, sizeof(double) * n * n);
  for (int i = 0; i < n; i++) dmax = fmax(dmax, A[n * i + i]);
  for (int j = 0; j < n; j++) {
    double s = L[n * j + j];
    for (int k = 0; k < j; k++) s -= L[n * j + k] * L[n * j + k];
    pmin = fmin(pmin, s);
    if (s <= 0) return s / dmax;
    const double r = sqrt(s);
    L[n * j + j] = r;
    for (int i = j + 1; i < n; i++) {
      double t = L[n * i + j];
      for (int k = 0; k < j; k++) t -= L[n * i + k] * L[n * j + k];
      L[n * i + j] = t / r;
    }
  }
  return pmin / dmax;
}

TEST(physics_mass_matrix_spd_and_hessian) {
  static const char *const name[3] = {"reference", "small+damped", "rigid"};
  for (int v = 0; v < 3; v++) {
    cd_model *m = variant(v);
    if (!m) return;
    const int n = m->nq;
    unsigned long long rs = 0x2545f4914f6cdd1dULL + v;
    double worst = 0, worst_sym = 0, worst_cl = 0, piv = INFINITY;
    for (int trial = 0; trial < 5; trial++) {
      double q[T_MAX_COORDS], qd[T_MAX_COORDS], qdd[T_MAX_COORDS], v2[T_MAX_COORDS];
      double A[T_MAX_COORDS * T_MAX_COORDS], amax = 0, d = 0, asym = 0;
      random_state(m, &rs, q, qd, qdd);
      TU_KIN(k, m);
      cd_kin_motion(m, q, qd, qdd, 0, &k);
      cd_dyn_mass(m, &k, A);
      for (int i = 0; i < n * n; i++) amax = fmax(amax, fabs(A[i]));
      /* A_ij = d^2 T / dq'_i dq'_j by polarisation (T quadratic in q'):
       * T(ei + ej) - T(ei - ej) = 2 A_ij; the frame rates are good to
       * ~1e-12 relative, so 1e-10 of max |A| */
      for (int i = 0; i < n; i++)
        for (int j = i; j < n; j++) {
          memset(v2, 0, sizeof v2);
          double h;
          if (i == j) {
            v2[i] = 1;
            h = 2 * pu_kinetic_H(m, q, v2);
          } else {
            v2[i] = v2[j] = 1;
            h = pu_kinetic_H(m, q, v2);
            v2[j] = -1;
            h = (h - pu_kinetic_H(m, q, v2)) / 2;
          }
          d = fmax(d, fabs(A[n * i + j] - h));
          asym = fmax(asym, fabs(A[n * i + j] - A[n * j + i]));
        }
      worst = fmax(worst, d / amax);
      worst_sym = fmax(worst_sym, asym / amax);
      CHECK_MSG(d <= 1e-10 * amax, "%s: A vs Hessian of T off by %.3g (max |A| %.3g)", name[v], d,
                amax);
      CHECK_MSG(asym <= 1e-14 * amax, "%s: A not symmetric (%.3g)", name[v], asym);
      const double pr = min_pivot_ratio(A, n);
      piv = fmin(piv, pr);
      /* a positive pivot far above rounding (1e-16 of the largest entry) */
      CHECK_MSG(pr > 1e-12, "%s: A not positive definite (pivot ratio %.3g)", name[v], pr);
      if (!m->small) {
        /* the pseudo-inertia form of T against 1/2 m v^2 + 1/2 w.I w: same
         * frame rates, so they agree to rounding (1e-12 relative) */
        const double Th = pu_kinetic_H(m, q, qd), Tc = pu_kinetic_classic(m, q, qd);
        worst_cl = fmax(worst_cl, fabs(Th - Tc) / Tc);
        CHECK_NEAR(Th, Tc, 1e-12 * Tc);
      }
    }
    printf(
        "    %-13s A vs Hessian %.2e, asym %.1e, min pivot/max diag %.2e, T_H vs T_classic %.1e\n",
        name[v], worst, worst_sym, piv, worst_cl);
    cd_model_free(m);
  }
}
