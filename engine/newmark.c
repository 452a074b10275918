/* One Newmark (or HHT) step with the iterative procedure inside it.
 * Newmark predictor: the state at the end of the step as a function of the
 * unknown accelerations a = q''_{n+1},
 *   q_{n+1}  = q*  + beta h^2 a,   q*  = q_n + h q'_n + h^2 (1/2 - beta) q''_n,
 *   q'_{n+1} = q'* + gamma h a,    q'* = q'_n + h (1 - gamma) q''_n;
 * corrector: the free rows r_F(a) of the equations of motion (eq. 10) at
 * t_{n+1} are driven to zero by a_F += -J^-1 r_F(a) until the largest
 * correction is below tol, because A(q) and the velocity terms depend on
 * the state. The drives' accelerations are prescribed (eq. 10.2). */
#include "model.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#ifndef J_MAX_AGE
#define J_MAX_AGE 24 /* steps an iteration matrix may be reused */
#endif
#ifndef J_MAX_ITER
#define J_MAX_ITER 2 /* a step that needed more iterations refreshes it */
#endif

/* four doubles side by side (GCC/clang vector extension) */
typedef double v4 __attribute__((vector_size(32)));

/* The first iterate of the free accelerations: the polynomial of order k
 * through those of the last k + 1 steps extrapolated one step ahead, kept
 * in the table (push_history). */
static void predict(const cd_model *m, const cd_data *d, int k, double *a) {
  const int nf = m->nfree, *restrict fq = m->free_q;
  const double *restrict p = d->pred[k];
  for (int f = 0; f < nf; f++) a[fq[f]] = p[f];
}

/* Takes the accelerations a of a new step into the table of predictions
 * and returns the order for the next one: the order that would have
 * predicted a best (max norm over the free coordinates), one higher if
 * that was the highest available (kmax). The prediction of order l is
 * sum_{j<=l} nabla^j q'' (Newton's backward differences), and the error of
 * order j, e_j = a - (old prediction of order j), is nabla^(j+1) of the new
 * step; so the new predictions are a + sum_{j<l} e_j, formed as the
 * errors are measured. Orders 0..min(kmax + 1, CD_PRED_MAX) are valid
 * after the step (order l needs the orders below l of the step before);
 * every order is updated (a fixed count, unrolled), those not yet valid
 * are not used. */
static inline __attribute__((always_inline)) int push_history(const cd_model *m, cd_data *d,
                                                              const double *a, int kmax) {
  typedef long long v4i __attribute__((vector_size(32)));
  const int nf = m->nfree, *restrict fq = m->free_q;
  double *restrict x = d->ws[CD_WS_NM_R], *pred[CD_PRED_MAX + 1];
  for (int f = 0; f < nf; f++) x[f] = a[fq[f]];
  for (int l = 0; l <= CD_PRED_MAX; l++) pred[l] = d->pred[l];
  /* four coordinates side by side (each lane the loop below), the largest
   * errors per lane */
  v4 ev[CD_PRED_MAX + 1] = {{0}};
  const v4i sign = {INT64_MIN, INT64_MIN, INT64_MIN, INT64_MIN};
  int f = 0;
  for (; f + 4 <= nf; f += 4) {
    v4 xv, p;
    memcpy(&xv, x + f, sizeof xv);
    p = xv;
    for (int l = 0; l <= CD_PRED_MAX; l++) {
      v4 pl;
      memcpy(&pl, pred[l] + f, sizeof pl);
      const v4 el = xv - pl;
      memcpy(pred[l] + f, &p, sizeof p);
      p += el;
      const v4 ax = (v4)((v4i)el & ~sign);
      const v4i gt = ax > ev[l];
      ev[l] = (v4)(((v4i)ax & gt) | ((v4i)ev[l] & ~gt));
    }
  }
  double e[CD_PRED_MAX + 1];
  for (int l = 0; l <= CD_PRED_MAX; l++) {
    e[l] = 0;
    for (int i = 0; i < 4; i++) e[l] = ev[l][i] > e[l] ? ev[l][i] : e[l];
  }
  for (; f < nf; f++) {
    double p = x[f];
    for (int l = 0; l <= CD_PRED_MAX; l++) {
      const double el = x[f] - pred[l][f];
      pred[l][f] = p;
      p += el;
      const double ax = fabs(el);
      e[l] = ax > e[l] ? ax : e[l];
    }
  }
  int best = 0;
  for (int k = 1; k <= kmax; k++)
    if (e[k] < e[best]) best = k;
  return best == kmax && kmax < CD_PRED_MAX ? kmax + 1 : best;
}

