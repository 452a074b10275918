/* Dynamics: the generalised inertia and gravity forces of Lagrange's
 * equations (eq. 10) from the pseudo-inertia matrices, by one backward sweep,
 * and the mass matrix A(q) from composite pseudo-inertias.
 *
 * With r = B_p r~ for every material point, d/dt dT/dq'_j - dT/dq_j =
 * sum_p tr(dB_p/dq_j H_p B_p''^T), and dV_g/dq_j = sum_p tr(dB_p/dq_j H_p
 * G^T), G = g e3 e4^T (engine/README.md derives both). */
#include "model.h"

#include <string.h>

/* Owner link of coordinate i: the link whose transform first depends on it. */
static int owner(const cd_model *m, int i) { return i < m->nb ? 0 : i - m->nb + 1; }

/* t = B~ N column by column for a fixed quarter turn of alpha, applying the
 * factors of B~ = RotX(alpha) TransX(a) RotZ(theta) TransZ(d) (eq. 5.3) in
 * turn (one copy per quarter-turn case, no branch in the loop). */
static inline __attribute__((always_inline)) void local_times_N(int qt, double ca, double sa,
                                                                double a, double s, double c,
                                                                double d, const double *N,
                                                                double t[4][3]) {
  for (int col = 0; col < 3; col++) {
    const double n0 = N[col], n1 = N[3 + col], n3 = N[9 + col];
    const double n2 = N[6 + col] + d * n3;
    t[0][col] = c * n0 - s * n1 + a * n3;
    cd_rotx_col(qt, ca, sa, s * n0 + c * n1, n2, &t[1][col], &t[2][col]);
    t[3][col] = n3;
  }
}

/* t = B~_q N for N a 4x3 (local_times_N with one quarter-turn dispatch). */
static void local_N(const cd_model *m, const cd_kin *k, int q, const double *N, double t[4][3]) {
  const double ca = m->ca[q], sa = m->sa[q], a = m->dh_a[q];
  const double s = k->sct[q][0], c = k->sct[q][1], d = k->sct[q][2];
  switch (m->quarter[q]) {
  case 0: local_times_N(0, ca, sa, a, s, c, d, N, t); break;
  case 1: local_times_N(1, ca, sa, a, s, c, d, N, t); break;
  case 2: local_times_N(2, ca, sa, a, s, c, d, N, t); break;
  case 3: local_times_N(3, ca, sa, a, s, c, d, N, t); break;
  default: local_times_N(-1, ca, sa, a, s, c, d, N, t); break;
  }
}

/* The sweep works on Z_p = M_p^T (3x4, row a = world axis a), so that each
 * row is one contiguous 4-vector: Z_p = B''_p H_p + (B~_{p+1} Z_{p+1}^T)^T.
 * z = x H + t for x = row col of B''_p and t = B~ times row col of
 * Z_{p+1} (the factors of B~ applied in turn as in local_times_N, for a
 * fixed quarter turn of alpha). */
static inline __attribute__((always_inline)) void sweep_rows(int qt, double ca, double sa, double a,
                                                             double s, double c, double d,
                                                             const double *H, const double *X,
                                                             const double *N, double *Z) {
  for (int col = 0; col < 3; col++) {
    const double *x = X + 4 * col, *n = N + 4 * col;
    double *z = Z + 4 * col;
    z[0] = c * n[0] - s * n[1] + a * n[3];
    cd_rotx_col(qt, ca, sa, s * n[0] + c * n[1], n[2] + d * n[3], &z[1], &z[2]);
    z[3] = n[3];
    for (int k = 0; k < 4; k++)
      for (int r = 0; r < 4; r++) z[r] += x[k] * H[4 * k + r]; /* H symmetric */
  }
}

/* One step of the backward sweep: Z = B''_p H_p + (B~_{p+1} N^T)^T (N =
 * Z_{p+1}, NULL for the last link). */
