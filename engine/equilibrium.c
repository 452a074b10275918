/* Static equilibrium before t = 0 with the drives held: the stable
 * equilibrium reached by going downhill in potential energy from the given
 * values. Newton steps in the eigenbasis of K v = w A v (A the mass matrix,
 * so the eigenvalues are squared natural frequencies and comparable across
 * metres and radians): directions of negative curvature are followed
 * downhill, neutral ones (w ~ 0) keep their value. */
#include "model.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define NEUTRAL_W 1e-6 /* 1/s^2: a period over 6000 s counts as neutral */

/* Potential energy (gravity + springs) and its gradient over the free
 * coordinates at generalised q with zero velocities and accelerations. */
static double potential(const cd_model *m, cd_data *d, const double *q, double *g) {
  const double *zero = d->zero;
  double *tau = d->ws[CD_WS_EQ_TAU], Vs;
  memset(tau, 0, sizeof(double) * m->nq);
  cd_kin_motion(m, q, zero, zero, 1, &d->kin);
  cd_dyn_forces(m, &d->kin, tau);
  cd_supports_forces(m, q, zero, &d->kin, tau, NULL, &Vs, NULL);
  if (g)
    for (int f = 0; f < m->nfree; f++) g[f] = tau[m->free_q[f]];
  return cd_dyn_gravity_energy(m, &d->kin) + Vs;
}

/* Stiffness K = dg/dq over the free coordinates (central differences of the
 * exact gradient, symmetrised) and mass matrix M at q. */
void cd_equilibrium_matrices(const cd_model *m, cd_data *d, const double *q0, double *K,
                             double *M) {
  const int n = m->nfree;
  double *q = d->ws[CD_WS_EQ_Q], *gp = d->ws[CD_WS_EQ_GP], *gm = d->ws[CD_WS_EQ_GM];
  memcpy(q, q0, sizeof(double) * m->nq);
  for (int j = 0; j < n; j++) {
    /* h: truncation error ~h^2 (1e-10 relative), rounding ~1e-16 |g| / h */
    const double h = 1e-5;
    const int c = m->free_q[j];
    q[c] = q0[c] + h;
    potential(m, d, q, gp);
    q[c] = q0[c] - h;
    potential(m, d, q, gm);
    q[c] = q0[c];
    for (int i = 0; i < n; i++) K[n * i + j] = (gp[i] - gm[i]) / (2 * h);
  }
  for (int i = 0; i < n; i++)
    for (int j = i + 1; j < n; j++)
      K[n * i + j] = K[n * j + i] = 0.5 * (K[n * i + j] + K[n * j + i]);
  cd_kin_motion(m, q, d->zero, d->zero, 0, &d->kin);
  cd_dyn_mass(m, &d->kin, d->A);
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) M[n * i + j] = d->A[m->nq * m->free_q[i] + m->free_q[j]];
}

cd_status cd_equilibrium(const cd_model *m, cd_data *d, double *residual, int *iterations,
                         cd_failure *fail) {
  const int n = m->nfree;
  double W = 0; /* total weight, the scale of forces and moments (1 m arm) */
  for (int p = 0; p < m->nlink; p++) W += m->mass[p] * m->g;
  const double gtol = 1e-11 * (W > 0 ? W : 1);
  double *g = d->ws[CD_WS_EQ_G], *w = d->ws[CD_WS_EQ_W];
  double *K = d->eqK, *M = d->eqM, *V = d->eqV;
  double gmax = 0;
  int it;
  for (it = 0; it < 200; it++) {
    const double E = potential(m, d, d->q, g);
    gmax = 0;
    for (int f = 0; f < n; f++) gmax = fmax(gmax, fabs(g[f]));
    cd_equilibrium_matrices(m, d, d->q, K, M);
    if (cd_gen_eig(K, M, n, w, V, d->eig) != 0) {
      fail->status = CD_EEQUIL;
      snprintf(fail->message, sizeof fail->message,
               "equilibrium: mass matrix not positive definite");
      return CD_EEQUIL;
    }
    const int stable = n == 0 || w[0] > -NEUTRAL_W;
    if (gmax <= gtol && stable) break;
    /* step: -sum_i (v_i . g) / |w_i| v_i, neutral directions left alone */
    double *step = d->ws[CD_WS_EQ_STEP];
    memset(step, 0, sizeof(double) * m->nq);
    for (int i = 0; i < n; i++) {
      double vg = 0;
      for (int f = 0; f < n; f++) vg += V[n * f + i] * g[f];
      double s;
      if (fabs(w[i]) <= NEUTRAL_W) continue;
      if (w[i] > 0)
        s = -vg / w[i];
      else
        s = vg != 0 ? -vg / fabs(w[i]) : 0.1; /* off a saddle: push downhill */
      if (w[i] < 0 && fabs(s) < 1e-3) s = s < 0 ? -1e-3 : 1e-3;
      for (int f = 0; f < n; f++) step[f] += s * V[n * f + i];
    }
    /* the M-orthonormal modes have components along the neutral ones:
     * remove the step's (Euclidean) part along each neutral vector, which
     * changes no force (K v = 0), so that a neutral direction keeps its
     * given value */
    for (int i = 0; i < n; i++) {
      if (fabs(w[i]) > NEUTRAL_W) continue;
      double vs = 0, vv = 0;
      for (int f = 0; f < n; f++) vs += V[n * f + i] * step[f], vv += V[n * f + i] * V[n * f + i];
      for (int f = 0; f < n; f++) step[f] -= vs / vv * V[n * f + i];
    }
    double smax = 0;
    for (int f = 0; f < n; f++) smax = fmax(smax, fabs(step[f]));
    if (smax < 1e-15) break;
    /* limit a step to 0.5 m or rad; backtrack until the energy goes down
     * (near the minimum energy differences drown in rounding: accept) */
    double a = smax > 0.5 ? 0.5 / smax : 1;
    double *q = d->ws[CD_WS_EQ_QT];
    for (int tries = 0; tries < 40; tries++, a *= 0.5) {
      memcpy(q, d->q, sizeof(double) * m->nq);
      for (int f = 0; f < n; f++) q[m->free_q[f]] += a * step[f];
      const double En = potential(m, d, q, NULL);
      if (En <= E + 1e-12 * fabs(E) + 1e-9) break;
    }
    memcpy(d->q, q, sizeof(double) * m->nq);
  }
  potential(m, d, d->q, g);
  gmax = 0;
  for (int f = 0; f < n; f++) gmax = fmax(gmax, fabs(g[f]));
  *residual = gmax;
  *iterations = it;
  cd_equilibrium_matrices(m, d, d->q, K, M);
  if (n > 0 && cd_gen_eig(K, M, n, w, V, d->eig) == 0 && w[0] < -NEUTRAL_W) {
    fail->status = CD_EEQUIL;
    snprintf(fail->message, sizeof fail->message,
             "equilibrium is not stable (negative stiffness, w = %.3g 1/s^2)", w[0]);
    return CD_EEQUIL;
  }
  if (gmax > 1e-6 * (W > 0 ? W : 1)) {
    fail->status = CD_EEQUIL;
    snprintf(fail->message, sizeof fail->message,
             "equilibrium not found: residual %.3g after %d iterations", gmax, it);
    return CD_EEQUIL;
  }
  return CD_OK;
}
