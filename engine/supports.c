/* Spring-damping elements of the base (the SDEs E(k)) and the optional
 * spring-dampers of free joints: their generalised forces, potential energy
 * and dissipated power. */
#include "model.h"

#include <string.h>

/* Deformation d, its rate and dd/dq of element e for the base state in k. */
static void element_state(const cd_sde_el *e, const double *q, const double *qd, const cd_kin *k,
                          double *d, double *dd, double grad[6]) {
  const int a = e->axis;
  double r = q[a], rd = qd[a];
  memset(grad, 0, 6 * sizeof(double));
  grad[a] = 1;
  for (int c = 0; c < 3; c++) r += k->L[3 * a + c] * e->p[c];
  for (int j = 0; j < 3; j++) {
    double g = 0;
    for (int c = 0; c < 3; c++) g += k->Lk[j][3 * a + c] * e->p[c];
    grad[3 + j] = g;
    rd += g * qd[3 + j];
  }
  *d = r - e->r0;
  *dd = rd;
}

/* Element i along axis a (row l of L, row ld of L'): d = q_a + l p - r0,
 * d' = q'_a + ld p, f = c d + b d' (unilateral: compression only, nothing
 * when the point is above its rest); f, f p, the potential c d^2 and the
 * dissipated power (f - c d) d' added to the sums. */
static inline __attribute__((always_inline)) void element(int uni, const cd_sde_el *e, double qa,
                                                          double qda, const double *l,
                                                          const double *ld, double *fi,
                                                          double sum[6]) {
  const double p0 = e->p[0], p1 = e->p[1], p2 = e->p[2];
  const double d = qa + l[0] * p0 + l[1] * p1 + l[2] * p2 - e->r0;
  const double dd = qda + ld[0] * p0 + ld[1] * p1 + ld[2] * p2;
  double fs = e->c * d, f = fs + e->b * dd;
  if (uni) {
    if (d >= 0)
      f = 0, fs = 0;
    else if (f > 0)
      f = 0;
  }
  sum[0] += f, sum[1] += f * p0, sum[2] += f * p1, sum[3] += f * p2;
  sum[4] += fs * d, sum[5] += (f - fs) * dd;
  *fi = f;
}

/* Four doubles at once (AVX in the AVX2 clone, two SSE2 halves otherwise;
 * GCC/clang vector extension). */
typedef double v4d __attribute__((vector_size(32)));
#define LOAD4(v, x) memcpy(&(v), (x), sizeof(v4d))

/* The bilateral elements row by row (m->el_row), the three axes side by
 * side: lane a is element() for uni = 0 along axis a (row a of L and L',
 * q_a, q'_a); f of each into fel, the sums of each axis into sum[a] (the
 * empty lanes add zeros). damped = 0 (no bilateral element has b != 0,
 * m->el_bi_damped): f = c d, the rates d' and the dissipated power (zero)
 * left out, Ld and qd not read. */
static inline __attribute__((always_inline)) void bilateral_rows(int damped, const cd_model *m,
                                                                 const double *q, const double *qd,
                                                                 const double *L, const double *Ld,
                                                                 double *fel, double sum[3][6]) {
  const v4d Q = {q[0], q[1], q[2], 0};
  const v4d L0 = {L[0], L[3], L[6], 0}, L1 = {L[1], L[4], L[7], 0}, L2 = {L[2], L[5], L[8], 0};
  v4d QD = {0, 0, 0, 0}, D0 = QD, D1 = QD, D2 = QD;
  if (damped) {
    QD = (v4d){qd[0], qd[1], qd[2], 0};
    D0 = (v4d){Ld[0], Ld[3], Ld[6], 0}, D1 = (v4d){Ld[1], Ld[4], Ld[7], 0};
    D2 = (v4d){Ld[2], Ld[5], Ld[8], 0};
  }
  v4d s[6] = {{0, 0, 0, 0}, {0, 0, 0, 0}, {0, 0, 0, 0}, {0, 0, 0, 0}, {0, 0, 0, 0}, {0, 0, 0, 0}};
  for (int r = 0; r < m->el_rows; r++) {
    const cd_el_row *row = &m->el_row[r];
    v4d p0, p1, p2, r0, c, b;
    LOAD4(p0, row->p[0]), LOAD4(p1, row->p[1]), LOAD4(p2, row->p[2]);
    LOAD4(r0, row->r0), LOAD4(c, row->c);
    const v4d d = Q + L0 * p0 + L1 * p1 + L2 * p2 - r0;
    const v4d fs = c * d;
    v4d f = fs;
    if (damped) {
      LOAD4(b, row->b);
      const v4d dd = QD + D0 * p0 + D1 * p1 + D2 * p2;
      f = fs + b * dd;
      s[5] += (f - fs) * dd;
    }
    s[0] += f, s[1] += f * p0, s[2] += f * p1, s[3] += f * p2;
    s[4] += fs * d;
    for (int a = 0; a < 3; a++)
      if (row->n[a] >= 0) fel[row->n[a]] = f[a];
  }
  for (int a = 0; a < 3; a++)
    for (int i = 0; i < 6; i++) sum[a][i] = s[i][a];
}