static void sweep_link(const cd_model *m, const cd_kin *k, int p, const double *N, double *Z) {
  const double *H = m->H[p], *X = k->Bdd[p];
  if (!N) {
    for (int col = 0; col < 3; col++) {
      const double *x = X + 4 * col;
      double *z = Z + 4 * col;
      for (int r = 0; r < 4; r++) z[r] = x[0] * H[r];
      for (int j = 1; j < 4; j++)
        for (int r = 0; r < 4; r++) z[r] += x[j] * H[4 * j + r];
    }
    return;
  }
  const int q = p + 1;
  const double ca = m->ca[q], sa = m->sa[q], a = m->dh_a[q];
  const double s = k->sct[q][0], c = k->sct[q][1], d = k->sct[q][2];
  switch (m->quarter[q]) {
  case 0: sweep_rows(0, ca, sa, a, s, c, d, H, X, N, Z); break;
  case 1: sweep_rows(1, ca, sa, a, s, c, d, H, X, N, Z); break;
  case 2: sweep_rows(2, ca, sa, a, s, c, d, H, X, N, Z); break;
  case 3: sweep_rows(3, ca, sa, a, s, c, d, H, X, N, Z); break;
  default: sweep_rows(-1, ca, sa, a, s, c, d, H, X, N, Z); break;
  }
}

/* Generalised force of the joint of link p, tr(B_p Q M), from M^T = Z
 * (zt = 1) or from a 4x3 M (zt = 0, the mass matrix's W). */
static double joint_force(int prismatic, const double *B, const double *M, int zt) {
  double s = 0;
  for (int a = 0; a < 3; a++) {
    const double m0 = zt ? M[4 * a] : M[a], m1 = zt ? M[4 * a + 1] : M[3 + a];
    const double m3 = zt ? M[4 * a + 3] : M[9 + a];
    s += prismatic ? B[F(a, 2)] * m3 : B[F(a, 1)] * m0 - B[F(a, 0)] * m1;
  }
  return s;
}

/* tau = A q'' + velocity terms + gravity terms, for the state in k (made by
 * cd_kin_motion with gravity): the kinetic energy trace of every link by
 * one backward sweep of M_p = H_p B_p''^T + B~_{p+1} M_{p+1} (kept as its
 * transpose Z_p), tau_j = tr(dB_p/dq_j M_p): tr(B_p Q_p M_p) for a joint,
 * M_0[3][k] for a base translation, tr(L_k M_0[0:3][0:3]) for a base angle. */
void cd_dyn_forces(const cd_model *m, const cd_kin *k, double *tau) {
  double buf[2][12], *Z = NULL;
  for (int p = m->nlink - 1; p >= 0; p--) {
    double *Zn = buf[p & 1];
    sweep_link(m, k, p, Z, Zn);
    Z = Zn;
    if (p > 0) tau[m->nb + p - 1] = joint_force(m->prismatic[p], k->B[p], Z, 1);
  }
  if (m->rigid || !Z) return;
  for (int i = 0; i < 3; i++) tau[i] = Z[4 * i + 3];
  for (int j = 0; j < 3; j++) {
    double s = 0;
    for (int a = 0; a < 3; a++)
      for (int b = 0; b < 3; b++) s += k->Lk[j][3 * a + b] * Z[4 * a + b];
    tau[3 + j] = s;
  }
}

/* W = Hc D^T (4x3) for D = dB_o/dq_j, coordinate j at its owner link o,
 * using the few nonzero columns of D: e_j e4^T (base translation),
 * [L_k 0] (base angle), B_o Q (joint: columns 0, 1 or column 3). */
static void own_W(const cd_model *m, const cd_kin *k, int j, const double *Hc, double *W) {
  if (j < m->nb && j < 3) {
    for (int r = 0; r < 4; r++)
      for (int a = 0; a < 3; a++) W[3 * r + a] = a == j ? Hc[4 * r + 3] : 0;
  } else if (j < m->nb) {
    const double *Lk = k->Lk[j - 3];
    for (int r = 0; r < 4; r++)
      for (int a = 0; a < 3; a++)
        W[3 * r + a] =
            Hc[4 * r] * Lk[3 * a] + Hc[4 * r + 1] * Lk[3 * a + 1] + Hc[4 * r + 2] * Lk[3 * a + 2];
  } else {
    const int p = j - m->nb + 1;
    const double *B = k->B[p];
    for (int r = 0; r < 4; r++)
      for (int a = 0; a < 3; a++)
        W[3 * r + a] = m->prismatic[p] ? Hc[4 * r + 3] * B[F(a, 2)]
                                       : Hc[4 * r] * B[F(a, 1)] - Hc[4 * r + 1] * B[F(a, 0)];
  }
}