/* Iteration matrix J = A_FF + gamma h C_FF + beta h^2 K_FF with A at the
 * positions of d->kin, factorised and inverted (J^-1 = L^-T L^-1, so that
 * each correction is one product); A_KF (driven rows) kept
 * for the driving forces. K and C are the supports' linearised
 * stiffness and damping: they only make the iteration converge faster. */
static int iteration_matrix(const cd_model *m, cd_data *d, const double *q, double gh, double bh2) {
  const int n = m->nfree, nq = m->nq, ld = CD_LD(n);
  const int *restrict fq = m->free_q;
  double *restrict J = d->J;
  cd_eval_mass(m, d, q);
  /* J with rows ld long (zeros past n), both triangles from the entries
   * of the lower one (i >= j): cd_chol_inverse reads the upper triangle,
   * and A, C, K need not be bitwise symmetric */
  for (int i = 0; i < n; i++) {
    for (int j = 0; j <= i; j++) {
      const int ab = nq * fq[i] + fq[j];
      J[ld * i + j] = J[ld * j + i] = d->A[ab] + gh * d->Csde[ab] + bh2 * d->Ksde[ab];
    }
    for (int j = n; j < ld; j++) J[ld * i + j] = 0;
  }
  for (int k = 0; k < m->ndrive; k++)
    for (int j = 0; j < n; j++) d->AKF[m->ndrive * j + k] = d->A[nq * m->drive_q[k] + fq[j]];
  return cd_chol_inverse(J, n, ld, d->Jx, d->Jinv);
}

/* y_j = sum_g Mt[ld g + j] x_g (j < n, g < ng), each sum from 0 in the
 * order of g: the dot product of x with row j of M = Mt^T, bitwise, four
 * rows at a time (the same operations in the same order side by side;
 * GCC/clang vector extension, AVX2 where there is one). */
static inline __attribute__((always_inline)) void rows_dot(int n, int ng, const double *restrict Mt,
                                                           int ld, const double *restrict x,
                                                           double *restrict y) {
  int j = 0;
  for (; j + 4 <= n; j += 4) {
    v4 s0 = {0, 0, 0, 0};
    for (int g = 0; g < ng; g++) {
      v4 m0;
      memcpy(&m0, Mt + ld * g + j, sizeof m0);
      s0 += m0 * x[g];
    }
    memcpy(y + j, &s0, sizeof s0);
  }
  for (; j < n; j++) {
    double s0 = 0;
    for (int g = 0; g < ng; g++) s0 += Mt[ld * g + j] * x[g];
    y[j] = s0;
  }
}

/* The driving forces P_k = tau_K(k) + (A_KF da)_k as in cd_drive_forces
 * (A_KF kept by columns, d->AKF nfree x ndrive). */
static inline __attribute__((always_inline)) void
drive_forces(const cd_model *m, cd_data *d, const double *tau, const double *da) {
  const int nd = m->ndrive, *restrict dq = m->drive_q;
  double *restrict P = d->P;
  rows_dot(nd, m->nfree, d->AKF, nd, da, P);
  for (int k = 0; k < nd; k++) P[k] = tau[dq[k]] + P[k];
}

/* The parts of q_{n+1}, q'_{n+1} known at t_n (qs, qds) and the
 * accelerations a = q''_n to start from (every vector n long, no two the
 * same). */
static void newmark_start(int n, double h, double beta, double gamma, const double *restrict q0,
                          const double *restrict qd0, const double *restrict qdd0,
                          double *restrict qs, double *restrict qds, double *restrict a) {
  for (int i = 0; i < n; i++) {
    qs[i] = q0[i] + h * qd0[i] + h * h * (0.5 - beta) * qdd0[i];
    qds[i] = qd0[i] + h * (1 - gamma) * qdd0[i];
    a[i] = qdd0[i];
  }
}

