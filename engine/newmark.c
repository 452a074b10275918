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

/* four doubles side by side (GCC/clang vector extension), the bits of
 * four, the sign bits */
typedef double v4 __attribute__((vector_size(32)));
typedef long long v4i __attribute__((vector_size(32)));
#define SIGN ((v4i){INT64_MIN, INT64_MIN, INT64_MIN, INT64_MIN})

/* max(x, y) lane by lane for x, y without NaNs (y where they are equal) */
#define VMAX(x, y) ((v4)(((v4i)(x) & ((x) > (y))) | ((v4i)(y) & ~((x) > (y)))))

#if CD_PRED_MAX != 5
#error "push_history reduces six orders' errors"
#endif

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
static inline __attribute__((always_inline)) int push_history(cd_data *d, const double *restrict x,
                                                              int kmax, int ld) {
  double *pred[CD_PRED_MAX + 1];
  for (int l = 0; l <= CD_PRED_MAX; l++) pred[l] = d->pred[l];
  /* four coordinates side by side (x and the table ld long, zeros past
   * the free coordinates: their errors are zeros), the largest errors per
   * lane (of the first block, then of those before and this one) */
  v4 ev[CD_PRED_MAX + 1] = {{0}};
  for (int f = 0; f < ld; f += 4) {
    v4 xv, p;
    memcpy(&xv, x + f, sizeof xv);
    p = xv;
    for (int l = 0; l <= CD_PRED_MAX; l++) {
      v4 pl;
      memcpy(&pl, pred[l] + f, sizeof pl);
      const v4 el = xv - pl;
      memcpy(pred[l] + f, &p, sizeof p);
      p += el;
      const v4 ax = (v4)((v4i)el & ~SIGN);
      ev[l] = f == 0 ? ax : VMAX(ax, ev[l]);
    }
  }
  /* the largest of each ev[l]'s lanes: e[l] = lane l of e03 (l < 4) or of
   * e45 (lanes 0 and 1) */
  const v4 t01 = VMAX(__builtin_shufflevector(ev[0], ev[1], 0, 4, 2, 6),
                      __builtin_shufflevector(ev[0], ev[1], 1, 5, 3, 7));
  const v4 t23 = VMAX(__builtin_shufflevector(ev[2], ev[3], 0, 4, 2, 6),
                      __builtin_shufflevector(ev[2], ev[3], 1, 5, 3, 7));
  const v4 t45 = VMAX(__builtin_shufflevector(ev[4], ev[5], 0, 4, 2, 6),
                      __builtin_shufflevector(ev[4], ev[5], 1, 5, 3, 7));
  const v4 e03 = VMAX(__builtin_shufflevector(t01, t23, 0, 1, 4, 5),
                      __builtin_shufflevector(t01, t23, 2, 3, 6, 7));
  const v4 e45 = VMAX(t45, __builtin_shufflevector(t45, t45, 2, 3, 0, 1));
  const double e[CD_PRED_MAX + 1] = {e03[0], e03[1], e03[2], e03[3], e45[0], e45[1]};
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
  const int *restrict fq = m->free_q, *restrict dq = m->drive_q;
  double *restrict J = d->J, *restrict AKF = d->AKF;
  cd_eval_mass(m, d, q);
  const double *restrict A = d->A, *restrict C = d->Csde, *restrict K = d->Ksde;
  /* J with rows ld long (zeros past n), both triangles from the entries
   * of the lower one (i >= j): cd_chol_inverse reads the upper triangle,
   * and A, C, K need not be bitwise symmetric */
  for (int i = 0; i < n; i++) {
    for (int j = 0; j <= i; j++) {
      const int ab = nq * fq[i] + fq[j];
      J[ld * i + j] = J[ld * j + i] = A[ab] + gh * C[ab] + bh2 * K[ab];
    }
    for (int j = n; j < ld; j++) J[ld * i + j] = 0;
  }
  const int nd = m->ndrive, ldk = CD_LD(nd);
  for (int k = 0; k < nd; k++) {
    const double *restrict Ak = A + (size_t)nq * dq[k];
    for (int j = 0; j < n; j++) AKF[ldk * j + k] = Ak[fq[j]];
  }
  for (int k = nd; k < ldk; k++)
    for (int j = 0; j < n; j++) AKF[ldk * j + k] = 0;
  return cd_chol_inverse(J, n, ld, d->Jx, d->Jinv);
}

