/* The forward evaluation of the equations of motion (eq. 10): the
 * generalised forces at a state, the accelerations and the driving forces
 * (the Lagrange multipliers P of the drives) that make them balance.
 * Shared by the static equilibrium, the Newmark step and the re-solves at
 * the start and at acceleration jumps. */
#include "model.h"

#include <string.h>

/* tau = every generalised force at (q, q', q''), each entry set (the
 * dynamics stage assigns all nq, the supports add theirs): from the kinetic energy
 * trace d/dt dT/dq' - dT/dq = sum_p tr(dB_p/dq H_p B''_p^T) (inertia and
 * velocity terms), gravity folded into B'' (cd_kin_motion), the SDE forces
 * of the supports and the joint springs (cd_supports_forces). With an
 * orthogonal base rotation (large angles) the same forces come from the
 * recursive Newton-Euler form (cd_dyn_recursive), else from the trace
 * (cd_kin_motion, cd_dyn_forces). d->kin keeps the base rotation and the
 * joints' sines and cosines, d->fel, d->v_spring, d->p_diss_eval the
 * supports' element forces, potential and dissipated power: the step's
 * summary and the samples reuse them rather than computing them again. */
void cd_eval_tau(const cd_model *m, cd_data *d, const double *q, const double *qd,
                 const double *qdd, double *tau) {
  if (m->small) {
    cd_kin_motion(m, q, qd, qdd, 1, &d->kin);
    cd_dyn_forces(m, &d->kin, tau);
    cd_supports_forces(m, q, qd, &d->kin, tau, d->fel, &d->v_spring, &d->p_diss_eval);
  } else {
    cd_dyn_recursive(m, q, qd, qdd, &d->kin, tau);
    cd_supports_rotation(m, q, qd, &d->kin, tau, d->fel, &d->v_spring, &d->p_diss_eval);
  }
}

/* The mass matrix A(q) into d->A: composite bodies for an orthogonal base
 * rotation (cd_dyn_mass_recursive), else the frames at q, then the trace
 * form (cd_dyn_mass). */
void cd_eval_mass(const cd_model *m, cd_data *d, const double *q) {
  if (!m->small) {
    cd_dyn_mass_recursive(m, q, &d->kin, d->A);
    return;
  }
  double *qf = d->kin.qf;
  cd_model_full_pose(m, q, qf);
  cd_kin_frames(m, qf, &d->kin);
  cd_dyn_mass(m, &d->kin, d->A);
}

/* fo = the non-inertial generalised forces at (q, q'): velocity terms,
 * gravity and supports (cd_eval_tau with q'' = 0; HHT weights them). */
void cd_eval_rest(const cd_model *m, cd_data *d, const double *q, const double *qd, double *fo) {
  memset(fo, 0, sizeof(double) * m->nq);
  cd_eval_tau(m, d, q, qd, d->zero, fo);
}

/* The driving forces, the Lagrange multipliers of the drives: the driven
 * rows K of A q'' + h + g + (supports) = D P (eq. 10.2). tau holds those
 * rows evaluated with free accelerations that are off by da (nfree) from
 * the accepted ones, A_KF (ndrive x nfree) the mass matrix's driven rows,
 * so P_k = tau_K(k) + (A_KF da)_k. */
void cd_drive_forces(const cd_model *m, const double *tau, const double *AKF, const double *da,
                     double *P) {
  const int nf = m->nfree;
  for (int k = 0; k < m->ndrive; k++) {
    double p = tau[m->drive_q[k]];
    for (int f = 0; f < nf; f++) p += AKF[nf * k + f] * da[f];
    P[k] = p;
  }
}

/* Accelerations and driving forces at the state of d, with the drives'
 * accelerations at time t (side < 0: just before a jump, else just after):
 * the free rows A_FF q''_F = -(tau with q''_F = 0)_F, then P from the
 * driven rows (eq. 10). Uses its own workspace (d->Aff, d->Akf): Newmark's
 * iteration matrix is left as it is. The accelerations may jump here, so
 * the Newmark predictor restarts its history. */
void cd_solve_acc(const cd_model *m, cd_data *d, double t, int side) {
  const int nq = m->nq, nf = m->nfree;
  double *tau = d->ws[CD_WS_EV_TAU], x, v;
  memset(tau, 0, sizeof(double) * nq);
  for (int i = 0; i < nq; i++) d->qdd[i] = 0;
  for (int k = 0; k < m->ndrive; k++)
    cd_profile_eval(m->profile[m->drive_q[k]], t, side, &x, &v, &d->qdd[m->drive_q[k]]);
  cd_eval_tau(m, d, d->q, d->qd, d->qdd, tau);
  cd_eval_mass(m, d, d->q);
  double *acc = d->ws[CD_WS_EV_ACC];
  for (int i = 0; i < nf; i++) {
    acc[i] = -tau[m->free_q[i]];
    for (int j = 0; j < nf; j++) d->Aff[nf * i + j] = d->A[nq * m->free_q[i] + m->free_q[j]];
  }
  for (int k = 0; k < m->ndrive; k++)
    for (int j = 0; j < nf; j++) d->Akf[nf * k + j] = d->A[nq * m->drive_q[k] + m->free_q[j]];
  if (nf > 0 && cd_chol(d->Aff, nf, nf) == 0) cd_chol_solve(d->Aff, nf, nf, acc);
  d->nhist = d->pred_order = 0;
  for (int i = 0; i < nf; i++) d->qdd[m->free_q[i]] = acc[i];
  cd_drive_forces(m, tau, d->Akf, acc, d->P);
}
