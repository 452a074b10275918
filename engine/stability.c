/* Tipping: how much of the static support load is left during the
 * manoeuvre, the restoring moment about the line through the two most
 * loaded supports, and the lift-off / touch-down events of unilateral
 * elements. Called with the support forces after every step. */
#include "model.h"

#include <math.h>

/* World (x, y) of SDE k's z element point (or its location if it has none),
 * with the base rotation in d->kin (at d->q: cd_summary_step computes it). */
static void support_xy(const cd_model *m, const cd_data *d, int k, double xy[2]) {
  const double *b = m->sde_z[k], *L = d->kin.L;
  for (int i = 0; i < 2; i++)
    xy[i] = d->q[i] + L[3 * i] * b[0] + L[3 * i + 1] * b[1] + L[3 * i + 2] * b[2];
}

/* Moments about the line through supports a and b of the reactions -F
 * (F the reported z forces, compression negative) of all the other
 * supports, for two sets of forces at once (the current Fz, the static
 * Fz0: each support's distance from the line computed once): *M, *M0. */
static void restoring_moments(const double xy[][2], const double *Fz, const double *Fz0, int n,
                              int a, int b, double *M, double *M0) {
  const double ux = xy[b][0] - xy[a][0], uy = xy[b][1] - xy[a][1];
  const double len = sqrt(ux * ux + uy * uy);
  double s = 0, s0 = 0;
  if (len > 0)
    for (int k = 0; k < n; k++) {
      if (k == a || k == b) continue;
      const double dist = fabs((xy[k][0] - xy[a][0]) * uy - (xy[k][1] - xy[a][1]) * ux) / len;
      s += (-Fz[k] > 0 ? -Fz[k] : 0) * dist;
      s0 += (-Fz0[k] > 0 ? -Fz0[k] : 0) * dist;
    }
  *M = s, *M0 = s0;
}

/* fel: the force of every support element and d->kin.L the base rotation,
 * both of the last evaluation (cd_eval_tau). The static forces are those of
 * sample 0 (r->sde, recorded at t = 0 after the first call). */
void cd_stability_step(const cd_model *m, cd_data *d, cd_result *r, const double *fel) {
  const int n = m->spec.nsde;
  cd_summary *s = &r->summary;
  if (n == 0) return;
  double *Fz = d->stab, *Fz0 = d->stab + n, (*xy)[2] = (double(*)[2])(d->stab + 2 * n);
  for (int k = 0; k < n; k++) {
    const int ez = m->slot_el[3 * k + 2];
    Fz[k] = ez >= 0 ? fel[ez] : 0;
    Fz0[k] = r->n > 0 ? r->sde[3 * k + 2] : Fz[k];
    support_xy(m, d, k, xy[k]);
  }
  if (r->n == 0) {
    s->min_load_share = s->tipping_ratio = 1;
    for (int k = 0; k < n; k++) s->sde_min_ratio[k] = 1;
    /* a unilateral support already off the ground at rest: tipped */
    for (int e = 0; e < m->nel; e++)
      if (m->el[e].unilateral && m->el[e].axis == 2 && !(Fz[m->el[e].sde] < 0)) {
        s->min_load_share = s->sde_min_ratio[m->el[e].sde] = 0;
        s->tipping_flag = 1;
      }
  }
  for (int k = 0; k < n; k++) {
    if (!(Fz0[k] < 0)) continue; /* carries nothing at rest */
    const double ratio = Fz[k] / Fz0[k];
    if (ratio < s->sde_min_ratio[k]) s->sde_min_ratio[k] = ratio, s->t_sde_min_ratio[k] = d->t;
    if (ratio < s->min_load_share) s->min_load_share = ratio, s->t_min_load_share = d->t;
  }
  if (n >= 3) {
    int a = -1, b = -1;
    for (int k = 0; k < n; k++) {
      if (a < 0 || Fz[k] < Fz[a])
        b = a, a = k;
      else if (b < 0 || Fz[k] < Fz[b])
        b = k;
    }
    double M, M0;
    restoring_moments(xy, Fz, Fz0, n, a, b, &M, &M0);
    if (M0 > 0) {
      const double ratio = M / M0;
      if (ratio < s->tipping_ratio) s->tipping_ratio = ratio, s->t_tipping_ratio = d->t;
    }
  }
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
