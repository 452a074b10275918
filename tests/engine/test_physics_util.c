/* Helpers of the physics tests: spec variants, independent energies and
 * measurements (see test_physics_util.h). The energies use only the spec's
 * masses, centres and inertia tensors and the frames of cd_kin_frames. */
#include "test_physics_util.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "util.h"

/* Finite-difference step of the frames' time derivative (5-point stencil):
 * truncation ~h^4/30 |B^(5)| ~ 1e-13 m/s for link lengths ~10 m and rates
 * ~1 1/s, rounding ~1.5 eps |B| / h ~ 2e-12 m/s: both far below the
 * velocities (~1 m/s). */
#define FD_H 1e-3

cJSON *pu_ref_json(void) {
  char *j = tu_read_file("data/paper-crane.json", NULL);
  CHECK(j != NULL);
  cJSON *root = j ? cJSON_Parse(j) : NULL;
  free(j);
  CHECK(root != NULL);
  return root;
}

cJSON *pu_link(cJSON *root, const char *name) {
  cJSON *l;
  cJSON_ArrayForEach(l, cJSON_GetObjectItem(root, "links")) {
    const cJSON *n = cJSON_GetObjectItem(l, "name");
    if (cJSON_IsString(n) && !strcmp(n->valuestring, name)) return l;
  }
  CHECK_MSG(0, "no link %s", name);
  return NULL;
}

void pu_set_num(cJSON *obj, const char *key, double v) {
  if (cJSON_GetObjectItem(obj, key))
    cJSON_ReplaceItemInObject(obj, key, cJSON_CreateNumber(v));
  else
    cJSON_AddNumberToObject(obj, key, v);
}

void pu_set_str(cJSON *obj, const char *key, const char *v) {
  if (cJSON_GetObjectItem(obj, key))
    cJSON_ReplaceItemInObject(obj, key, cJSON_CreateString(v));
  else
    cJSON_AddStringToObject(obj, key, v);
}

void pu_set_vec(cJSON *obj, const char *key, const double *v, int n) {
  cJSON *a = cJSON_CreateDoubleArray(v, n);
  if (cJSON_GetObjectItem(obj, key))
    cJSON_ReplaceItemInObject(obj, key, a);
  else
    cJSON_AddItemToObject(obj, key, a);
}

void pu_hold_drives(cJSON *root) {
  cJSON *l;
  cJSON_ArrayForEach(l, cJSON_GetObjectItem(root, "links")) {
    cJSON *dr = cJSON_GetObjectItem(l, "drive");
    if (!dr) continue;
    pu_set_num(dr, "to", cJSON_GetObjectItem(dr, "from")->valuedouble);
  }
}

void pu_scale_sdes(cJSON *root, double cs, double b) {
  cJSON *e;
  static const char *const ax[3] = {"x", "y", "z"};
  cJSON_ArrayForEach(e, cJSON_GetObjectItem(cJSON_GetObjectItem(root, "base"), "sdes")) {
    for (int a = 0; a < 3; a++) {
      cJSON *x = cJSON_GetObjectItem(e, ax[a]);
      if (!x) continue;
      pu_set_num(x, "c", cJSON_GetObjectItem(x, "c")->valuedouble * cs);
      pu_set_num(x, "b", b);
    }
  }
}

cd_model *pu_model(const cJSON *root) {
  char *txt = cJSON_PrintUnformatted(root);
  cd_model *m = pu_model_text(txt);
  free(txt);
  return m;
}

cd_model *pu_model_text(const char *json) {
  cd_model *m = tu_model_from_json(json);
  CHECK(m != NULL);
  return m;
}

void pu_from_full(const cd_model *m, const double *qf, double *q) {
  const int off = m->rigid ? 6 : 0;
  for (int i = 0; i < m->nq; i++) q[i] = qf[i + off];
}

/* Frames at generalised q into a caller's kin. */
static void frames(const cd_model *m, const double *q, cd_kin *k) {
  double *qf = k->qf;
  cd_model_full_pose(m, q, qf);
  cd_kin_init(k); /* no cached sines: every evaluation from scratch */
  cd_kin_frames(m, qf, k);
}

