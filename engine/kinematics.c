/* Kinematics of the chain: 4x4 homogeneous transforms (eq. 5.1-5.3) and
 * their first and second time derivatives, link by link from the base. */
#include "model.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Skew matrix [u]x times a 3x3 matrix X (row-major). */
static void skew_mul(const double u[3], const double *X, double *out) {
  for (int c = 0; c < 3; c++) {
    double x0 = X[c], x1 = X[3 + c], x2 = X[6 + c];
    out[c] = -u[2] * x1 + u[1] * x2;
    out[3 + c] = u[2] * x0 - u[0] * x2;
    out[6 + c] = -u[1] * x0 + u[0] * x1;
  }
}

size_t cd_kin_layout(const cd_model *m, cd_kin *k, char *base) {
  const size_t nl = (size_t)m->nlink, nf = (size_t)m->nfull;
  size_t at = 0;
  k->nfull = m->nfull;
  k->trig.x = cd_take(base, &at, nf, sizeof *k->trig.x);
  k->trig.sc = cd_take(base, &at, nf, sizeof *k->trig.sc);
  k->B = cd_take(base, &at, nl, sizeof *k->B);
  k->Bd = cd_take(base, &at, nl, sizeof *k->Bd);
  k->Bdd = cd_take(base, &at, nl, sizeof *k->Bdd);
  k->sct = cd_take(base, &at, nl, sizeof *k->sct);
  k->lm = cd_take(base, &at, nl, sizeof *k->lm);
  k->qf = cd_take(base, &at, nf, sizeof *k->qf);
  k->Hc = cd_take(base, &at, nl, sizeof *k->Hc);
  k->Bt = cd_take(base, &at, nl, sizeof *k->Bt);
  k->cm = cd_take(base, &at, nl, sizeof *k->cm);
  k->ch = cd_take(base, &at, nl, sizeof *k->ch);
  k->cI = cd_take(base, &at, nl, sizeof *k->cI);
  k->fel = cd_take(base, &at, 3 * (size_t)m->spec.nsde, sizeof *k->fel);
  if (base) cd_kin_init(k);
  return at;
}

int cd_kin_alloc(const cd_model *m, cd_kin *k) {
  memset(k, 0, sizeof *k);
  k->block = calloc(1, cd_kin_layout(m, k, NULL));
  if (!k->block) return -1;
  cd_kin_layout(m, k, k->block);
  return 0;
}

void cd_kin_free(cd_kin *k) {
  free(k->block);
  memset(k, 0, sizeof *k);
}

void cd_kin_init(cd_kin *k) {
  for (int i = 0; i < k->nfull; i++) k->trig.x[i] = INFINITY;
}

/* Rotation L and its partial derivatives from the sines and cosines sc of
 * psi, theta, phi (large angles) or the angles a themselves (small). */
static void base_rotation_sc(int small, const double a[3], const double sc[3][2], double L[9],
                             double Lk[3][9]);

/* Base rotation L(psi, theta, phi) and its partial derivatives.
 * Large angles: L = Rz(psi) Ry(theta) Rx(phi) (eq. 5.1), dL/da_k = [u_k]x L.
 * Small angles: L = I + [(phi, theta, psi)]x (eq. 5.2), dL/da_k = [e_k]x.
 */
void cd_base_rotation(int small, const double a[3], double L[9], double Lk[3][9]) {
  double sc[3][2];
  for (int i = 0; i < 3; i++) sincos(a[i], &sc[i][0], &sc[i][1]);
  base_rotation_sc(small, a, (const double(*)[2])sc, L, Lk);
}

