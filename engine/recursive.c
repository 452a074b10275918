/* The generalised forces of eq. 10 by the recursive Newton-Euler form of
 * the same mechanics, for a base whose rotation L is orthogonal (large
 * angles, or a rigid base): angular velocities, angular accelerations and
 * origin accelerations as 3-vectors in each link's frame, out from the
 * base; the d'Alembert forces and moments back in. It gives the kinetic
 * energy trace sum_p tr(dB_p/dq H_p B''_p^T) + gravity of cd_dyn_forces to
 * rounding (tests/engine/test_fast_paths.c compares them) with 3x3 rotations
 * instead of 3x4 frames and their two derivatives; engine/README.md derives
 * it. The linearised small-angle base (L not a rotation) keeps the trace
 * form. */
#include "model.h"

#include <string.h>

static inline __attribute__((always_inline)) void cross(const double a[3], const double b[3],
                                                        double c[3]) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

/* Products left out where the model's structure makes a factor zero: a
 * mask says which components of a 3-vector may be nonzero (bit i for
 * component i, 7 for any vector). a b - c d without the products known
 * to be zero (pa: a b may be nonzero, pb: c d) is the same number as the
 * full expression (up to the sign of a zero result). */
#define NZ(mask, i) (((mask) >> (i)) & 1)
static inline __attribute__((always_inline)) double diff_nz(int pa, int pb, double a, double b,
                                                            double c, double d) {
  if (pa && pb) return a * b - c * d;
  if (pa) return a * b;
  if (pb) return -(c * d);
  return 0;
}

/* o = a x b for a with mask ma and b with mask mb; cross_mask is the mask
 * of the product. */
static inline __attribute__((always_inline)) void cross_nz(int ma, int mb, const double *a,
                                                           const double *b, double *o) {
  o[0] = diff_nz(NZ(ma, 1) && NZ(mb, 2), NZ(ma, 2) && NZ(mb, 1), a[1], b[2], a[2], b[1]);
  o[1] = diff_nz(NZ(ma, 2) && NZ(mb, 0), NZ(ma, 0) && NZ(mb, 2), a[2], b[0], a[0], b[2]);
  o[2] = diff_nz(NZ(ma, 0) && NZ(mb, 1), NZ(ma, 1) && NZ(mb, 0), a[0], b[1], a[1], b[0]);
}
static inline __attribute__((always_inline)) int cross_mask(int ma, int mb) {
  int o = 0;
  for (int i = 0; i < 3; i++) {
    const int j = (i + 1) % 3, l = (i + 2) % 3;
    if ((NZ(ma, j) && NZ(mb, l)) || (NZ(ma, l) && NZ(mb, j))) o |= 1 << i;
  }
  return o;
}

/* o[i] += t[i] for the components of t that mask mt allows. */
static inline __attribute__((always_inline)) void add_nz(int mt, const double *t, double *o) {
  for (int i = 0; i < 3; i++)
    if (NZ(mt, i)) o[i] += t[i];
}

/* The local rotation R~ = RotX(alpha) RotZ(theta) of link p and the
 * origin r = RotX(alpha) (a, 0, d) of link p in the frame of link p-1, for
 * a fixed quarter turn qt of alpha (one copy per case, as in
 * kinematics.c). For a quarter turn RotX(alpha) e3 is +-e3 (qt even) or
 * +-e2 (qt odd), so r has the mask r_mask(qt, ha, hd) with ha, hd: a, d
 * may be nonzero. */
typedef struct {
  double ca, sa, s, c, r[3];
} local_rot;

static inline __attribute__((always_inline)) int r_mask(int qt, int ha, int hd) {
  return ha | (hd ? (qt < 0 ? 6 : qt % 2 ? 2 : 4) : 0);
}

static inline __attribute__((always_inline)) local_rot local(int qt, const cd_rne_link *c,
                                                             const double *sct) {
  local_rot t = {c->ca, c->sa, sct[0], sct[1], {c->a, 0, 0}};
  cd_rotx_col(qt, t.ca, t.sa, 0, sct[2], &t.r[1], &t.r[2]);
  return t;
}

/* y = R~^T x = RotZ(theta)^T RotX(alpha)^T x: a vector of frame p-1 in the
 * frame of link p. */