/* The SDE elements at base rotation L and its rate Ld = L' (not read when
 * no element needs it: damped = 0 and no unilateral ones): fel[e] = c d
 * + b d' of every element (the reported force, > 0 when the point moved in
 * +axis; never NULL: the callers pass their kin's scratch), their sum ft[a] = sum f along each axis
 * a of {O}, S = sum f e_a p^T (both set); *V += spring potential, *Pd += dissipated power. Axis by
 * axis, the bilateral elements (all axes at once) first. */
static inline __attribute__((always_inline)) void
elements(int damped, const cd_model *m, const double *q, const double *qd, const double *L,
         const double *Ld, double *ft, double *S, double *fel, double *V, double *Pd) {
  double v = 0, pd = 0, sum[3][6];
  bilateral_rows(damped, m, q, qd, L, Ld, fel, sum);
  for (int a = 0; a < 3; a++) {
    const double *l = L + 3 * a, *ld = Ld + 3 * a;
    for (int n = m->el_bi[a]; n < m->el_uni[a]; n++)
      element(1, &m->el[n], q[a], qd[a], l, ld, &fel[n], sum[a]);
    ft[a] = sum[a][0], S[3 * a] = sum[a][1], S[3 * a + 1] = sum[a][2], S[3 * a + 2] = sum[a][3];
    v += sum[a][4], pd += sum[a][5];
  }
  *V += 0.5 * v;
  *Pd += pd;
}

/* Whether the elements read L' (some bilateral element damped, or a
 * unilateral one), and elements() for the model's damping. */
static int needs_rates(const cd_model *m) { return m->el_bi_damped || m->nuni > 0; }
static const double no_rates[9]; /* what they get when they do not */
static inline __attribute__((always_inline)) void
elements_of(const cd_model *m, const double *q, const double *qd, const double *L, const double *Ld,
            double *ft, double *S, double *fel, double *V, double *Pd) {
  if (m->el_bi_damped)
    elements(1, m, q, qd, L, Ld, ft, S, fel, V, Pd);
  else
    elements(0, m, q, qd, L, Ld, ft, S, fel, V, Pd);
}

/* The joint springs c (q - q0) + b q': tau, *V, *Pd as above. */
static void joint_springs(const cd_model *m, const double *q, const double *qd, double *tau,
                          double *V, double *Pd) {
  for (int s = 0; s < m->nspring; s++) {
    const int j = m->spring_q[s];
    const double x = q[j] - m->spring_q0[s];
    tau[j] += m->spring_c[s] * x + m->spring_b[s] * qd[j];
    *V += 0.5 * m->spring_c[s] * x * x;
    *Pd += m->spring_b[s] * qd[j] * qd[j];
  }
}

/* tau += forces of the supports; fel[e] = c d + b d' of every element;
 * *energy = spring potential; *pdiss = dissipated power. fel, energy, pdiss
 * may be NULL. L' = sum_k L_k a'_k; the elements' generalised forces f
 * dd/dq are summed as the force sum f e_a on the translations and sum_k
 * tr(L_k^T S) on angle k (any L: the small-angle base too). */
