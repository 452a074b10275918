/* Tipping: how much of the static support load is left during the
 * manoeuvre, the restoring moment about the line through the two most
 * loaded supports, and the lift-off / touch-down events of unilateral
 * elements. Called with the support forces after every step. */
#include "model.h"

#include <math.h>

/* The restoring moment about the line through supports a and b. With P
 * the top two rows l0, l1 of the base rotation L and p_k the base point of
 * SDE k's z element (m->sde_z), support k stands at (x, y) + P p_k in {O},
 * so its distance from the line is |(P e_k) x (P e)| / |P e| with e_k =
 * p_k - p_a, e = p_b - p_a, and (P e_k) x (P e) = (l0 x l1) . (e_k x e)
 * (Binet-Cauchy): c_k = e_k x e depends on the pair only, the pose enters
 * through l0 x l1. The stab layout: Fz, Fz0, W0 = max(-Fz0, 0) (n each),
 * e (3), then c_k of the other supports d->stab_other[i] (3 each). */
static void line_constants(const cd_model *m, cd_data *d, int a, int b) {
  const int n = m->spec.nsde;
  double *e = d->stab + 3 * n, (*c)[3] = (double(*)[3])(d->stab + 3 * n + 3);
  const double *pa = m->sde_z[a], *pb = m->sde_z[b];
  for (int i = 0; i < 3; i++) e[i] = pb[i] - pa[i];
  int no = 0;
  for (int k = 0; k < n; k++) {
    if (k == a || k == b) continue;
    const double *pk = m->sde_z[k];
    const double x[3] = {pk[0] - pa[0], pk[1] - pa[1], pk[2] - pa[2]};
    c[no][0] = x[1] * e[2] - x[2] * e[1];
    c[no][1] = x[2] * e[0] - x[0] * e[2];
    c[no][2] = x[0] * e[1] - x[1] * e[0];
    d->stab_other[no++] = k;
  }
  d->stab_a = a, d->stab_b = b;
}

/* The ratio M / M0 of the moments about the line through supports a and b
 * of the reactions -F (F the reported z forces, compression negative) of
 * all the other supports, for the current Fz and the static Fz0 (the same
 * distances; their common 1 / |P e| cancels), into *ratio when M0 > 0 (and
 * the line has a length): 1 if so, else 0. L the base rotation. */
static inline __attribute__((always_inline)) int
moment_ratio(const cd_model *m, cd_data *d, int n, const double *L, int a, int b, double *ratio) {
  if (a != d->stab_a || b != d->stab_b) line_constants(m, d, a, b); /* seldom */
  const double *Fz = d->stab, *W0 = d->stab + 2 * n, *e = d->stab + 3 * n;
  const double(*c)[3] = (const double(*)[3])(d->stab + 3 * n + 3);
  const double ux = L[0] * e[0] + L[1] * e[1] + L[2] * e[2];
  const double uy = L[3] * e[0] + L[4] * e[1] + L[5] * e[2];
  if (!(ux * ux + uy * uy > 0)) return 0;
  const double nz[3] = {L[1] * L[5] - L[2] * L[4], L[2] * L[3] - L[0] * L[5],
                        L[0] * L[4] - L[1] * L[3]}; /* l0 x l1 */
  double s = 0, s0 = 0;
  for (int i = 0; i < n - 2; i++) {
    const int k = d->stab_other[i];
    const double dist = fabs(nz[0] * c[i][0] + nz[1] * c[i][1] + nz[2] * c[i][2]);
    s += (-Fz[k] > 0 ? -Fz[k] : 0) * dist;
    s0 += W0[k] * dist;
  }
  if (!(s0 > 0)) return 0;
  *ratio = s / s0;
  return 1;
}

/* The z forces Fz of the supports at the run's first call (r->n == 0:
 * also the rest forces Fz0 and the figures' starting values) and the rest
 * forces of sample 0 (r->sde) at the next. */