void pu_frames(const cd_model *m, const double *q, double (*B)[12]) {
  TU_KIN(k, m);
  frames(m, q, &k);
  memcpy(B, k.B, sizeof(double) * 12 * m->nlink);
}

/* One rigid body of the model: the link's own mass or one load. */
typedef struct {
  int link;
  double mass, c[3], I[9]; /* kg, m (link frame), kg m^2 about c */
} body;

/* Inertia tensor (3x3) from [Ixx Iyy Izz Ixy Ixz Iyz]. */
static void tensor(const double *in, double *I) {
  const double T[9] = {in[0], in[3], in[4], in[3], in[1], in[5], in[4], in[5], in[2]};
  memcpy(I, T, sizeof T);
}

/* All bodies of the spec; returns their count. Loads at a "com" point sit
 * at the centre of the link's own mass and its other loads. */
static int bodies(const cd_model *m, body *b) {
  const cd_spec *s = cd_model_spec(m);
  int n = 0;
  for (int p = 0; p < s->nlink; p++) {
    const cd_link_spec *l = &s->link[p];
    body *lb = &b[n++];
    lb->link = p, lb->mass = l->mass;
    memcpy(lb->c, l->com, sizeof lb->c);
    tensor(l->inertia, lb->I);
    double mc[3], mt = l->mass;
    for (int i = 0; i < 3; i++) mc[i] = l->mass * l->com[i];
    for (int k = 0; k < s->nload; k++) {
      const cd_point_spec *pt = &s->point[s->load[k].point];
      if (pt->link != p || pt->is_com) continue;
      mt += s->load[k].mass;
      for (int i = 0; i < 3; i++) mc[i] += s->load[k].mass * pt->at[i];
    }
    for (int k = 0; k < s->nload; k++) {
      const cd_point_spec *pt = &s->point[s->load[k].point];
      if (pt->link != p) continue;
      body *x = &b[n++];
      x->link = p, x->mass = s->load[k].mass;
      for (int i = 0; i < 3; i++) x->c[i] = pt->is_com ? mc[i] / mt : pt->at[i];
      tensor(s->load[k].inertia, x->I);
    }
  }
  return n;
}

/* Position of the body-fixed point c of link frame B in {O}. */
static void apply(const double *B, const double *c, double *r) {
  for (int i = 0; i < 3; i++)
    r[i] = B[F(i, 0)] * c[0] + B[F(i, 1)] * c[1] + B[F(i, 2)] * c[2] + B[F(i, 3)];
}

/* Frames B and their time derivatives Bd along q + s qd (5-point). */
static void frames_rate(const cd_model *m, const double *q, const double *qd, cd_kin *k,
                        double (*Bd)[12]) {
  static const double w[5] = {1, -8, 0, 8, -1};
  double qs[T_MAX_COORDS];
  TU_KIN(ks, m);
  memset(Bd, 0, sizeof(double) * 12 * m->nlink);
  for (int j = 0; j < 5; j++) {
    if (j == 2) continue;
    for (int i = 0; i < m->nq; i++) qs[i] = q[i] + (j - 2) * FD_H * qd[i];
    frames(m, qs, &ks);
    for (int p = 0; p < m->nlink; p++)
      for (int e = 0; e < 12; e++) Bd[p][e] += w[j] * ks.B[p][e] / (12 * FD_H);
  }
  frames(m, q, k);
}