CD_HOT void cd_supports_forces(const cd_model *m, const double *q, const double *qd,
                               const cd_kin *k, double *tau, double *fel, double *energy,
                               double *pdiss) {
  double V = 0, Pd = 0;
  if (!m->rigid) {
    double Ld[9], S[9], ft[3];
    const int rates = needs_rates(m);
    for (int e = 0; rates && e < 9; e++)
      Ld[e] = k->Lk[0][e] * qd[3] + k->Lk[1][e] * qd[4] + k->Lk[2][e] * qd[5];
    elements_of(m, q, qd, k->L, rates ? Ld : no_rates, ft, S, fel ? fel : k->fel, &V, &Pd);
    for (int j = 0; j < 3; j++) {
      double t = 0;
      for (int e = 0; e < 9; e++) t += k->Lk[j][e] * S[e];
      tau[j] += ft[j];
      tau[3 + j] += t;
    }
  }
  joint_springs(m, q, qd, tau, &V, &Pd);
  if (energy) *energy = V;
  if (pdiss) *pdiss = Pd;
}

/* cd_supports_forces for an orthogonal L (large angles; what
 * cd_dyn_recursive leaves in k: L, the sines and cosines of the angles and
 * the world angular velocity w0), without the partials L_k: L' = [w]x L,
 * and the elements' forces f e_a at the world points s = L p act on the
 * angles as their moment about the base origin, M = sum s x f e_a =
 * vee(G - G^T) with G = sum f e_a s^T = S L^T, projected on the rotation
 * axes (dd/da_k = e_a . [u_k]x L p = u_k . (s x e_a)), as recursive.c
 * projects the base's own moment. */
CD_HOT void cd_supports_rotation(const cd_model *m, const double *q, const double *qd,
                                 const cd_kin *k, double *tau, double *fel, double *energy,
                                 double *pdiss) {
  double V = 0, Pd = 0;
  if (!m->rigid) {
    const double *L = k->L, *w = k->w0;
    double Ld[9], S[9], ft[3];
    const int rates = needs_rates(m);
    for (int c = 0; rates && c < 3; c++) {
      Ld[c] = w[1] * L[6 + c] - w[2] * L[3 + c];
      Ld[3 + c] = w[2] * L[c] - w[0] * L[6 + c];
      Ld[6 + c] = w[0] * L[3 + c] - w[1] * L[c];
    }
    elements_of(m, q, qd, L, rates ? Ld : no_rates, ft, S, fel ? fel : k->fel, &V, &Pd);
    /* G_ij = S_i . L_j (rows) */
#define G(i, j)                                                                                    \
  (S[3 * (i)] * L[3 * (j)] + S[3 * (i) + 1] * L[3 * (j) + 1] + S[3 * (i) + 2] * L[3 * (j) + 2])
    const double M0 = G(2, 1) - G(1, 2), M1 = G(0, 2) - G(2, 0), M2 = G(1, 0) - G(0, 1);
#undef G
    const double sps = k->sc[0][0], cps = k->sc[0][1];
    for (int j = 0; j < 3; j++) tau[j] += ft[j];
    tau[3] += M2;
    tau[4] += -sps * M0 + cps * M1;
    tau[5] += L[0] * M0 + L[3] * M1 + L[6] * M2;
  }
  joint_springs(m, q, qd, tau, &V, &Pd);
  if (energy) *energy = V;
  if (pdiss) *pdiss = Pd;
}

/* Stiffness K and damping C (nq x nq) of the supports linearised at the
 * initial base pose: sum over elements of c (or b) grad d grad d^T. They
 * only speed up the Newmark iteration; the converged answer does not use
 * them. */
void cd_supports_linear(const cd_model *m, double *K, double *C) {
  const int n = m->nq;
  memset(K, 0, sizeof(double) * n * n);
  memset(C, 0, sizeof(double) * n * n);
  if (!m->rigid) {
    cd_kin k;
    cd_base_rotation(m->small, m->qf0 + 3, k.L, k.Lk);
    double zero[6] = {0};
    for (int i = 0; i < m->nel; i++) {
      const cd_sde_el *e = &m->el[i];
      double d, dd, g[6];
      element_state(e, m->qf0, zero, &k, &d, &dd, g);
      for (int a = 0; a < 6; a++)
        for (int b = 0; b < 6; b++) {
          K[n * a + b] += e->c * g[a] * g[b];
          C[n * a + b] += e->b * g[a] * g[b];
        }
    }
  }
  for (int s = 0; s < m->nspring; s++) {
    const int j = m->spring_q[s];
    K[n * j + j] += m->spring_c[s];
    C[n * j + j] += m->spring_b[s];
  }
}