static inline __attribute__((always_inline)) void to_child(int qt, const local_rot *t,
                                                           const double *x, double *y) {
  double u1, u2;
  cd_rotx_row(qt, t->ca, t->sa, x[1], x[2], &u1, &u2);
  y[0] = t->c * x[0] + t->s * u1;
  y[1] = t->c * u1 - t->s * x[0];
  y[2] = u2;
}

/* y = R~ x = RotX(alpha) RotZ(theta) x: a vector of frame p in the frame of
 * link p-1. */
static inline __attribute__((always_inline)) void to_parent(int qt, const local_rot *t,
                                                            const double *x, double *y) {
  y[0] = t->c * x[0] - t->s * x[1];
  cd_rotx_col(qt, t->ca, t->sa, t->s * x[0] + t->c * x[1], x[2], &y[1], &y[2]);
}

/* Link p's motion y from its parent's x: with
 * r the origin of p in frame p-1, ao_p = R~^T (ao + wd x r + w x (w x r))
 * [+ 2 w_p x e3 v + e3 u, prismatic], w_p = R~^T w [+ e3 v], wd_p = R~^T
 * wd [+ e3 u + (R~^T w) x e3 v, revolute]; v, u the joint's rate and
 * acceleration; the joint's sine, cosine and d first (cd_kin_joint). qt,
 * pr (prismatic), ha, hd (a, d may be nonzero): the link's kind (cd_rne_link). */
static inline __attribute__((always_inline)) void
link_out(int qt, int pr, int ha, int hd, const cd_rne_link *c, cd_kin *k, int p, double qj,
         double v, double u, const cd_link_motion *x, cd_link_motion *y) {
  if (pr)
    cd_kin_joint_prism(k, p, c->theta0, c->d0, qj);
  else
    cd_kin_joint_rev(k, p, c->theta0, c->d0, qj);
  const local_rot t = local(qt, c, k->sct[p]);
  const int rm = r_mask(qt, ha, hd);
  double acc[3] = {x->ao[0], x->ao[1], x->ao[2]};
  if (rm) {
    double t1[3], t2[3], t3[3];
    cross_nz(7, rm, x->wd, t.r, t1);
    cross_nz(7, rm, x->w, t.r, t2);
    cross_nz(7, cross_mask(7, rm), x->w, t2, t3);
    add_nz(cross_mask(7, rm), t1, acc);
    add_nz(cross_mask(7, cross_mask(7, rm)), t3, acc);
  }
  to_child(qt, &t, acc, y->ao);
  to_child(qt, &t, x->w, y->w);
  to_child(qt, &t, x->wd, y->wd);
  if (pr) {
    y->ao[0] += 2 * v * y->w[1];
    y->ao[1] -= 2 * v * y->w[0];
    y->ao[2] += u;
  } else {
    y->wd[0] += v * y->w[1];
    y->wd[1] -= v * y->w[0];
    y->wd[2] += u;
    y->w[2] += v;
  }
}

/* Link p's d'Alembert force f = m ao + wd x h + w x (w x h) and moment
 * about its origin n = Io wd + w x (Io w) + h x ao (h = m c the first
 * moment with mask hm; diag: Io diagonal): the link's load kind (cd_rne_link). */
static inline __attribute__((always_inline)) void
link_load(int hm, int diag, const cd_rne_link *c, const cd_link_motion *b, cd_link_load *out) {
  const double *h = c->h, *Io = c->Io, mass = c->mass;
  double *F = out->f, *N = out->n, Iw[3], Iwd[3], t1[3];
  for (int i = 0; i < 3; i++) F[i] = mass * b->ao[i];
  if (hm) {
    double t2[3], t3[3];
    cross_nz(7, hm, b->wd, h, t1);
    cross_nz(7, hm, b->w, h, t2);
    cross_nz(7, cross_mask(7, hm), b->w, t2, t3);
    add_nz(cross_mask(7, hm), t1, F);
    add_nz(cross_mask(7, cross_mask(7, hm)), t3, F);
  }
  if (diag) /* the zero products left out: the same sums */
    for (int i = 0; i < 3; i++) Iw[i] = Io[4 * i] * b->w[i], Iwd[i] = Io[4 * i] * b->wd[i];
  else
    for (int i = 0; i < 3; i++) {
      Iw[i] = Io[3 * i] * b->w[0] + Io[3 * i + 1] * b->w[1] + Io[3 * i + 2] * b->w[2];
      Iwd[i] = Io[3 * i] * b->wd[0] + Io[3 * i + 1] * b->wd[1] + Io[3 * i + 2] * b->wd[2];
    }
  cross(b->w, Iw, t1);
  for (int i = 0; i < 3; i++) N[i] = Iwd[i] + t1[i];
  if (hm) {
    double t2[3];
    cross_nz(hm, 7, h, b->ao, t2);
    add_nz(cross_mask(hm, 7), t2, N);
  }
}