double pu_kinetic_H(const cd_model *m, const double *q, const double *qd) {
  body b[T_MAX_LINKS + T_MAX_LOADS];
  const int nb = bodies(m, b);
  double H[T_MAX_LINKS][16];
  memset(H, 0, sizeof H);
  for (int i = 0; i < nb; i++) {
    /* H = [J m c; m c^T m], J = int r r^T dm = m c c^T + tr(I)/2 E - I */
    double *h = H[b[i].link];
    const double tr2 = 0.5 * (b[i].I[0] + b[i].I[4] + b[i].I[8]);
    for (int r = 0; r < 3; r++) {
      for (int s = 0; s < 3; s++)
        h[4 * r + s] += b[i].mass * b[i].c[r] * b[i].c[s] + (r == s ? tr2 : 0) - b[i].I[3 * r + s];
      h[4 * r + 3] += b[i].mass * b[i].c[r];
      h[12 + r] += b[i].mass * b[i].c[r];
    }
    h[15] += b[i].mass;
  }
  TU_KIN(k, m);
  double Bd[T_MAX_LINKS][12];
  frames_rate(m, q, qd, &k, Bd);
  double T = 0;
  for (int p = 0; p < m->nlink; p++)
    for (int a = 0; a < 3; a++)
      for (int r = 0; r < 4; r++)
        for (int s = 0; s < 4; s++) T += 0.5 * Bd[p][F(a, r)] * H[p][4 * r + s] * Bd[p][F(a, s)];
  return T;
}

double pu_kinetic_classic(const cd_model *m, const double *q, const double *qd) {
  body b[T_MAX_LINKS + T_MAX_LOADS];
  const int nb = bodies(m, b);
  TU_KIN(k, m);
  double Bd[T_MAX_LINKS][12];
  frames_rate(m, q, qd, &k, Bd);
  double T = 0;
  for (int i = 0; i < nb; i++) {
    const double *B = k.B[b[i].link], *D = Bd[b[i].link];
    double v[3], W[9], w[3], Iw[3] = {0};
    apply(D, b[i].c, v); /* v = R' c + r_o' */
    /* W = R' R^T = [w]x */
    for (int r = 0; r < 3; r++)
      for (int c = 0; c < 3; c++)
        W[3 * r + c] = D[F(r, 0)] * B[F(c, 0)] + D[F(r, 1)] * B[F(c, 1)] + D[F(r, 2)] * B[F(c, 2)];
    w[0] = 0.5 * (W[7] - W[5]), w[1] = 0.5 * (W[2] - W[6]), w[2] = 0.5 * (W[3] - W[1]);
    /* I_O = R I R^T: w.I_O w = (R^T w).I (R^T w) */
    double wl[3];
    for (int c = 0; c < 3; c++) wl[c] = B[F(0, c)] * w[0] + B[F(1, c)] * w[1] + B[F(2, c)] * w[2];
    for (int r = 0; r < 3; r++)
      for (int c = 0; c < 3; c++) Iw[r] += b[i].I[3 * r + c] * wl[c];
    T += 0.5 * b[i].mass * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) +
         0.5 * (wl[0] * Iw[0] + wl[1] * Iw[1] + wl[2] * Iw[2]);
  }
  return T;
}

double pu_gravity(const cd_model *m, const double *q) {
  body b[T_MAX_LINKS + T_MAX_LOADS];
  const int nb = bodies(m, b);
  TU_KIN(k, m);
  frames(m, q, &k);
  double V = 0;
  for (int i = 0; i < nb; i++) {
    double r[3];
    apply(k.B[b[i].link], b[i].c, r);
    V += b[i].mass * cd_model_spec(m)->gravity * r[2];
  }
  return V;
}

double pu_total_mass(const cd_model *m) {
  body b[T_MAX_LINKS + T_MAX_LOADS];
  const int nb = bodies(m, b);
  double M = 0;
  for (int i = 0; i < nb; i++) M += b[i].mass;
  return M;
}

void pu_link_com_world(const cd_model *m, const double *q, int p, double r[3], double *mass) {
  body b[T_MAX_LINKS + T_MAX_LOADS];
  const int nb = bodies(m, b);
  TU_KIN(k, m);
  frames(m, q, &k);
  double mt = 0, s[3] = {0};
  for (int i = 0; i < nb; i++) {
    if (b[i].link != p) continue;
    double x[3];
    apply(k.B[p], b[i].c, x);
    mt += b[i].mass;
    for (int j = 0; j < 3; j++) s[j] += b[i].mass * x[j];
  }
  for (int j = 0; j < 3; j++) r[j] = s[j] / mt;
  *mass = mt;
}