/* y = sum_g x_g M_g over the rows M_g = M[ld g .. ld g + ld) (g < ng; ld a
 * multiple of 4), x_g = sg x[ix[g]] (sg = -1 or 1; ix NULL: x[g]): each
 * entry's sum from 0 in the order of g (the product of x with M^T, or with
 * M where M is symmetric), four entries side by side; with up to eight
 * entries (ld a constant where inlined) in registers. */
static inline __attribute__((always_inline)) void rows_sum(int ng, int ld, const double *restrict M,
                                                           double sg, const double *restrict x,
                                                           const int *restrict ix,
                                                           double *restrict y) {
  if (ld <= 8) {
    v4 s0 = {0, 0, 0, 0}, s1 = {0, 0, 0, 0};
    for (int g = 0; g < ng; g++) {
      const double xg = sg * x[ix ? ix[g] : g];
      v4 m0;
      memcpy(&m0, M + ld * g, sizeof m0);
      s0 += m0 * xg;
      if (ld == 8) {
        v4 m1;
        memcpy(&m1, M + ld * g + 4, sizeof m1);
        s1 += m1 * xg;
      }
    }
    if (ld >= 4) memcpy(y, &s0, sizeof s0);
    if (ld == 8) memcpy(y + 4, &s1, sizeof s1);
    return;
  }
  for (int j = 0; j < ld; j++) y[j] = 0;
  for (int g = 0; g < ng; g++) {
    const double xg = sg * x[ix ? ix[g] : g];
    for (int j = 0; j < ld; j += 4) {
      v4 m0, s0;
      memcpy(&m0, M + ld * g + j, sizeof m0);
      memcpy(&s0, y + j, sizeof s0);
      s0 += m0 * xg;
      memcpy(y + j, &s0, sizeof s0);
    }
  }
}

/* The driving forces P_k = tau_K(k) + (A_KF da)_k as in cd_drive_forces
 * (A_KF kept by columns, d->AKF nfree x CD_LD(ndrive), zeros past
 * ndrive; d->P CD_LD(nlink) long). */
static inline __attribute__((always_inline)) void
drive_forces(const cd_model *m, cd_data *d, const double *restrict tau, const double *restrict da) {
  const int nd = m->ndrive, ldk = CD_LD(nd), *restrict dq = m->drive_q;
  double *restrict P = d->P;
  if (ldk == 4)
    rows_sum(m->nfree, 4, d->AKF, 1, da, NULL, P);
  else if (ldk == 8)
    rows_sum(m->nfree, 8, d->AKF, 1, da, NULL, P);
  else
    rows_sum(m->nfree, ldk, d->AKF, 1, da, NULL, P);
  for (int k = 0; k < nd; k++) P[k] = tau[dq[k]] + P[k];
}

/* Newmark's state at the end of the step of the accelerations a: the
 * parts known at t_n, qs = q_n + h q'_n + h^2 (1/2 - beta) q''_n and
 * qds = q'_n + h (1 - gamma) q''_n (with start; else as they are), then
 * q = qs + beta h^2 a, q' = qds + gamma h a. Every vector n long rounded up
 * to whole blocks of four (CD_LD(n); entries past n zeros), no two the
 * same; four entries side by side, the same operations per entry. *sum:
 * the sum of q + q' in four lanes of partial sums (the order of the terms
 * does not matter: only whether it is finite is asked). */