/* f, n (the force and moment that link p passes to its parent, about its
 * origin, in frame p) moved into frame p-1 and added to the parent's own
 * load ld: f <- ld.f + R~ f, n <- ld.n + R~ n + r x R~ f. qt, ha, hd as in
 * link_out. */
static inline __attribute__((always_inline)) void
link_in_nz(int qt, int ha, int hd, const cd_rne_link *c, const double *sct, const cd_link_load *ld,
           double *f, double *n) {
  const local_rot t = local(qt, c, sct);
  const int rm = r_mask(qt, ha, hd);
  double fc[3], nc[3];
  to_parent(qt, &t, f, fc);
  to_parent(qt, &t, n, nc);
  for (int i = 0; i < 3; i++) f[i] = ld->f[i] + fc[i], n[i] = ld->n[i] + nc[i];
  if (rm) {
    double rf[3];
    cross_nz(rm, 7, t.r, fc, rf);
    add_nz(cross_mask(rm, 7), rf, n);
  }
}

/* One case per link kind K (cd_rne_link.kind), each calling RNE_LINK(qt, pr,
 * ha, hd) with constants (the caller defines RNE_LINK). */
#define RNE_LINK_CASE(K)                                                                           \
  case (K):                                                                                        \
    RNE_LINK(((K) / 6 == 4 ? -1 : (K) / 6), ((K) % 6 >= 4), ((K) % 2), ((K) % 6 >= 2));            \
    break;
#define RNE_LINK_CASES6(K)                                                                         \
  RNE_LINK_CASE((K))                                                                               \
  RNE_LINK_CASE((K) + 1)                                                                           \
  RNE_LINK_CASE((K) + 2) RNE_LINK_CASE((K) + 3) RNE_LINK_CASE((K) + 4) RNE_LINK_CASE((K) + 5)
#define RNE_LINK_CASES                                                                             \
  RNE_LINK_CASES6(0) RNE_LINK_CASES6(6) RNE_LINK_CASES6(12) RNE_LINK_CASES6(18) RNE_LINK_CASES6(24)
/* One case per load kind K (cd_rne_link.load), each calling RNE_LOAD(hm, diag). */
#define RNE_LOAD_CASE(K)                                                                           \
  case (K):                                                                                        \
    RNE_LOAD((K) / 2, (K) % 2);                                                                    \
    break;
#define RNE_LOAD_CASES4(K)                                                                         \
  RNE_LOAD_CASE((K)) RNE_LOAD_CASE((K) + 1) RNE_LOAD_CASE((K) + 2) RNE_LOAD_CASE((K) + 3)
#define RNE_LOAD_CASES RNE_LOAD_CASES4(0) RNE_LOAD_CASES4(4) RNE_LOAD_CASES4(8) RNE_LOAD_CASES4(12)

/* k->L and k->sc at the base angles of q (the given ones for a rigid base):
 * what cd_kin_base gives for large angles, without the partials L_k. */
static inline __attribute__((always_inline)) void base_rotation(const cd_model *m, const double *q,
                                                                cd_kin *k) {
  const double *a = m->rigid ? m->qf0 + 3 : q + 3;
  for (int i = 0; i < 3; i++) cd_trig_sc(&k->trig, 3 + i, a[i], &k->sc[i][0], &k->sc[i][1]);
  cd_rotation_zyx((const double(*)[2])k->sc, k->L);
}