static void base_rotation_sc(int small, const double a[3], const double sc[3][2], double L[9],
                             double Lk[3][9]) {
  const double psi = a[0], th = a[1], ph = a[2];
  if (small) {
    const double Ls[9] = {1, -psi, th, psi, 1, -ph, -th, ph, 1};
    memcpy(L, Ls, sizeof Ls);
    if (Lk) {
      /* [e_z]x, [e_y]x, [e_x]x for psi, theta, phi */
      const double Kz[9] = {0, -1, 0, 1, 0, 0, 0, 0, 0};
      const double Ky[9] = {0, 0, 1, 0, 0, 0, -1, 0, 0};
      const double Kx[9] = {0, 0, 0, 0, 0, -1, 0, 1, 0};
      memcpy(Lk[0], Kz, sizeof Kz);
      memcpy(Lk[1], Ky, sizeof Ky);
      memcpy(Lk[2], Kx, sizeof Kx);
    }
    return;
  }
  cd_rotation_zyx(sc, L);
  const double sps = sc[0][0], cps = sc[0][1], sth = sc[1][0], cth = sc[1][1];
  if (Lk) {
    /* [u_k]x L with u_psi = e_z, u_theta = (-sin psi, cos psi, 0) (the
     * zeros of u spelled out: rows of L moved and scaled) and u_phi = the
     * first column of L */
    const double u2[3] = {cps * cth, sps * cth, -sth};
    for (int c = 0; c < 3; c++) {
      Lk[0][c] = -L[3 + c], Lk[0][3 + c] = L[c], Lk[0][6 + c] = 0;
      Lk[1][c] = cps * L[6 + c], Lk[1][3 + c] = sps * L[6 + c];
      Lk[1][6 + c] = -cps * L[c] - sps * L[3 + c];
    }
    skew_mul(u2, L, Lk[2]);
  }
}

/* Local transform B~_p = RotX(alpha) TransX(a) RotZ(theta) TransZ(d) of
 * chain link p (eq. 5.3) at the joint values of k: the constant part Fx
 * times RotZ(theta) TransZ(d). */
void cd_kin_local(const cd_model *m, const cd_kin *k, int p, double *T) {
  const double *Fx = m->Fx[p], s = k->sct[p][0], c = k->sct[p][1], d = k->sct[p][2];
  for (int r = 0; r < 3; r++) {
    const double f0 = Fx[F(r, 0)], f1 = Fx[F(r, 1)], f2 = Fx[F(r, 2)];
    T[F(r, 0)] = c * f0 + s * f1;
    T[F(r, 1)] = -s * f0 + c * f1;
    T[F(r, 2)] = f2;
    T[F(r, 3)] = f2 * d + Fx[F(r, 3)];
  }
}

/* The rows of out = X B~ for a fixed quarter (the compiler makes one copy
 * per quarter-turn case, without a branch inside the loop). */
static inline __attribute__((always_inline)) void compose_rows(int qt, double ca, double sa,
                                                               double a, double s, double c,
                                                               double d, const double *X,
                                                               double *out) {
  for (int r = 0; r < 3; r++) {
    const double x0 = X[F(r, 0)], x3 = X[F(r, 3)];
    double y1, y2;
    cd_rotx_row(qt, ca, sa, X[F(r, 1)], X[F(r, 2)], &y1, &y2);
    out[F(r, 0)] = c * x0 + s * y1;
    out[F(r, 1)] = c * y1 - s * x0;
    out[F(r, 2)] = y2;
    out[F(r, 3)] = x3 + a * x0 + d * y2;
  }
}

/* out = X B~_p for any 3x4 X (a frame or its time derivative), applying the
 * factors of B~_p = RotX(alpha) TransX(a) RotZ(theta) TransZ(d) in turn
 * (eq. 5.3): 18 multiplications when alpha is a quarter-turn multiple. */
static inline void compose_local(const cd_model *m, const cd_kin *k, int p, const double *X,
                                 double *out) {
  const double ca = m->ca[p], sa = m->sa[p], a = m->dh_a[p];
  const double s = k->sct[p][0], c = k->sct[p][1], d = k->sct[p][2];
  switch (m->quarter[p]) {
  case 0: compose_rows(0, ca, sa, a, s, c, d, X, out); break;
  case 1: compose_rows(1, ca, sa, a, s, c, d, X, out); break;
  case 2: compose_rows(2, ca, sa, a, s, c, d, X, out); break;
  case 3: compose_rows(3, ca, sa, a, s, c, d, X, out); break;
  default: compose_rows(-1, ca, sa, a, s, c, d, X, out); break;
  }
}

