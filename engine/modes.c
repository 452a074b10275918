/* Natural frequencies and mode shapes at the initial equilibrium with the
 * drives locked: the generalised eigenproblem K v = w^2 A v of the free
 * coordinates, K the Hessian of the potential energy. */
#include "model.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

cd_status cd_modes(const cd_model *m, cd_data *d, int *nfree, double *freq_hz, double *shapes,
                   int *coord, cd_failure *fail) {
  const int n = m->nfree;
  memset(d->q, 0, sizeof(double) * m->nq);
  memset(d->qd, 0, sizeof(double) * m->nq);
  for (int i = 0; i < m->nq; i++) d->q[i] = m->qf0[m->rigid ? i + 6 : i];
  double res;
  int it;
  cd_status st = cd_equilibrium(m, d, &res, &it, fail);
  if (st != CD_OK) return st;
  double *w = d->ws[CD_WS_MODES_W], *K = d->eqK, *M = d->eqM, *V = d->eqV;
  cd_equilibrium_matrices(m, d, d->q, K, M);
  if (cd_gen_eig(K, M, n, w, V, d->eig) != 0) {
    fail->status = CD_EEQUIL;
    return CD_EEQUIL;
  }
  *nfree = n;
  for (int k = 0; k < n; k++) {
    freq_hz[k] = sqrt(fmax(w[k], 0)) / (2 * M_PI);
    if (coord) coord[k] = m->free_q[k];
    if (!shapes) continue;
    double big = 0;
    for (int i = 0; i < n; i++)
      if (fabs(V[n * i + k]) > fabs(big)) big = V[n * i + k];
    for (int i = 0; i < n; i++) shapes[n * i + k] = big != 0 ? V[n * i + k] / big : 0;
  }
  return CD_OK;
}

int cd_mode_set_alloc(const cd_model *m, cd_mode_set *ms) {
  const size_t n = (size_t)(m->nq > 0 ? m->nq : 1);
  memset(ms, 0, sizeof *ms);
  ms->freq_hz = calloc(n, sizeof *ms->freq_hz);
  ms->shapes = calloc(n * n, sizeof *ms->shapes);
  ms->coord = calloc(n, sizeof *ms->coord);
  ms->full = calloc((size_t)m->nfull, sizeof *ms->full);
  if (ms->freq_hz && ms->shapes && ms->coord && ms->full) return 0;
  cd_mode_set_free(ms);
  return -1;
}

void cd_mode_set_free(cd_mode_set *ms) {
  free(ms->freq_hz);
  free(ms->shapes);
  free(ms->coord);
  free(ms->full);
  memset(ms, 0, sizeof *ms);
}

cd_status cd_modes_into(const cd_model *m, cd_data *d, cd_mode_set *ms, cd_failure *fail) {
  return cd_modes(m, d, &ms->nfree, ms->freq_hz, ms->shapes, ms->coord, fail);
}