/* x = L^T y (a world vector in the base frame) and y = L x. */
static void base_in(const double *L, const double *y, double *x) {
  for (int i = 0; i < 3; i++) x[i] = L[i] * y[0] + L[3 + i] * y[1] + L[6 + i] * y[2];
}
static void base_out(const double *L, const double *x, double *y) {
  for (int i = 0; i < 3; i++) y[i] = L[3 * i] * x[0] + L[3 * i + 1] * x[1] + L[3 * i + 2] * x[2];
}

/* The generalised force of a force f and moment n (about the base origin,
 * in the base frame) on the base coordinates: the world force on the
 * translations, u_k . (world moment) on angle k . */
static inline __attribute__((always_inline)) void base_project(const cd_kin *k, const double *f,
                                                               const double *n, double *out) {
  double fw[3], nw[3];
  base_out(k->L, f, fw);
  base_out(k->L, n, nw);
  const double sps = k->sc[0][0], cps = k->sc[0][1], *L = k->L;
  for (int i = 0; i < 3; i++) out[i] = fw[i];
  out[3] = nw[2];
  out[4] = -sps * nw[0] + cps * nw[1];
  out[5] = L[0] * nw[0] + L[3] * nw[1] + L[6] * nw[2];
}

CD_HOT void cd_dyn_recursive(const cd_model *m, const double *q, const double *qd,
                             const double *qdd, cd_kin *k, double *tau) {
  const int nl = m->nlink, nb = m->nb;
  const cd_rne_link *rl = m->rne;
  cd_link_motion *lm = k->lm;
  double(*sct)[3] = k->sct;
  /* the base's motion in its own frame: w = sum_k u_k a'_k, angular
   * acceleration sum_k u_k a''_k + al (world), origin acceleration x'' +
   * g e3 (a rigid base: at rest, its L and g L^T e3 from the model) */
  double *w = k->w0;
  w[0] = w[1] = w[2] = 0;
  if (m->rigid) {
    memcpy(k->L, m->rigid_L, sizeof k->L);
    memcpy(k->sc, m->rigid_sc, sizeof k->sc);
    for (int i = 0; i < 3; i++) lm[0].w[i] = 0, lm[0].wd[i] = 0, lm[0].ao[i] = m->rigid_ao[i];
  } else {
    double al[3], wd[3], ao[3];
    base_rotation(m, q, k);
    const double *add = qdd + 3, *L = k->L;
    cd_base_rates(k, qd + 3, w, al);
    /* u_psi = e_z, u_theta = (-sin psi, cos psi, 0), u_phi = L e_x */
    const double sps = k->sc[0][0], cps = k->sc[0][1];
    wd[0] = al[0] - sps * add[1] + L[0] * add[2];
    wd[1] = al[1] + cps * add[1] + L[3] * add[2];
    wd[2] = al[2] + add[0] + L[6] * add[2];
    for (int i = 0; i < 3; i++) ao[i] = qdd[i];
    ao[2] += m->g;
    base_in(L, w, lm[0].w);
    base_in(L, wd, lm[0].wd);
    base_in(L, ao, lm[0].ao);
  }
  /* out along the chain: each link's motion from its parent's (link_out) */
#define RNE_LINK(qt, pr, ha, hd)                                                                   \
  link_out(qt, pr, ha, hd, &rl[p], k, p, q[j], qd[j], qdd[j], &lm[p - 1], &lm[p])
  for (int p = 1; p < nl; p++) {
    const int j = nb + p - 1;
    switch (rl[p].kind) {
      RNE_LINK_CASES
    default: __builtin_unreachable();
    }
  }
#undef RNE_LINK
  /* back in: f_p = F_p + R~ f_{p+1}, n_p = N_p + R~ n_{p+1} + r_{p+1} x R~
   * f_{p+1} (F, N link p's load, link_load, formed here: its products fill
   * the wait for the sums of the links beyond); tau = e3 . n (revolute) or
   * e3 . f (prismatic); a rigid base's own load acts on no coordinate */
  cd_link_load F;
  double f[3], n[3];
#define RNE_LOAD(hm, diag) link_load(hm, diag, &rl[o], &lm[o], &F)
  {
    const int o = nl - 1;
    switch (rl[o].load) {
      RNE_LOAD_CASES
    default: __builtin_unreachable();
    }
  }
  for (int i = 0; i < 3; i++) f[i] = F.f[i], n[i] = F.n[i];
#define RNE_LINK(qt, pr, ha, hd)                                                                   \
  do {                                                                                             \
    tau[nb + p - 1] = (pr) ? f[2] : n[2];                                                          \
    if (in) link_in_nz(qt, ha, hd, &rl[p], sct[p], &F, f, n);                                      \
  } while (0)
  for (int p = nl - 1; p >= 1; p--) {
    const int o = p - 1, in = p > 1 || !m->rigid;
    if (in) switch (rl[o].load) {
        RNE_LOAD_CASES
      default: __builtin_unreachable();
      }
    switch (rl[p].kind) {
      RNE_LINK_CASES
    default: __builtin_unreachable();
    }
  }
#undef RNE_LINK
#undef RNE_LOAD
  if (!m->rigid) base_project(k, f, n, tau);
}