/* Base frame at the spec's initial base pose. */
static void initial_base(const cd_model *m, double *B0) {
  double qf[T_MAX_COORDS] = {0};
  memcpy(qf, cd_model_spec(m)->base_q0, 6 * sizeof(double));
  TU_KIN(k, m);
  cd_kin_frames(m, qf, &k);
  memcpy(B0, k.B[0], 12 * sizeof(double));
}

double pu_sde_deformation(const cd_model *m, const double *q, int k, int a) {
  const cd_spec *s = cd_model_spec(m);
  if (m->rigid) return 0;
  double B0[12], p[3], r[3], r0[3];
  TU_KIN(kq, m);
  initial_base(m, B0);
  frames(m, q, &kq);
  for (int i = 0; i < 3; i++) p[i] = s->sde[k].at[i] + s->sde[k].e[a].point[i];
  apply(kq.B[0], p, r);
  apply(B0, p, r0);
  return r[a] - r0[a];
}

double pu_springs(const cd_model *m, const double *q) {
  const cd_spec *s = cd_model_spec(m);
  double V = 0;
  if (!m->rigid) {
    double B0[12];
    TU_KIN(k, m);
    initial_base(m, B0);
    frames(m, q, &k);
    for (int e = 0; e < s->nsde; e++)
      for (int a = 0; a < 3; a++) {
        if (!s->sde[e].e[a].present) continue;
        double p[3], r[3], r0[3];
        for (int i = 0; i < 3; i++) p[i] = s->sde[e].at[i] + s->sde[e].e[a].point[i];
        apply(k.B[0], p, r);
        apply(B0, p, r0);
        V += 0.5 * s->sde[e].e[a].c * (r[a] - r0[a]) * (r[a] - r0[a]);
      }
  }
  for (int p = 1; p < s->nlink; p++) {
    const cd_link_spec *l = &s->link[p];
    if (l->driven || !l->has_spring) continue;
    const double x = q[m->nb + p - 1] - l->spring_q0;
    V += 0.5 * l->spring_c * x * x;
  }
  return V;
}

double pu_dissipation(const cd_model *m, const double *q, const double *qd) {
  const cd_spec *s = cd_model_spec(m);
  double D = 0;
  if (!m->rigid) {
    /* d' = e_a . (R' p + r_o'), with the base frame's rate */
    TU_KIN(k, m);
    double Bd[T_MAX_LINKS][12];
    frames_rate(m, q, qd, &k, Bd);
    for (int e = 0; e < s->nsde; e++)
      for (int a = 0; a < 3; a++) {
        if (!s->sde[e].e[a].present) continue;
        double p[3], v[3];
        for (int i = 0; i < 3; i++) p[i] = s->sde[e].at[i] + s->sde[e].e[a].point[i];
        apply(Bd[0], p, v);
        D += 0.5 * s->sde[e].e[a].b * v[a] * v[a];
      }
  }
  for (int p = 1; p < s->nlink; p++) {
    const cd_link_spec *l = &s->link[p];
    if (l->driven || !l->has_spring) continue;
    const double v = qd[m->nb + p - 1];
    D += 0.5 * l->spring_b * v * v;
  }
  return D;
}

double pu_period(const double *t, const double *y, int n, int stride, double y0, int *ncycles) {
  double first = 0, last = 0;
  int nc = 0;
  for (int i = 1; i < n; i++) {
    const double a = y[(size_t)(i - 1) * stride] - y0, b = y[(size_t)i * stride] - y0;
    if (a < 0 && b >= 0) {
      const double tc = t[i - 1] + (t[i] - t[i - 1]) * (-a) / (b - a);
      if (nc == 0) first = tc;
      last = tc;
      nc++;
    }
  }
  if (ncycles) *ncycles = nc - 1;
  return nc >= 2 ? (last - first) / (nc - 1) : 0;
}

double pu_rand(unsigned long long *s) {
  *s ^= *s << 13;
  *s ^= *s >> 7;
  *s ^= *s << 17;
  return (double)(*s >> 11) / (double)(1ULL << 52) * 2 - 1;
}