static inline __attribute__((always_inline)) void
newmark_state(int start, int n, double h, double beta, double gamma, const double *restrict q0,
              const double *restrict qd0, const double *restrict qdd0, const double *restrict a,
              double *restrict qs, double *restrict qds, double *restrict q, double *restrict qd,
              v4 *sum) {
  const double c0 = h * h * (0.5 - beta), c1 = h * (1 - gamma), bh2 = beta * h * h, gh = gamma * h;
  v4 t = {0, 0, 0, 0};
  for (int i = 0; i < n; i += 4) {
    v4 s, sd, acc;
    if (start) {
      v4 x, v, acc0;
      memcpy(&x, q0 + i, sizeof x);
      memcpy(&v, qd0 + i, sizeof v);
      memcpy(&acc0, qdd0 + i, sizeof acc0);
      s = x + h * v + c0 * acc0, sd = v + c1 * acc0;
      memcpy(qs + i, &s, sizeof s);
      memcpy(qds + i, &sd, sizeof sd);
    } else {
      memcpy(&s, qs + i, sizeof s);
      memcpy(&sd, qds + i, sizeof sd);
    }
    memcpy(&acc, a + i, sizeof acc);
    const v4 x1 = s + bh2 * acc, v1 = sd + gh * acc;
    memcpy(q + i, &x1, sizeof x1);
    memcpy(qd + i, &v1, sizeof v1);
    t += x1 + v1;
  }
  *sum = t;
}

/* The drives' accelerations just before t1 into d->acc, looked up where
 * t1 is past a drive's segment (acc_lo, acc_hi]; d->acc_span the
 * intersection of the segments. */
static void drive_accelerations(const cd_model *m, cd_data *d, double t1) {
  double lo = -INFINITY, hi = INFINITY;
  for (int k = 0; k < m->ndrive; k++) {
    if (!(t1 > d->acc_lo[k] && t1 <= d->acc_hi[k]))
      d->acc[k] =
          cd_profile_acc_before(m->profile[m->drive_q[k]], t1, &d->acc_lo[k], &d->acc_hi[k]);
    lo = d->acc_lo[k] > lo ? d->acc_lo[k] : lo;
    hi = d->acc_hi[k] < hi ? d->acc_hi[k] : hi;
  }
  d->acc_span[0] = lo, d->acc_span[1] = hi;
}

/* The largest |c_f| of the correction c (the coordinate worst of the
 * first largest; a NaN taken as the largest). */
static double largest(const cd_model *m, const double *c, int *worst) {
  double dmax = 0;
  for (int f = 0; f < m->nfree; f++) {
    const double ac = fabs(c[f]);
    if (!(ac <= dmax)) dmax = ac, *worst = m->free_q[f];
  }
  return dmax;
}

/* corr = -J^-1 tau_F (J^-1 symmetric: its rows are its columns; rows ld
 * long, zeros past n): corr_j = sum_g Jinv_gj (-tau_F(g)), each sum from 0
 * in the order of g, four rows at a time, and the largest |corr_j|
 * (without a NaN; *nan set if there is one). */
static inline __attribute__((always_inline)) double
correction(int n, int ld, const double *restrict Jinv, const int *restrict fq,
           const double *restrict tau, double *restrict corr, int *nan) {
  rows_sum(n, ld, Jinv, -1, tau, fq, corr);
  v4 mx = {0, 0, 0, 0};
  v4i un = {0, 0, 0, 0};
  for (int j = 0; j < ld; j += 4) {
    v4 c;
    memcpy(&c, corr + j, sizeof c);
    mx = VMAX((v4)((v4i)c & ~SIGN), mx);
    un |= c != c;
  }
  *nan = (un[0] | un[1] | un[2] | un[3]) != 0;
  const double m01 = mx[0] > mx[1] ? mx[0] : mx[1], m23 = mx[2] > mx[3] ? mx[2] : mx[3];
  return m01 > m23 ? m01 : m23;
}

/* Advances d from d->t to t1. d->qdd holds the accelerations at the start of
 * the step (after any jump); the drives' accelerations at the end are the
 * profile's values just before t1 (eq. 10.2). */