/* Composite body of links p..n (mass cm, first moment ch, inertia tensor cI
 * about the origin, all in frame p) moved into the frame of link p-1 and
 * added to the composite there: with g = R~ ch, h += g + cm r and
 * I += R~ cI R~^T + cm (|r|^2 E - r r^T) + 2 (r . g) E - g r^T - r g^T. */
static inline __attribute__((always_inline)) void composite_in(int qt, const cd_model *m,
                                                               const cd_kin *k, int p, double cm,
                                                               const double *ch, const double *cI,
                                                               double *h, double *I) {
  const local_rot t = local(qt, &m->rne[p], k->sct[p]);
  double X[9], col[3], y[3], g[3];
  /* X = R~ cI (column by column), then R~ cI R~^T row i = R~ (row i of X) */
  for (int c = 0; c < 3; c++) {
    const double x[3] = {cI[c], cI[3 + c], cI[6 + c]};
    to_parent(qt, &t, x, col);
    for (int r = 0; r < 3; r++) X[3 * r + c] = col[r];
  }
  const double *r = t.r;
  to_parent(qt, &t, ch, g);
  const double rr = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
  const double rg = r[0] * g[0] + r[1] * g[1] + r[2] * g[2];
  for (int i = 0; i < 3; i++) {
    to_parent(qt, &t, X + 3 * i, y);
    for (int j = 0; j < 3; j++)
      I[3 * i + j] += y[j] + cm * ((i == j ? rr : 0) - r[i] * r[j]) + (i == j ? 2 * rg : 0) -
                      g[i] * r[j] - r[i] * g[j];
    h[i] += g[i] + cm * r[i];
  }
}

/* The composite body of links p..n in frame p: link p's own (H_p, I_o)
 * plus the composite of p+1.. moved in by composite_in. */
static inline __attribute__((always_inline)) void
composite(const cd_model *m, const cd_kin *k, int p, double *cm, double (*ch)[3], double (*cI)[9]) {
  const double *H = m->H[p];
  cm[p] = H[15], ch[p][0] = H[3], ch[p][1] = H[7], ch[p][2] = H[11];
  for (int e = 0; e < 9; e++) cI[p][e] = m->Io[p][e];
  if (p + 1 >= m->nlink) return;
  const int c = p + 1;
  cm[p] += cm[c];
  switch (m->quarter[c]) {
  case 0: composite_in(0, m, k, c, cm[c], ch[c], cI[c], ch[p], cI[p]); break;
  case 1: composite_in(1, m, k, c, cm[c], ch[c], cI[c], ch[p], cI[p]); break;
  case 2: composite_in(2, m, k, c, cm[c], ch[c], cI[c], ch[p], cI[p]); break;
  case 3: composite_in(3, m, k, c, cm[c], ch[c], cI[c], ch[p], cI[p]); break;
  default: composite_in(-1, m, k, c, cm[c], ch[c], cI[c], ch[p], cI[p]); break;
  }
}