/* out_i = X_i B~_p for the frame and its two time derivatives
 * (compose_local three times, one dispatch). */
static inline void compose_local3(const cd_model *m, const cd_kin *k, int p, const double *X1,
                                  double *out1, const double *X2, double *out2, const double *X3,
                                  double *out3) {
  const double ca = m->ca[p], sa = m->sa[p], a = m->dh_a[p];
  const double s = k->sct[p][0], c = k->sct[p][1], d = k->sct[p][2];
#define THRICE(q)                                                                                  \
  compose_rows(q, ca, sa, a, s, c, d, X1, out1);                                                   \
  compose_rows(q, ca, sa, a, s, c, d, X2, out2);                                                   \
  compose_rows(q, ca, sa, a, s, c, d, X3, out3);                                                   \
  break
  switch (m->quarter[p]) {
  case 0: THRICE(0);
  case 1: THRICE(1);
  case 2: THRICE(2);
  case 3: THRICE(3);
  default: THRICE(-1);
  }
#undef THRICE
}

/* Base rotation k->L, its partials k->Lk (not for a rigid base) and k->sc
 * at the base angles a (psi, theta, phi), sines and cosines from the cache
 * of k (eq. 5.1/5.2). */
void cd_kin_base(const cd_model *m, const double a[3], cd_kin *k) {
  if (!m->small)
    for (int i = 0; i < 3; i++) cd_trig_sc(&k->trig, 3 + i, a[i], &k->sc[i][0], &k->sc[i][1]);
  base_rotation_sc(m->small, a, (const double(*)[2])k->sc, k->L, m->rigid ? NULL : k->Lk);
}

/* The base frame B_0 = [L, (x, y, z)] at the full pose qf (eq. 5.1/5.2). */
static void base_frame(const cd_model *m, const double *qf, cd_kin *k) {
  cd_kin_base(m, qf + 3, k);
  for (int r = 0; r < 3; r++) {
    for (int c = 0; c < 3; c++) k->B[0][F(r, c)] = k->L[3 * r + c];
    k->B[0][F(r, 3)] = qf[r];
  }
}

/* Frames of all links at the full pose qf (positions only). */
void cd_kin_frames(const cd_model *m, const double *qf, cd_kin *k) {
  base_frame(m, qf, k);
  for (int p = 1; p < m->nlink; p++) {
    cd_kin_joint(m, k, p, qf[5 + p]);
    compose_local(m, k, p, k->B[p - 1], k->B[p]);
  }
}

/* Time derivatives of the base frame: B'_0 = [L', x'], B''_0 = [L'', x'']
 * (+ g e3 e4^T). L' = sum_k L_k a'_k; for large angles L'' = sum_k L_k a''_k
 * + ([alpha']x + [w]x [w]x) L (cd_base_rates); for small angles L is linear
 * in a, L'' = sum_k L_k a''_k. */
