/* The result: allocation, one output sample (state, points, drive and
 * support forces, energies) and the running summary. */
#include "model.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Sets the counts of r's series (columns of the pose, points, drives,
 * SDEs) and its drive links to m's; r is sized for m's drives
 * (cd_result_init); allocates nothing. */
void cd_result_shape(const cd_model *m, cd_result *r) {
  r->nfull = m->nfull;
  r->npoint = m->npoint;
  r->ndrive = m->ndrive;
  r->nsde = m->rigid ? 0 : m->spec.nsde;
  for (int k = 0; k < m->ndrive; k++) r->drive_link[k] = m->drive_link[k];
}

/* Sizes r for m (cd_result_init) and allocates every series for n samples
 * (r->n stays 0 until filled); 0 ok, -1 out of memory. */
int cd_result_alloc_series(const cd_model *m, cd_result *r, int n, int max_events) {
  if (cd_result_init(r, m->ndrive, m->spec.nsde, m->npoint, max_events) != 0) return -1;
  cd_result_shape(m, r);
  r->t = calloc(n, sizeof(double));
  r->q = calloc((size_t)n * m->nfull, sizeof(double));
  r->qd = calloc((size_t)n * m->nfull, sizeof(double));
  r->points = calloc((size_t)n * (m->npoint ? m->npoint : 1) * 3, sizeof(double));
  r->P = calloc((size_t)n * (m->ndrive ? m->ndrive : 1), sizeof(double));
  r->sde = calloc((size_t)n * (r->nsde ? r->nsde : 1) * 3, sizeof(double));
  r->energy = calloc((size_t)n * CD_NENERGY, sizeof(double));
  return r->t && r->q && r->qd && r->points && r->P && r->sde && r->energy ? 0 : -1;
}

/* Running peak of |v| and running range of v. */
static void peak_update(cd_peak *p, double v, double t) {
  if (fabs(v) > fabs(p->peak)) p->peak = v, p->t = t;
}
static void range_update(cd_range *g, double v, double t) {
  if (v < g->min) g->min = v, g->t_min = t;
  if (v > g->max) g->max = v, g->t_max = t;
}

/* The support element forces of the last evaluation (d->fel) into per-SDE
 * x/y/z slots (absent elements 0), and the sample ranges g (the summary's
 * sde, by slot) of the present ones at time t. */
static void sde_slots(const cd_model *m, const cd_data *d, double *out, cd_range *g, double t) {
  for (int sl = 0; sl < 3 * m->spec.nsde; sl++) {
    const int e = m->slot_el[sl];
    if (e < 0) {
      out[sl] = 0;
      continue;
    }
    const double v = d->fel[e];
    out[sl] = v;
    range_update(&g[sl], v, t);
  }
}

/* Base tilt: angle between the base's z axis (third column of the base
 * rotation L of k) and the vertical of {O}. */
static double base_tilt(const cd_model *m, const cd_kin *k) {
  if (m->rigid) return 0;
  const double *L = k->L;
  const double n = sqrt(L[2] * L[2] + L[5] * L[5] + L[8] * L[8]);
  const double c = L[8] / n;
  return acos(c > 1 ? 1 : !(c >= -1) ? -1 : c); /* fmin(1, fmax(-1, c)) */
}

/* Kinetic energy sum_p 1/2 tr(B'_p H_p B'_p^T) from the frame rates of k:
 * each row x of B'_p gives x H_p x^T, H_p symmetric (the diagonal and
 * twice the upper triangle). */
static double kinetic_energy(const cd_model *m, const cd_kin *k) {
  double T = 0;
  for (int p = 0; p < m->nlink; p++) {
    const double *X = k->Bd[p], *H = m->H[p];
    for (int a = 0; a < 3; a++) {
      const double *x = X + 4 * a;
      const double diag =
          H[0] * x[0] * x[0] + H[5] * x[1] * x[1] + H[10] * x[2] * x[2] + H[15] * x[3] * x[3];
      const double off = x[0] * (H[1] * x[1] + H[2] * x[2] + H[3] * x[3]) +
                         x[1] * (H[6] * x[2] + H[7] * x[3]) + x[2] * H[11] * x[3];
      T += diag + 2 * off;
    }
  }
  return 0.5 * T;
}

/* Records sample j at the current state of d: the points and energies from
 * the frames at that state, the support forces and the spring potential
 * from the last evaluation (d->fel: the step's last corrector iterate,
 * which differs from the accepted state by beta h^2 and gamma h times the
 * last correction, at most tol; or the re-solve at that very state after a
 * jump and at t = 0). */
