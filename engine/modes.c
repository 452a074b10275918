/* Natural frequencies and mode shapes at the initial equilibrium with the
 * drives locked: the generalised eigenproblem K v = w^2 A v of the free
 * coordinates, K the Hessian of the potential energy. */
#include "model.h"

#include <math.h>
#include <string.h>

cd_status cd_modes(const cd_model *m, cd_data *d, int *nfree, double *freq_hz, double *shapes,
                   int *coord, cd_failure *fail) {
  const int n = m->nfree;
  memset(d->q, 0, sizeof d->q);
  memset(d->qd, 0, sizeof d->qd);
  for (int i = 0; i < m->nq; i++) d->q[i] = m->qf0[m->rigid ? i + 6 : i];
  double res;
  int it;
  cd_status st = cd_equilibrium(m, d, &res, &it, fail);
  if (st != CD_OK) return st;
  double w[CD_MAX_COORDS], *K = d->eqK, *M = d->eqM, *V = d->eqV;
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