static void rest_forces(const cd_model *m, cd_data *d, cd_result *r, const double *fel) {
  const int n = m->spec.nsde;
  cd_summary *s = &r->summary;
  double *Fz = d->stab, *Fz0 = d->stab + n, *W0 = d->stab + 2 * n;
  if (r->n == 0) {
    for (int k = 0; k < n; k++) {
      const int ez = m->slot_el[3 * k + 2];
      Fz0[k] = Fz[k] = ez >= 0 ? fel[ez] : 0;
    }
    d->stab_rest = 0, d->stab_a = d->stab_b = -1;
    s->min_load_share = s->tipping_ratio = 1;
    for (int k = 0; k < n; k++) s->sde_min_ratio[k] = 1;
    /* a unilateral support already off the ground at rest: tipped */
    for (int e = 0; e < m->nel; e++)
      if (m->el[e].unilateral && m->el[e].axis == 2 && !(Fz[m->el[e].sde] < 0)) {
        s->min_load_share = s->sde_min_ratio[m->el[e].sde] = 0;
        s->tipping_flag = 1;
      }
  } else {
    for (int k = 0; k < n; k++) Fz0[k] = r->sde[3 * k + 2];
    d->stab_rest = 1;
  }
  for (int k = 0; k < n; k++) W0[k] = -Fz0[k] > 0 ? -Fz0[k] : 0;
}

/* The load shares and the tipping ratio at the z forces of fel for n
 * supports (n a constant in the copy for four, the usual outriggers). */
static inline __attribute__((always_inline)) void shares(const cd_model *m, cd_data *d,
                                                         cd_result *r, const double *fel, int n) {
  cd_summary *s = &r->summary;
  double *Fz = d->stab;
  const double *Fz0 = d->stab + n, t = d->t;
  double share = s->min_load_share, *ratio_k = s->sde_min_ratio;
  int a = -1, b = -1; /* the two most loaded supports, Fz[a] = fa, Fz[b] = fb */
  double fa = 0, fb = 0;
  for (int k = 0; k < n; k++) {
    const int ez = m->slot_el[3 * k + 2];
    const double f = ez >= 0 ? fel[ez] : 0, f0 = Fz0[k];
    Fz[k] = f;
    if (f0 < 0) { /* carries something at rest */
      const double ratio = f / f0;
      /* share <= ratio_k[k] (the smallest of them, both from 1 or 0 at the
       * first call): a new share is a new ratio_k[k] */
      if (ratio < ratio_k[k]) {
        ratio_k[k] = ratio, s->t_sde_min_ratio[k] = t;
        if (ratio < share) share = ratio, s->t_min_load_share = t;
      }
    }
    if (a < 0 || f < fa)
      b = a, fb = fa, a = k, fa = f;
    else if (b < 0 || f < fb)
      b = k, fb = f;
  }
  s->min_load_share = share;
  double ratio;
  if (n >= 3 && moment_ratio(m, d, n, d->kin.L, a, b, &ratio) && ratio < s->tipping_ratio)
    s->tipping_ratio = ratio, s->t_tipping_ratio = t;
}

/* fel: the force of every support element and d->kin.L the base rotation,
 * both of the last evaluation (cd_eval_tau). The static forces are those of
 * sample 0 (r->sde, recorded at t = 0 after the first call, from the same
 * fel). */
void cd_stability_step(const cd_model *m, cd_data *d, cd_result *r, const double *fel) {
  const int n = m->spec.nsde;
  cd_summary *s = &r->summary;
  if (n == 0) return;
  if (r->n == 0 || !d->stab_rest) rest_forces(m, d, r, fel); /* the first two calls */
  if (n == 4)
    shares(m, d, r, fel, 4);
  else
    shares(m, d, r, fel, n);
  /* contact changes of unilateral elements */
  for (int u = 0; u < m->nuni; u++) {
    const int e = m->uni_el[u], k = m->el[e].sde, ax = m->el[e].axis;
    const char contact = fel[e] < 0;
    if (r->n > 0 && contact != d->contact[e]) {
      if (r->nevent < r->max_events)
        r->event[r->nevent++] = (cd_event){.t = d->t, .sde = k, .axis = ax, .liftoff = !contact};
      else
        r->nevent_dropped++;
    }
    d->contact[e] = contact;
  }
  if (s->min_load_share < CD_TIPPING_WARN || s->tipping_ratio < CD_TIPPING_WARN || r->nevent > 0)
    s->tipping_flag = 1;
}