/* The state q = qs + beta h^2 a, q' = qds + gamma h a of the accelerations a. */
static void newmark_state(int n, const double *restrict qs, const double *restrict qds, double bh2,
                          double gh, const double *restrict a, double *restrict q,
                          double *restrict qd) {
  for (int i = 0; i < n; i++) {
    q[i] = qs[i] + bh2 * a[i];
    qd[i] = qds[i] + gh * a[i];
  }
}

/* sum_i (q_i + q'_i), four lanes of partial sums (the order of the terms
 * does not matter: only whether the sum is finite is asked). */
static inline __attribute__((always_inline)) double state_sum(int n, const double *restrict q,
                                                              const double *restrict qd) {
  v4 s = {0, 0, 0, 0};
  int i = 0;
  for (; i + 4 <= n; i += 4) {
    v4 x, y;
    memcpy(&x, q + i, sizeof x);
    memcpy(&y, qd + i, sizeof y);
    s += x + y;
  }
  double t = (s[0] + s[1]) + (s[2] + s[3]);
  for (; i < n; i++) t += q[i] + qd[i];
  return t;
}

/* Advances d from d->t to t1. d->qdd holds the accelerations at the start of
 * the step (after any jump); the drives' accelerations at the end are the
 * profile's values just before t1 (eq. 10.2). */