CD_HOT cd_status cd_newmark_step(const cd_model *m, cd_data *d, double t1, cd_failure *fail) {
  const cd_spec *s = &m->spec;
  const int nq = m->nq, nf = m->nfree, ld = CD_LD(nf);
  const double h = t1 - d->t, beta = s->beta, gamma = s->gamma;
  const int hht = s->method == CD_METHOD_HHT;
  const double alpha = hht ? s->alpha : 0;
  double *restrict qs = d->ws[CD_WS_NM_QS], *restrict qds = d->ws[CD_WS_NM_QDS];
  double *restrict a = d->ws[CD_WS_NM_A], *restrict q = d->ws[CD_WS_NM_Q];
  double *restrict qd = d->ws[CD_WS_NM_QD], *restrict tau = d->ws[CD_WS_NM_TAU];
  double *fo_n = d->ws[CD_WS_NM_FON], *fo = d->ws[CD_WS_NM_FO];
  /* the free entries of a, ld long (zeros past nf) */
  double *restrict af = d->ws[CD_WS_NM_R];
  const double *restrict acc = d->acc;
  const int *restrict fq = m->free_q, *restrict dq = m->drive_q;
  if (hht) cd_eval_rest(m, d, d->q, d->qd, fo_n);
  if (fabs(h - d->h_last) > 1e-9 * h) d->nhist = d->pred_order = 0;
  const double bh2 = beta * h * h, gh = gamma * h;
  /* the first iterate of a: the free accelerations extrapolated from the
   * last steps (a better start saves iterations; the converged answer is
   * the same), the drives' prescribed ones */
  if (d->nhist == 0) {
    /* (re)start the history from the current accelerations */
    for (int l = 0; l <= CD_PRED_MAX; l++) memset(d->pred[l], 0, sizeof(double) * CD_LD(nq));
    for (int f = 0; f < nf; f++) d->pred[0][f] = d->qdd[fq[f]];
    for (int f = nf; f < ld; f++) af[f] = 0;
  }
  if (d->pred_order > d->nhist) d->pred_order = d->nhist;
  const double *restrict pk = d->pred[d->pred_order];
#pragma GCC unroll 4
  for (int f = 0; f < nf; f++) a[fq[f]] = af[f] = pk[f];
  if (!(t1 > d->acc_span[0] && t1 <= d->acc_span[1])) drive_accelerations(m, d, t1);
#pragma GCC unroll 4
  for (int k = 0; k < m->ndrive; k++) a[dq[k]] = acc[k];
  /* Newmark predictor: the state of the first iterate */
  v4 sum;
  newmark_state(1, nq, h, beta, gamma, d->q, d->qd, d->qdd, a, qs, qds, q, qd, &sum);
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
  double *restrict corr = d->ws[CD_WS_NM_CORR];
  int it, worst = -1;
  double dmax = 0;
  for (it = 1; it <= s->max_iter; it++) {
    /* corrector: the residual of the equations of motion at the state
     * the current iterate a gives */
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
    int nan;
    /* (rows of one or two blocks with their loops unrolled: most cranes) */
    if (ld == 8)
      dmax = correction(nf, 8, d->Jinv, fq, tau, corr, &nan);
    else if (ld == 4)
      dmax = correction(nf, 4, d->Jinv, fq, tau, corr, &nan);
    else
      dmax = correction(nf, ld, d->Jinv, fq, tau, corr, &nan);
    if (nan) dmax = largest(m, corr, &worst);
      /* the next iterate and its state */
#pragma GCC unroll 4
    for (int f = 0; f < nf; f++) a[fq[f]] = af[f] += corr[f];
    newmark_state(0, nq, h, beta, gamma, NULL, NULL, NULL, a, qs, qds, q, qd, &sum);
    if (!isfinite(dmax)) break;
    if (dmax <= s->tol) break;
  }
  if (!isfinite(dmax) || it > s->max_iter) {
    largest(m, corr, &worst);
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
  d->pred_order = push_history(d, af, d->nhist, ld);
  /* the accepted state: the last iterate's (the scratch vectors and the
   * state trade places) */
  d->ws[CD_WS_NM_Q] = d->q, d->ws[CD_WS_NM_QD] = d->qd, d->ws[CD_WS_NM_A] = d->qdd;
  d->q = q, d->qd = qd, d->qdd = a;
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
  if (!isfinite((sum[0] + sum[1]) + (sum[2] + sum[3])))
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