void cd_sample_record(const cd_model *m, cd_data *d, cd_result *r, int j) {
  /* the full pose and rates (a rigid base's rates 0) into the series */
  double *qf = r->q + (size_t)j * m->nfull, *qdf = r->qd + (size_t)j * m->nfull;
  cd_model_full_pose(m, d->q, qf);
  if (m->rigid)
    memset(qdf, 0, 6 * sizeof(double));
  else
    memcpy(qdf, d->qd, 6 * sizeof(double));
  memcpy(qdf + 6, d->qd + m->nb, m->nchain * sizeof(double));
  r->t[j] = d->t;
  /* the frames and the kinetic energy: with the link motions in their own
   * frames for an orthogonal base rotation, else from the frame rates */
  double T, Vg;
  if (m->small) {
    cd_kin_rates(m, d->q, d->qd, &d->kin);
    T = kinetic_energy(m, &d->kin);
    Vg = cd_dyn_gravity_energy(m, &d->kin);
  } else {
    T = cd_kin_frames_kinetic(m, qf, d->qd, &d->kin, &Vg);
  }
  for (int k = 0; k < m->npoint; k++) {
    const double *B = d->kin.B[m->point_link[k]], *x = m->point_at[k];
    double *o = r->points + ((size_t)j * m->npoint + k) * 3;
    for (int i = 0; i < 3; i++)
      o[i] = B[F(i, 0)] * x[0] + B[F(i, 1)] * x[1] + B[F(i, 2)] * x[2] + B[F(i, 3)];
  }
  memcpy(r->P + (size_t)j * m->ndrive, d->P, m->ndrive * sizeof(double));
  const double Vs = d->v_spring;
  cd_summary *s = &r->summary;
  if (r->nsde) sde_slots(m, d, r->sde + (size_t)j * r->nsde * 3, &s->sde[0][0], d->t);
  double *e = r->energy + (size_t)j * CD_NENERGY;
  e[CD_E_KINETIC] = T;
  e[CD_E_GRAVITY] = Vg;
  e[CD_E_SPRING] = Vs;
  e[CD_E_DISSIPATED] = d->e_diss;
  e[CD_E_WORK] = d->e_work;
  e[CD_E_BALANCE] = T + e[CD_E_GRAVITY] + Vs + d->e_diss - d->e_work;
  for (int k = 0; k < m->ndrive; k++) peak_update(&s->drive[k], d->P[k], d->t);
  const double tilt = base_tilt(m, &d->kin);
  if (tilt > s->max_tilt) s->max_tilt = tilt, s->t_max_tilt = d->t;
  for (int k = 0; k < m->npoint; k++) {
    const double *p0 = r->points + (size_t)k * 3, *p = r->points + ((size_t)j * m->npoint + k) * 3;
    const double dx = p[0] - p0[0], dy = p[1] - p0[1], dz = p[2] - p0[2];
    const double dist = sqrt(dx * dx + dy * dy + dz * dz);
    if (dist > s->point_excursion[k]) s->point_excursion[k] = dist; /* fmax: NaN left out */
  }
  const double db = fabs(e[CD_E_BALANCE] - r->energy[CD_E_BALANCE]);
  s->energy_balance_error = fmax(s->energy_balance_error, db);
  r->n = j + 1;
}

/* The step ranges of the support elements at the forces of the last
 * evaluation: element e's is sde_step[sde][axis], copied by element into
 * lo, hi (d->rng_lo, d->rng_hi) and compared with fel (ne elements: a
 * constant in the copy for twelve, four supports with x, y and z). */
static inline __attribute__((always_inline)) void ranges_of(const cd_model *m, cd_summary *s,
                                                            const double *fel, double *lo,
                                                            double *hi, int ne, double t) {
  for (int e = 0; e < ne; e++) {
    const double v = fel[e];
    if (v < lo[e]) {
      cd_range *g = &s->sde_step[m->el[e].sde][m->el[e].axis];
      lo[e] = g->min = v, g->t_min = t;
    }
    if (v > hi[e]) {
      cd_range *g = &s->sde_step[m->el[e].sde][m->el[e].axis];
      hi[e] = g->max = v, g->t_max = t;
    }
  }
}

static void step_ranges(const cd_model *m, cd_data *d, cd_result *r) {
  cd_summary *s = &r->summary;
  const int ne = m->nel;
  double *lo = d->rng_lo, *hi = d->rng_hi;
  if (r->n == 0) /* the copies from the summary's at the run's first call */
    for (int e = 0; e < ne; e++) {
      const cd_range *g = &s->sde_step[m->el[e].sde][m->el[e].axis];
      lo[e] = g->min, hi[e] = g->max;
    }
  if (ne == 12)
    ranges_of(m, s, d->fel, lo, hi, 12, d->t);
  else
    ranges_of(m, s, d->fel, lo, hi, ne, d->t);
}

/* Updates the step peaks with the current state of d (called after every
 * step and after every re-solve at a jump), reusing the support forces and
 * the base rotation of the last evaluation (see cd_sample_record). Also
 * refreshes d->p_diss and d->p_work, the powers at this state. */
void cd_summary_step(const cd_model *m, cd_data *d, cd_result *r) {
  const double t = d->t, *P = d->P, *qd = d->qd;
  const int *dq = m->drive_q;
  cd_peak *pk = r->summary.drive_step;
  double pw = 0;
  for (int k = 0; k < m->ndrive; k++) {
    const double v = P[k];
    pw += v * qd[dq[k]];
    peak_update(&pk[k], v, t);
  }
  d->p_work = pw;
  d->p_diss = d->p_diss_eval;
  if (m->rigid) return;
  step_ranges(m, d, r);
  cd_stability_step(m, d, r, d->fel);
}