/* The mass matrix A(q) (nq x nq) for an orthogonal base rotation by the
 * composite-rigid-body form of the same mechanics: column j is the
 * generalised force of the momentum rate that a unit acceleration of
 * coordinate j gives the composite body of the links it moves (links
 * o(j)..n, o(j) its owner link; f = cm e3, n = ch x e3 for a prismatic
 * joint, f = e3 x ch, n = cI e3 for a revolute one; for the base the
 * whole crane under a unit acceleration along a world axis or about a
 * rotation axis u_k), carried in to the base as cd_dyn_recursive carries
 * the d'Alembert forces, A_ij = its force on coordinate i at every link
 * passed (o(i) <= o(j)). tests/engine/test_fast_paths.c compares it with
 * cd_dyn_mass (the trace form); engine/README.md derives it. */
CD_HOT void cd_dyn_mass_recursive(const cd_model *m, const double *q, cd_kin *k, double *A) {
  const int nl = m->nlink, nb = m->nb, n = m->nq;
  double *cm = k->cm, (*ch)[3] = k->ch, (*cI)[9] = k->cI;
  base_rotation(m, q, k);
  for (int p = 1; p < nl; p++) cd_kin_joint(m, k, p, q[nb + p - 1]);
  for (int p = nl - 1; p >= 1; p--) composite(m, k, p, cm, ch, cI);
  composite(m, k, 0, cm, ch, cI);
  /* the joints' columns */
  for (int o = 1; o < nl; o++) {
    const int j = nb + o - 1;
    const double *c = ch[o], *I = cI[o];
    double f[3], nn[3];
    if (m->prismatic[o]) {
      f[0] = 0, f[1] = 0, f[2] = cm[o];
      nn[0] = c[1], nn[1] = -c[0], nn[2] = 0;
    } else {
      f[0] = -c[1], f[1] = c[0], f[2] = 0;
      nn[0] = I[2], nn[1] = I[5], nn[2] = I[8];
    }
    A[n * j + j] = m->prismatic[o] ? f[2] : nn[2];
    /* in to the base (a rigid one: to link 1), moved as the recursion moves
     * its loads, with nothing of the links' own added */
    static const cd_link_load none = {{0, 0, 0}, {0, 0, 0}};
    for (int p = o; p > (nb ? 0 : 1); p--) {
#define RNE_LINK(qt, pr, ha, hd) link_in_nz(qt, ha, hd, &m->rne[p], k->sct[p], &none, f, nn)
      switch (m->rne[p].kind) {
        RNE_LINK_CASES
      default: __builtin_unreachable();
      }
#undef RNE_LINK
      if (p > 1) {
        const int i = nb + p - 2;
        A[n * i + j] = A[n * j + i] = m->prismatic[p - 1] ? f[2] : nn[2];
      }
    }
    if (nb) {
      double t[6];
      base_project(k, f, nn, t);
      for (int i = 0; i < 6; i++) A[n * i + j] = A[n * j + i] = t[i];
    }
  }
  if (!nb) return;
  /* the base's columns: the whole crane (composite of link 0) under a unit
   * acceleration along world axis j (v = L^T e_j in the base frame) or
   * about rotation axis u_k (w = L^T u_k: e_z, (-sin psi, cos psi, 0), L e_x) */
  const double *L = k->L, *c = ch[0], *I = cI[0], sps = k->sc[0][0], cps = k->sc[0][1];
  for (int j = 0; j < 6; j++) {
    double v[3], f[3], nn[3], t[6];
    if (j < 3) {
      for (int i = 0; i < 3; i++) v[i] = L[3 * j + i];
      for (int i = 0; i < 3; i++) f[i] = cm[0] * v[i];
      cross(c, v, nn);
    } else {
      if (j == 3)
        for (int i = 0; i < 3; i++) v[i] = L[6 + i];
      else if (j == 4)
        for (int i = 0; i < 3; i++) v[i] = -sps * L[i] + cps * L[3 + i];
      else
        v[0] = 1, v[1] = 0, v[2] = 0;
      cross(v, c, f);
      for (int i = 0; i < 3; i++)
        nn[i] = I[3 * i] * v[0] + I[3 * i + 1] * v[1] + I[3 * i + 2] * v[2];
    }
    base_project(k, f, nn, t);
    for (int i = 0; i <= j; i++) A[n * i + j] = A[n * j + i] = t[i];
  }
}