static void base_motion(const cd_model *m, const double *qd, const double *qdd, cd_kin *k) {
  double *Bd0 = k->Bd[0], *Bdd0 = k->Bdd[0];
  if (m->rigid) {
    memset(Bd0, 0, 12 * sizeof(double));
    memset(Bdd0, 0, 12 * sizeof(double));
    return;
  }
  const double *ad = qd + 3, *add = qdd + 3;
  double N[9] = {0};
  if (!m->small) {
    double w[3], al[3];
    cd_base_rates(k, ad, w, al);
    /* N = [al]x + [w]x [w]x = [al]x + w w^T - |w|^2 I */
    const double w2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
    for (int r = 0; r < 3; r++)
      for (int c = 0; c < 3; c++) N[3 * r + c] = w[r] * w[c] - (r == c ? w2 : 0);
    N[1] -= al[2], N[2] += al[1], N[3] += al[2], N[5] -= al[0], N[6] -= al[1], N[7] += al[0];
  }
  const double *L = k->L, *L0 = k->Lk[0], *L1 = k->Lk[1], *L2 = k->Lk[2];
  for (int r = 0; r < 3; r++) {
    for (int c = 0; c < 3; c++) {
      const int e = 3 * r + c;
      Bd0[F(r, c)] = L0[e] * ad[0] + L1[e] * ad[1] + L2[e] * ad[2];
      Bdd0[F(r, c)] = L0[e] * add[0] + L1[e] * add[1] + L2[e] * add[2] + N[3 * r] * L[c] +
                      N[3 * r + 1] * L[3 + c] + N[3 * r + 2] * L[6 + c];
    }
    Bd0[F(r, 3)] = qd[r];
    Bdd0[F(r, 3)] = qdd[r];
  }
}

/* Frames and their first time derivatives for generalised q, q' (the
 * samples' points and kinetic energy): B'_0 = [sum_k L_k a'_k, x'],
 * B'_p = B'_{p-1} B~_p + v B_p Q (cd_kin_motion without B''). */
void cd_kin_rates(const cd_model *m, const double *q, const double *qd, cd_kin *k) {
  double *qf = k->qf;
  cd_model_full_pose(m, q, qf);
  base_frame(m, qf, k);
  double *Bd0 = k->Bd[0];
  memset(Bd0, 0, 12 * sizeof(double));
  if (!m->rigid)
    for (int r = 0; r < 3; r++) {
      for (int c = 0; c < 3; c++) {
        const int e = 3 * r + c;
        Bd0[F(r, c)] = k->Lk[0][e] * qd[3] + k->Lk[1][e] * qd[4] + k->Lk[2][e] * qd[5];
      }
      Bd0[F(r, 3)] = qd[r];
    }
  for (int p = 1; p < m->nlink; p++) {
    const double v = qd[m->nb + p - 1];
    cd_kin_joint(m, k, p, qf[5 + p]);
    compose_local(m, k, p, k->B[p - 1], k->B[p]);
    compose_local(m, k, p, k->Bd[p - 1], k->Bd[p]);
    for (int r = 0; r < 3; r++) {
      const double *b = k->B[p] + 4 * r;
      double *x = k->Bd[p] + 4 * r;
      if (m->prismatic[p]) {
        x[3] += v * b[2];
      } else {
        x[0] += v * b[1];
        x[1] -= v * b[0];
      }
    }
  }
}

/* Kinetic energy 1/2 tr(B'_p H_p B'_p^T) of link p when B'_p = B_p [[w]x,
 * v; 0, 0] (an orthogonal rotation): w, v the angular velocity of link p
 * and the velocity of its origin, in its own frame. The integral of 1/2
 * |w x r + v|^2 over the link: 1/2 m v.v + v.(w x h) + 1/2 w^T Io w, with
 * h the first moment (column 4 of H_p) and Io the inertia about the origin;
 * v.(w x h) = h.(v x w). */
static double link_kinetic(const cd_model *m, int p, const double w[3], const double v[3]) {
  const double *H = m->H[p], *I = m->Io[p];
  double vwh; /* v.(w x h); h on one axis of the link frame (h_axis) without the zeros */
  switch (m->h_axis[p]) {
  case 0: vwh = H[3] * (v[1] * w[2] - v[2] * w[1]); break;
  case 1: vwh = H[7] * (v[2] * w[0] - v[0] * w[2]); break;
  case 2: vwh = H[11] * (v[0] * w[1] - v[1] * w[0]); break;
  default:
    vwh = v[0] * (w[1] * H[11] - w[2] * H[7]) + v[1] * (w[2] * H[3] - w[0] * H[11]) +
          v[2] * (w[0] * H[7] - w[1] * H[3]);
    break;
  }
  double wIw; /* w^T Io w; a diagonal Io (io_diag) without its zero products */
  if (m->io_diag[p])
    wIw = w[0] * (I[0] * w[0]) + w[1] * (I[4] * w[1]) + w[2] * (I[8] * w[2]);
  else
    wIw = w[0] * (I[0] * w[0] + I[1] * w[1] + I[2] * w[2]) +
          w[1] * (I[3] * w[0] + I[4] * w[1] + I[5] * w[2]) +
          w[2] * (I[6] * w[0] + I[7] * w[1] + I[8] * w[2]);
  return 0.5 * H[15] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) + vwh + 0.5 * wIw;
}