/* tr(D W) for D = dB_o/dq_i, coordinate i at its owner link o. */
static double own_trace(const cd_model *m, const cd_kin *k, int i, const double *W) {
  if (i < m->nb && i < 3) return W[9 + i];
  if (i < m->nb) {
    const double *Lk = k->Lk[i - 3];
    double s = 0;
    for (int a = 0; a < 3; a++)
      for (int b = 0; b < 3; b++) s += Lk[3 * a + b] * W[3 * b + a];
    return s;
  }
  const int p = i - m->nb + 1;
  return joint_force(m->prismatic[p], k->B[p], W, 0);
}

/* out = T X T^T for T homogeneous and X a symmetric 4x4. */
static void congruence(const double *T, const double *X, double *out) {
  double TX[16];
  for (int r = 0; r < 4; r++)
    for (int c = 0; c < 4; c++) {
      double s = X[4 * 3 + c];
      if (r < 3)
        s = T[F(r, 0)] * X[c] + T[F(r, 1)] * X[4 + c] + T[F(r, 2)] * X[8 + c] +
            T[F(r, 3)] * X[12 + c];
      TX[4 * r + c] = s;
    }
  for (int r = 0; r < 4; r++)
    for (int c = r; c < 4; c++) {
      double s = TX[4 * r + 3];
      if (c < 3)
        s = TX[4 * r + 0] * T[F(c, 0)] + TX[4 * r + 1] * T[F(c, 1)] + TX[4 * r + 2] * T[F(c, 2)] +
            TX[4 * r + 3] * T[F(c, 3)];
      out[4 * r + c] = out[4 * c + r] = s;
    }
}

/* Mass matrix A (nq x nq, row-major): A_ij = tr(D_i,o Hc_o D_j,o^T) with o
 * the owner link of j (o(i) <= o(j)), D_i,o = dB_o/dq_i and Hc_o the
 * composite pseudo-inertia of links o..n in frame o. Since D_i,o =
 * D_i,o(i) B~_{o(i)+1} ... B~_o, A_ij = tr(D_i,o(i) W_j^(o(i))) with
 * W_j^(o) = Hc_o(j) D_j,o(j)^T carried down the chain, W^(p-1) = B~_p W^(p). */
void cd_dyn_mass(const cd_model *m, const cd_kin *k, double *A) {
  const int n = m->nq;
  double(*Hc)[16] = k->Hc, (*Bt)[12] = k->Bt; /* scratch (cd_kin) */
  for (int p = 1; p < m->nlink; p++) cd_kin_local(m, k, p, Bt[p]);
  memcpy(Hc[m->nlink - 1], m->H[m->nlink - 1], sizeof Hc[0]);
  for (int p = m->nlink - 2; p >= 0; p--) {
    congruence(Bt[p + 1], Hc[p + 1], Hc[p]);
    for (int e = 0; e < 16; e++) Hc[p][e] += m->H[p][e];
  }
  for (int j = 0; j < n; j++) {
    int o = owner(m, j);
    double W[4][3];
    own_W(m, k, j, Hc[o], &W[0][0]);
    for (;;) {
      /* the coordinates owned by link o, up to j */
      const int i0 = o == 0 ? 0 : m->nb + o - 1, i1 = o == 0 ? m->nb : i0 + 1;
      for (int i = i0; i < i1 && i <= j; i++)
        A[n * i + j] = A[n * j + i] = own_trace(m, k, i, &W[0][0]);
      if (o == 0 || (o == 1 && m->nb == 0)) break; /* no coordinates further down */
      double Wn[4][3];
      local_N(m, k, o, &W[0][0], Wn);
      memcpy(W, Wn, sizeof W);
      o--;
    }
  }
}

/* Potential energy of gravity: g sum_p e3^T B_p H_p e4 = sum m_p g z_com. */
double cd_dyn_gravity_energy(const cd_model *m, const cd_kin *k) {
  double V = 0;
  for (int p = 0; p < m->nlink; p++)
    for (int s = 0; s < 4; s++) V += k->B[p][F(2, s)] * m->H[p][4 * s + 3];
  return m->g * V;
}