CD_HOT cd_status cd_newmark_step(const cd_model *m, cd_data *d, double t1, cd_failure *fail) {
  const cd_spec *s = &m->spec;
  const int nq = m->nq, nf = m->nfree;
  const double h = t1 - d->t, beta = s->beta, gamma = s->gamma;
  const int hht = s->method == CD_METHOD_HHT;
  const double alpha = hht ? s->alpha : 0;
  double *qs = d->ws[CD_WS_NM_QS], *qds = d->ws[CD_WS_NM_QDS], *a = d->ws[CD_WS_NM_A];
  double *q = d->ws[CD_WS_NM_Q], *qd = d->ws[CD_WS_NM_QD], *tau = d->ws[CD_WS_NM_TAU];
  double *fo_n = d->ws[CD_WS_NM_FON], *fo = d->ws[CD_WS_NM_FO];
  if (hht) cd_eval_rest(m, d, d->q, d->qd, fo_n);
  if (fabs(h - d->h_last) > 1e-9 * h) d->nhist = d->pred_order = 0;
  /* Newmark predictor: the parts of q_{n+1}, q'_{n+1} known at t_n */
  newmark_start(nq, h, beta, gamma, d->q, d->qd, d->qdd, qs, qds, a);
  /* the first iterate of a: the accelerations extrapolated from the last
   * steps (a better start saves iterations; the converged answer is the
   * same) */
  if (d->nhist == 0) {
    /* (re)start the history from the current accelerations */
    for (int l = 0; l <= CD_PRED_MAX; l++) memset(d->pred[l], 0, sizeof(double) * nq);
    for (int f = 0; f < nf; f++) d->pred[0][f] = d->qdd[m->free_q[f]];
  }
  if (d->pred_order > d->nhist) d->pred_order = d->nhist;
  predict(m, d, d->pred_order, a);
  for (int k = 0; k < m->ndrive; k++) {
    if (!(t1 > d->acc_lo[k] && t1 <= d->acc_hi[k]))
      d->acc[k] =
          cd_profile_acc_before(m->profile[m->drive_q[k]], t1, &d->acc_lo[k], &d->acc_hi[k]);
    a[m->drive_q[k]] = d->acc[k];
  }
  const double bh2 = beta * h * h, gh = gamma * h;
  /* the iteration matrix at the predicted state (the first iterate), kept
   * for some steps; formed afresh when the predictor has no history (after
   * an acceleration jump or a change of step size: a poorer first iterate,
   * and J depends on h), and after a step that needed many iterations
   * unless J is only a few steps old (then a fresh one would not help: the
   * first iterate was poor, not J). A mass matrix costs about two
   * evaluations of the equations of motion for the reference crane; a J
   * older than about 24 steps costs second iterations (the predictor
   * extrapolates the accepted accelerations' distance from the fixed
   * point) */
  const int refresh = !d->J_valid || d->J_age >= J_MAX_AGE ||
                      (d->iter_last > J_MAX_ITER && d->J_age > 4) || d->nhist == 0;
  d->J_age++;
  double *corr = d->ws[CD_WS_NM_CORR];
  int it, worst = -1;
  double dmax = 0;
  for (it = 1; it <= s->max_iter; it++) {
    /* corrector: the residual of the equations of motion at the state
     * the current iterate a gives */
    newmark_state(nq, qs, qds, bh2, gh, a, q, qd);
    cd_eval_tau(m, d, q, qd, a, tau); /* sets every entry of tau */
    if (it == 1 && refresh) {
      if (iteration_matrix(m, d, q, gh, bh2) != 0) {
        fail->status = CD_ENAN;
        fail->t = t1;
        snprintf(fail->message, sizeof fail->message,
                 "iteration matrix not positive definite at t = %.6g s", t1);
        return CD_ENAN;
      }
      d->J_valid = 1;
      d->J_age = 1;
    }
    if (hht) {
      /* M a + (1 + alpha) f(n+1) - alpha f(n) = 0, f the non-inertial part */
      cd_eval_rest(m, d, q, qd, fo);
      for (int f = 0; f < nf; f++) {
        const int i = m->free_q[f];
        tau[i] += alpha * (fo[i] - fo_n[i]);
      }
    }
    double *r = d->ws[CD_WS_NM_R];
    /* corr = -J^-1 r (J^-1 symmetric: its rows are its columns; a sum of
     * products with -r_g is the difference of those with r_g) */
    for (int f = 0; f < nf; f++) r[f] = -tau[m->free_q[f]];
    rows_dot(nf, nf, d->Jinv, CD_LD(nf), r, corr);
    dmax = 0;
    for (int f = 0; f < nf; f++) {
      const double c = corr[f], ac = fabs(c);
      const int i = m->free_q[f];
      a[i] += c;
      if (!(ac <= dmax)) dmax = ac, worst = i;
    }
    if (!isfinite(dmax)) break;
    if (dmax <= s->tol) break;
  }
  if (!isfinite(dmax) || it > s->max_iter) {
    fail->status = isfinite(dmax) ? CD_ENOCONV : CD_ENAN;
    fail->t = t1;
    fail->coord = worst;
    const char *name = worst >= 0 ? m->coord_name[worst] : "-";
    if (isfinite(dmax))
      snprintf(fail->message, sizeof fail->message,
               "Newmark iteration did not converge in %d iterations at t = %.6g s "
               "(coordinate %s, last correction %.3g)",
               s->max_iter, t1, name, dmax);
    else
      snprintf(fail->message, sizeof fail->message,
               "state became non-finite at t = %.6g s (coordinate %s)", t1, name);
    return fail->status;
  }
  /* the driving forces (Lagrange multipliers) from the driven rows of the
   * last evaluation, which lacks the last correction */
  drive_forces(m, d, tau, corr);
  d->pred_order = push_history(m, d, a, d->nhist);
  newmark_state(nq, qs, qds, bh2, gh, a, d->q, d->qd);
  memcpy(d->qdd, a, sizeof(double) * nq);
  if (d->nhist < CD_PRED_MAX) d->nhist++;
  d->h_last = h;
  d->t = t1;
  d->iter_total += it;
  d->iter_last = it;
  d->steps++;
  if (it > d->iter_max) d->iter_max = it;
  /* a non-finite coordinate makes the sum of the accepted state
   * non-finite in any order of the terms (an overflowing sum of finite
   * ones too: then the search finds none) */
  if (!isfinite(state_sum(nq, d->q, d->qd)))
    for (int i = 0; i < nq; i++)
      if (!isfinite(d->q[i]) || !isfinite(d->qd[i])) {
        fail->status = CD_ENAN;
        fail->t = t1;
        fail->coord = i;
        snprintf(fail->message, sizeof fail->message,
                 "state became non-finite at t = %.6g s (coordinate %s)", t1, m->coord_name[i]);
        return CD_ENAN;
      }
  return CD_OK;
}