/* Link p's frame B_p = B_{p-1} B~_p and its motion w, v in its own frame
 * from its parent's (in w, v on entry) at joint rate u, for a fixed quarter
 * turn qt of alpha (one copy per case, as compose_local). */
static inline __attribute__((always_inline)) void
link_frame_motion(int qt, const cd_model *m, cd_kin *k, int p, double u, double w[3], double v[3]) {
  const double ca = m->ca[p], sa = m->sa[p], a = m->dh_a[p];
  const double s = k->sct[p][0], c = k->sct[p][1], d = k->sct[p][2];
  compose_rows(qt, ca, sa, a, s, c, d, k->B[p - 1], k->B[p]);
  double r[3] = {a, 0, 0};
  cd_rotx_col(qt, ca, sa, 0, d, &r[1], &r[2]);
  const double x[3] = {v[0] + w[1] * r[2] - w[2] * r[1], v[1] + w[2] * r[0] - w[0] * r[2],
                       v[2] + w[0] * r[1] - w[1] * r[0]};
  /* y = R~^T y of frame p-1 for y = w, x */
  double w1, w2, x1, x2;
  cd_rotx_row(qt, ca, sa, w[1], w[2], &w1, &w2);
  cd_rotx_row(qt, ca, sa, x[1], x[2], &x1, &x2);
  const double w0 = c * w[0] + s * w1;
  w[1] = c * w1 - s * w[0], w[0] = w0, w[2] = w2;
  v[0] = c * x[0] + s * x1, v[1] = c * x1 - s * x[0], v[2] = x2;
  if (m->prismatic[p])
    v[2] += u;
  else
    w[2] += u;
}

/* Frames of all links at the full pose qf and the kinetic energy sum_p 1/2
 * tr(B'_p H_p B'_p^T) at the generalised rates qd, for an orthogonal base
 * rotation (large angles; not the linearised small-angle base, whose
 * B'_p is not of this form): the samples' points and energies without the
 * frame derivatives of cd_kin_rates. The motion of each link in its own
 * frame out from the base (as in recursive.c): w_0 = L^T w and v_0 = L^T
 * x' (w the world angular velocity of the base, 0 for a rigid one); w_p =
 * R~^T w_{p-1} [+ e3 q'_p, revolute], v_p = R~^T (v_{p-1} + w_{p-1} x r)
 * [+ e3 q'_p, prismatic] with R~ = RotX(alpha) RotZ(theta) and r =
 * RotX(alpha) (a, 0, d) the origin of link p in frame p-1. Fills k->B,
 * k->L, k->sc; returns the kinetic energy, *gravity the potential of
 * gravity (cd_dyn_gravity_energy's sum, link by link as the frames are
 * made). */
double cd_kin_frames_kinetic(const cd_model *m, const double *qf, const double *qd, cd_kin *k,
                             double *gravity) {
  for (int i = 0; i < 3; i++) cd_trig_sc(&k->trig, 3 + i, qf[3 + i], &k->sc[i][0], &k->sc[i][1]);
  base_rotation_sc(0, qf + 3, (const double(*)[2])k->sc, k->L, NULL);
  const double *L = k->L;
  for (int r = 0; r < 3; r++) {
    for (int c = 0; c < 3; c++) k->B[0][F(r, c)] = L[3 * r + c];
    k->B[0][F(r, 3)] = qf[r];
  }
  double w[3] = {0, 0, 0}, v[3] = {0, 0, 0};
  if (!m->rigid) {
    double ww[3], al[3];
    cd_base_rates(k, qd + 3, ww, al);
    for (int i = 0; i < 3; i++) {
      w[i] = L[i] * ww[0] + L[3 + i] * ww[1] + L[6 + i] * ww[2];
      v[i] = L[i] * qd[0] + L[3 + i] * qd[1] + L[6 + i] * qd[2];
    }
  }
  double T = link_kinetic(m, 0, w, v), V = 0;
  for (int s = 0; s < 4; s++) V += k->B[0][F(2, s)] * m->H[0][4 * s + 3];
  for (int p = 1; p < m->nlink; p++) {
    cd_kin_joint(m, k, p, qf[5 + p]);
    switch (m->quarter[p]) {
    case 0: link_frame_motion(0, m, k, p, qd[m->nb + p - 1], w, v); break;
    case 1: link_frame_motion(1, m, k, p, qd[m->nb + p - 1], w, v); break;
    case 2: link_frame_motion(2, m, k, p, qd[m->nb + p - 1], w, v); break;
    case 3: link_frame_motion(3, m, k, p, qd[m->nb + p - 1], w, v); break;
    default: link_frame_motion(-1, m, k, p, qd[m->nb + p - 1], w, v); break;
    }
    for (int i = 0; i < 4; i++) V += k->B[p][F(2, i)] * m->H[p][4 * i + 3];
    T += link_kinetic(m, p, w, v);
  }
  *gravity = m->g * V;
  return T;
}

/* Frames and their first and second time derivatives for generalised q, q',
 * q''. with_gravity adds g e3 e4^T to every B'' so that the dynamics sees
 * gravity as an upward acceleration of the base (d'Alembert). Chain link p
 * with joint rate v = q'_p, acceleration u = q''_p and generator Q:
 * B'_p = B'_{p-1} B~_p + v B_p Q,
 * B''_p = B''_{p-1} B~_p + 2 v (B'_{p-1} B~_p) Q + v^2 B_p Q Q + u B_p Q. */
void cd_kin_motion(const cd_model *m, const double *q, const double *qd, const double *qdd,
                   int with_gravity, cd_kin *k) {
  double *qf = k->qf;
  cd_model_full_pose(m, q, qf);
  base_frame(m, qf, k);
  base_motion(m, qd, qdd, k);
  if (with_gravity) k->Bdd[0][F(2, 3)] += m->g;
  for (int p = 1; p < m->nlink; p++) {
    const int j = m->nb + p - 1; /* coordinate of link p */
    const double v = qd[j], u = qdd[j], v2 = 2 * v, vv = v * v;
    const double *B = k->B[p];
    double *Bd = k->Bd[p], *Bdd = k->Bdd[p];
    cd_kin_joint(m, k, p, qf[5 + p]);
    compose_local3(m, k, p, k->B[p - 1], k->B[p], k->Bd[p - 1], Bd, k->Bdd[p - 1], Bdd);
    for (int r = 0; r < 3; r++) {
      const double *b = B + 4 * r;
      double *x = Bd + 4 * r, *y = Bdd + 4 * r;
      if (m->prismatic[p]) {
        /* Q = e3 e4^T: B Q has column 3 = column 2 of B, Q Q = 0 */
        y[3] += v2 * x[2] + u * b[2];
        x[3] += v * b[2];
      } else {
        /* Q = e2 e1^T - e1 e2^T: B Q = [b1, -b0, 0, 0], B Q Q = -[b0, b1, 0, 0] */
        const double x0 = x[0], x1 = x[1];
        y[0] += v2 * x1 - vv * b[0] + u * b[1];
        y[1] += -v2 * x0 - vv * b[1] - u * b[0];
        x[0] = x0 + v * b[1];
        x[1] = x1 - v * b[0];
      }
    }
  }
}
