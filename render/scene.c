/* Scene of the crane: shapes placed from the link frames, and a camera.
 * Pure: no GL, no globals; the same input gives the same shapes. */
#include "render_int.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Fixed colours of the parts that are not links (rgb). */
static const double COL_BASE[3] = {0.36, 0.39, 0.44};
static const double COL_SPRING[3] = {0.16, 0.42, 0.72};
static const double COL_PAD[3] = {0.30, 0.30, 0.30};
static const double COL_JOINT[3] = {0.22, 0.22, 0.24};
static const double COL_LOAD[3] = {0.55, 0.42, 0.30};
static const double COL_GROUND[3] = {0.93, 0.93, 0.91};

/* Link colours: muted, distinct hues an engineer can tell apart. */
static const double LINK_COLORS[][3] = {
    {0.306, 0.475, 0.655}, /* blue */
    {0.949, 0.557, 0.169}, /* orange */
    {0.349, 0.631, 0.310}, /* green */
    {0.878, 0.706, 0.149}, /* yellow (dark enough for a line on white) */
    {0.690, 0.478, 0.631}, /* purple */
    {0.882, 0.341, 0.349}, /* red */
    {0.612, 0.459, 0.373}, /* brown */
    {0.463, 0.718, 0.698}, /* teal */
};
/* Path / series colours (the same in the 3D paths and the charts). */
static const double SERIES_COLORS[][3] = {
    {0.839, 0.153, 0.157}, /* red */
    {0.122, 0.467, 0.706}, /* blue */
    {0.173, 0.627, 0.173}, /* green */
    {0.580, 0.404, 0.741}, /* purple */
    {1.000, 0.498, 0.055}, /* orange */
    {0.549, 0.337, 0.294}, /* brown */
    {0.890, 0.467, 0.761}, /* pink */
    {0.090, 0.745, 0.812}, /* cyan */
    {0.498, 0.498, 0.498}, /* grey */
    {0.737, 0.741, 0.133}, /* olive */
};

/* Colour of series i (cycles). */
void cd_palette_series(int i, double rgb[3]) {
  int n = (int)(sizeof SERIES_COLORS / sizeof SERIES_COLORS[0]);
  memcpy(rgb, SERIES_COLORS[((i % n) + n) % n], sizeof(double) * 3);
}

/* Colour of chain link p (p >= 1, cycles). */
void cd_palette_link(int p, double rgb[3]) {
  int n = (int)(sizeof LINK_COLORS / sizeof LINK_COLORS[0]);
  int k = p - 1 < 0 ? 0 : p - 1;
  memcpy(rgb, LINK_COLORS[k % n], sizeof(double) * 3);
}

/* Colour of a part that is not a link (CD_PART_*; pads are SUPPORT + 100). */
void cd_palette_part(int part, double rgb[3]) {
  const double *c = COL_GROUND;
  switch (part) {
  case CD_PART_BASE: c = COL_BASE; break;
  case CD_PART_SUPPORT: c = COL_SPRING; break;
  case CD_PART_SUPPORT + 100: c = COL_PAD; break;
  case CD_PART_JOINT: c = COL_JOINT; break;
  case CD_PART_LOAD: c = COL_LOAD; break;
  default: break;
  }
  memcpy(rgb, c, sizeof(double) * 3);
}

/* --------------------------------------------------------- small vectors */
static double dot3(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
static double norm3(const double a[3]) { return sqrt(dot3(a, a)); }
/* c = a x b. */
static void cross3(const double a[3], const double b[3], double c[3]) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}
/* World position of local point p in frame B. */
static void xform(const double *B, const double p[3], double w[3]) {
  for (int i = 0; i < 3; i++)
    w[i] = B[4 * i] * p[0] + B[4 * i + 1] * p[1] + B[4 * i + 2] * p[2] + B[4 * i + 3];
}
/* World direction of local direction v in frame B. */
static void xdir(const double *B, const double v[3], double w[3]) {
  for (int i = 0; i < 3; i++) w[i] = B[4 * i] * v[0] + B[4 * i + 1] * v[1] + B[4 * i + 2] * v[2];
}
static double clampd(double x, double lo, double hi) { return x < lo ? lo : x > hi ? hi : x; }

/* Frame with origin o and z axis along unit z; x chosen from hint. */
static void frame_z(double M[12], const double o[3], const double z[3], const double hint[3]) {
  double x[3], y[3], h[3] = {hint[0], hint[1], hint[2]};
  if (fabs(dot3(h, z)) > 0.9 * norm3(h)) { /* hint too close to z: pick another axis */
    h[0] = fabs(z[0]) < 0.6 ? 1 : 0;
    h[1] = h[0] ? 0 : 1;
    h[2] = 0;
  }
  cross3(h, z, y);
  double ny = norm3(y);
  for (int i = 0; i < 3; i++) y[i] /= ny;
  cross3(y, z, x);
  for (int i = 0; i < 3; i++) {
    M[4 * i] = x[i];
    M[4 * i + 1] = y[i];
    M[4 * i + 2] = z[i];
    M[4 * i + 3] = o[i];
  }
}

/* ------------------------------------------------------------ scene list */
/* An empty scene. */
void cd_scene_init(cd_scene *s) { memset(s, 0, sizeof *s); }

/* Frees the scene's storage and empties it. */
void cd_scene_free(cd_scene *s) {
  free(s->sh);
  free(s->pts);
  free(s->lab);
  cd_scene_init(s);
}

/* Empties the scene but keeps its storage. */
void cd_scene_clear(cd_scene *s) {
  cd_shape *sh = s->sh;
  double *pts = s->pts;
  cd_label *lab = s->lab;
  int cap = s->cap, cappts = s->cappts, caplab = s->caplab;
  memset(s, 0, sizeof *s);
  s->sh = sh;
  s->pts = pts;
  s->lab = lab;
  s->cap = cap;
  s->cappts = cappts;
  s->caplab = caplab;
}

/* Appends a shape; NULL (and s->oom) if out of memory. */
static cd_shape *push(cd_scene *s, int kind, int part, const double rgb[3], float alpha) {
  if (s->nsh == s->cap) {
    int cap = s->cap ? 2 * s->cap : 64;
    cd_shape *n = realloc(s->sh, sizeof *n * (size_t)cap);
    if (!n) {
      s->oom = 1;
      return NULL;
    }
    s->sh = n;
    s->cap = cap;
  }
  cd_shape *h = &s->sh[s->nsh++];
  memset(h, 0, sizeof *h);
  h->body = s->body;
  h->kind = kind;
  h->part = part;
  for (int i = 0; i < 3; i++) h->color[i] = (float)rgb[i];
  h->color[3] = alpha;
  return h;
}

/* Box with centre c, axes columns of R (world), full extents e. */
static void add_box(cd_scene *s, int part, const double rgb[3], float alpha, const double c[3],
                    const double ax[3][3], const double e[3]) {
  cd_shape *h = push(s, CD_SH_BOX, part, rgb, alpha);
  if (!h) return;
  for (int i = 0; i < 3; i++) {
    for (int j = 0; j < 3; j++) h->M[4 * i + j] = ax[j][i];
    h->M[4 * i + 3] = c[i];
    h->size[i] = e[i];
  }
}

/* Cylinder (or cone) from a to b with radius r (nothing if a == b). */
static void add_axial(cd_scene *s, int kind, int part, const double rgb[3], float alpha,
                      const double a[3], const double b[3], double r, const double hint[3]) {
  double z[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
  double L = norm3(z);
  if (L < 1e-9) return;
  for (int i = 0; i < 3; i++) z[i] /= L;
  cd_shape *h = push(s, kind, part, rgb, alpha);
  if (!h) return;
  frame_z(h->M, a, z, hint);
  h->size[0] = r;
  h->size[1] = L;
}

/* Cylinder from a to b with radius r (nothing if a == b). */
static void add_cyl(cd_scene *s, int part, const double rgb[3], float alpha, const double a[3],
                    const double b[3], double r, const double hint[3]) {
  add_axial(s, CD_SH_CYLINDER, part, rgb, alpha, a, b, r, hint);
}

/* Solid cylinder from a to b (radius r) and cone with its base at a and
 * tip at b (base radius r), for the force arrows. */
void cd_scene_add_cylinder(cd_scene *s, int part, const double rgb[3], const double a[3],
                           const double b[3], double r) {
  static const double xh[3] = {1, 0, 0};
  add_axial(s, CD_SH_CYLINDER, part, rgb, 1.0f, a, b, r, xh);
}
void cd_scene_add_cone(cd_scene *s, int part, const double rgb[3], const double a[3],
                       const double b[3], double r) {
  static const double xh[3] = {1, 0, 0};
  add_axial(s, CD_SH_CONE, part, rgb, 1.0f, a, b, r, xh);
}

static void add_sphere(cd_scene *s, int part, const double rgb[3], float alpha, const double c[3],
                       double r) {
  cd_shape *h = push(s, CD_SH_SPHERE, part, rgb, alpha);
  if (!h) return;
  static const double I[12] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};
  memcpy(h->M, I, sizeof I);
  for (int i = 0; i < 3; i++) h->M[4 * i + 3] = c[i];
  h->size[0] = r;
}

/* ------------------------------------------------------------- the crane */
/* Height of the ground: lowest SDE foot at the initial pose, else the base
 * platform's underside. */
double cd_scene_ground_z(const cd_spec *spec, const double *B0) {
  double z = INFINITY;
  for (int k = 0; k < spec->nsde; k++) {
    const cd_sde *e = &spec->sde[k];
    double foot[3] = {e->at[0], e->at[1], e->at[2] - 0.35}, w[3];
    if (e->e[2].present) {
      for (int i = 0; i < 3; i++) foot[i] = e->at[i] + e->e[2].point[i];
      if (e->e[2].point[2] > -0.05)
        foot[2] = e->at[2] - 0.35; /* degenerate: draw a spring anyway */
    }
    xform(B0, foot, w);
    if (w[2] < z) z = w[2];
  }
  if (z == INFINITY) {
    double p[3] = {0, 0, -0.4}, w[3];
    xform(B0, p, w);
    z = w[2];
  }
  return z;
}

/* Base platform sized from the SDE positions, and the supports: springs
 * from the platform down to ground pads fixed where they stood initially. */
static void add_base(cd_scene *s, const cd_pose *p) {
  const cd_spec *sp = p->spec;
  const double *B = p->B[0];
  double lo[3] = {-1.0, -1.0, -0.4}, hi[3] = {1.0, 1.0, 0.0};
  if (sp->nsde >= 2) {
    lo[0] = lo[1] = INFINITY;
    hi[0] = hi[1] = -INFINITY;
    lo[2] = 0;
    for (int k = 0; k < sp->nsde; k++) {
      const double *a = sp->sde[k].at;
      for (int i = 0; i < 2; i++) {
        if (a[i] < lo[i]) lo[i] = a[i];
        if (a[i] > hi[i]) hi[i] = a[i];
      }
      if (a[2] < lo[2]) lo[2] = a[2];
    }
    for (int i = 0; i < 2; i++) lo[i] -= 0.25, hi[i] += 0.25;
    /* a deck of 55% of the SDE depth; outrigger feet fill the rest */
    lo[2] = fmin(-0.12, 0.55 * lo[2]);
    hi[2] = 0;
  }
  /* the base's own visual: colour, a box of given extents (top at the
   * origin), or none */
  const cd_visual *vis = &sp->link[0].visual;
  double col[3];
  memcpy(col, vis->has_color ? vis->color : COL_BASE, sizeof col);
  if (vis->shape == CD_SHAPE_BOX && vis->has_size) {
    for (int i = 0; i < 2; i++) lo[i] = -vis->size[i] / 2, hi[i] = vis->size[i] / 2;
    lo[2] = -vis->size[2], hi[2] = 0;
  }
  double c[3] = {(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2}, wc[3];
  double e[3] = {hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]};
  double ax[3][3];
  for (int j = 0; j < 3; j++) {
    double v[3] = {j == 0, j == 1, j == 2};
    xdir(B, v, ax[j]);
  }
  xform(B, c, wc);
  if (vis->shape != CD_SHAPE_NONE) add_box(s, CD_PART_BASE, col, p->alpha, wc, ax, e);

  double gz = cd_scene_ground_z(sp, p->B0);
  static const double up[3] = {0, 0, 1}, xh[3] = {1, 0, 0};
  for (int k = 0; k < sp->nsde; k++) {
    const cd_sde *d = &sp->sde[k];
    double top[3], foot0[3], f[3] = {d->at[0], d->at[1], d->at[2]};
    if (d->e[2].present) {
      f[0] += d->e[2].point[0];
      f[1] += d->e[2].point[1];
    }
    xform(B, d->at, top);
    xform(p->B0, f, foot0);
    if (d->at[2] < lo[2] && vis->shape != CD_SHAPE_NONE) { /* outrigger foot down to the SDE */
      double fc[3] = {d->at[0], d->at[1], 0.5 * (d->at[2] + lo[2])}, fw[3];
      double fe[3] = {0.34, 0.34, lo[2] - d->at[2]};
      xform(B, fc, fw);
      add_box(s, CD_PART_BASE, col, p->alpha, fw, ax, fe);
    }
    double pad = 0.06, bot[3] = {foot0[0], foot0[1], gz + pad};
    double padlo[3] = {foot0[0], foot0[1], gz};
    s->body = CD_BODY_GROUND; /* the pads stay where they stood */
    add_cyl(s, CD_PART_SUPPORT, COL_PAD, p->alpha, padlo, bot, 0.28, xh);
    s->body = CD_BODY_SUPPORT + k; /* pad to base: stretches */
    if (sp->support == CD_SUPPORT_RIGID) {
      add_cyl(s, CD_PART_SUPPORT, COL_PAD, p->alpha, bot, top, 0.08, xh);
      s->body = 0;
      continue;
    }
    double L = top[2] - bot[2];
    if (L <= 0.02) continue; /* lifted below the pad: nothing to draw */
    cd_shape *h = push(s, CD_SH_SPRING, CD_PART_SUPPORT, COL_SPRING, p->alpha);
    if (!h) return;
    double z[3] = {top[0] - bot[0], top[1] - bot[1], top[2] - bot[2]};
    double n = norm3(z);
    for (int i = 0; i < 3; i++) z[i] /= n;
    frame_z(h->M, bot, z, xh);
    h->size[0] = 0.15;
    h->size[1] = n;
    h->size[2] = 4;
    h->width = 0.035;
    (void)up;
  }
}

/* Body segment of link p in its own frame: from the origin to v. The body
 * of a uniform link has its centre of mass in the middle, so 2*com; the
 * next joint's origin when that joint is revolute (fixed in this link);
 * the foot of the link's own offset d along its joint axis. The longest
 * candidate that points the way the centre of mass lies (within 30 deg),
 * or the longest of all when the centre of mass is at the origin. */
static void link_segment(const cd_pose *p, int k, double v[3]) {
  const cd_spec *sp = p->spec;
  const cd_link_spec *L = &sp->link[k];
  const double *B = p->B[k];
  double cand[3][3], c2[3];
  int nc = 0;
  for (int i = 0; i < 3; i++) c2[i] = 2 * L->com[i];
  memcpy(cand[nc++], c2, sizeof c2);
  if (k + 1 < sp->nlink && sp->link[k + 1].joint == CD_JOINT_REVOLUTE) {
    const double *N = p->B[k + 1];
    double dw[3] = {N[3] - B[3], N[7] - B[7], N[11] - B[11]};
    for (int i = 0; i < 3; i++) cand[nc][i] = B[i] * dw[0] + B[4 + i] * dw[1] + B[8 + i] * dw[2];
    nc++;
  }
  if (L->joint == CD_JOINT_REVOLUTE) {
    cand[nc][0] = cand[nc][1] = 0;
    cand[nc][2] = -L->d;
    nc++;
  }
  double nc2 = norm3(c2), best = -1;
  v[0] = v[1] = v[2] = 0;
  for (int j = 0; j < nc; j++) {
    double n = norm3(cand[j]);
    if (nc2 > 0.02 && dot3(cand[j], c2) < cos(M_PI / 6) * n * nc2) continue;
    if (n > best + 1e-9) best = n, memcpy(v, cand[j], sizeof cand[j]);
  }
}

/* Width of a link's cross-section from its mass per length (m). */
static double link_width(const cd_link_spec *L, double len) {
  double rho = L->mass / (len > 0.2 ? len : 0.2);
  return clampd(0.025 * sqrt(rho), 0.06, 0.6);
}

/* Does a load hang at point k? */
static int point_has_load(const cd_spec *sp, int k) {
  for (int i = 0; i < sp->nload; i++)
    if (sp->load[i].point == k) return 1;
  return 0;
}

/* One chain link: its body (box or cylinder), joint pin and brackets out to
 * the points fixed on it that lie off its axis (a grab's jaws). */
static void add_link(cd_scene *s, const cd_pose *p, int k) {
  const cd_link_spec *L = &p->spec->link[k];
  const double *B = p->B[k];
  double rgb[3];
  cd_palette_link(k, rgb);
  if (L->visual.has_color) memcpy(rgb, L->visual.color, sizeof rgb);
  int part = CD_PART_LINK + k;
  if (L->visual.shape == CD_SHAPE_NONE) return;
  double v[3];
  link_segment(p, k, v);
  double len = norm3(v);
  double w = link_width(L, len);
  double o[3] = {B[3], B[7], B[11]};
  double zax[3] = {B[2], B[6], B[10]}, xax[3] = {B[0], B[4], B[8]};

  /* joint pin along the joint axis (revolute) */
  if (L->joint == CD_JOINT_REVOLUTE) {
    double a[3], b[3], hl = 0.65 * w;
    for (int i = 0; i < 3; i++) a[i] = o[i] - hl * zax[i], b[i] = o[i] + hl * zax[i];
    add_cyl(s, CD_PART_JOINT, COL_JOINT, p->alpha, a, b, 0.32 * w, xax);
  }
  if (len < 0.01) return;
  double vw[3], dir[3], vd[3];
  xdir(B, v, vw);
  for (int i = 0; i < 3; i++) dir[i] = vw[i] / len, vd[i] = v[i] / len;
  int shape = L->visual.shape;
  if (shape == CD_SHAPE_AUTO)
    shape =
        (L->joint == CD_JOINT_REVOLUTE && fabs(vd[2]) > 0.99) ? CD_SHAPE_CYLINDER : CD_SHAPE_BOX;
  double ext = 0.3 * w; /* bodies reach a little past their joints */
  if (shape == CD_SHAPE_CYLINDER) {
    double r = 0.5 * w, l = len + 2 * ext;
    if (L->visual.has_size) r = L->visual.size[0], l = L->visual.size[1];
    double a[3], b[3];
    for (int i = 0; i < 3; i++) {
      double mid = o[i] + 0.5 * vw[i];
      a[i] = mid - 0.5 * l * dir[i];
      b[i] = mid + 0.5 * l * dir[i];
    }
    add_cyl(s, part, rgb, p->alpha, a, b, r, xax);
  } else {
    double ax[3][3], e[3], c[3];
    for (int i = 0; i < 3; i++) c[i] = o[i] + 0.5 * vw[i];
    if (L->visual.has_size) { /* extents along the link's own axes */
      for (int j = 0; j < 3; j++) {
        double u[3] = {j == 0, j == 1, j == 2};
        xdir(B, u, ax[j]);
        e[j] = L->visual.size[j];
      }
    } else { /* long axis along the segment, the others from the link frame */
      double loc[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, m[12];
      int side = 0;
      for (int j = 1; j < 3; j++)
        if (fabs(vd[j]) < fabs(vd[side])) side = j;
      double hint[3];
      xdir(B, loc[side], hint);
      frame_z(m, c, dir, hint);
      for (int j = 0; j < 3; j++) {
        ax[0][j] = m[4 * j];
        ax[1][j] = m[4 * j + 1];
        ax[2][j] = m[4 * j + 2];
      }
      e[0] = w;
      e[1] = w;
      e[2] = len + 2 * ext;
    }
    add_box(s, part, rgb, p->alpha, c, ax, e);
  }
  /* brackets (jaws) out to off-axis points of this link */
  for (int q = 0; q < p->spec->npoint; q++) {
    const cd_point_spec *ps = &p->spec->point[q];
    if (ps->link != k || ps->is_com || point_has_load(p->spec, q)) continue;
    double t = dot3(ps->at, vd), off[3];
    for (int i = 0; i < 3; i++) off[i] = ps->at[i] - t * vd[i];
    if (norm3(off) < 0.75 * w) continue;
    double root[3], rw[3], tip[3];
    for (int i = 0; i < 3; i++) root[i] = 0.3 * v[i];
    xform(B, root, rw);
    xform(B, ps->at, tip);
    double d[3] = {tip[0] - rw[0], tip[1] - rw[1], tip[2] - rw[2]};
    double dl = norm3(d);
    if (dl < 1e-6) continue;
    double m[12], ax[3][3], c[3], e[3] = {0.8 * w, 0.14 * w, dl + 0.1 * w}; /* a jaw plate */
    for (int i = 0; i < 3; i++) c[i] = 0.5 * (rw[i] + tip[i]), d[i] /= dl;
    double hint[3];
    cross3(d, dir, hint);
    if (norm3(hint) < 1e-6) memcpy(hint, xax, sizeof hint);
    frame_z(m, c, d, hint);
    for (int j = 0; j < 3; j++)
      ax[0][j] = m[4 * j], ax[1][j] = m[4 * j + 1], ax[2][j] = m[4 * j + 2];
    add_box(s, part, rgb, p->alpha, c, ax, e);
  }
}

/* Base, supports, links and loads of the crane at pose p. */
void cd_scene_add_crane(cd_scene *s, const cd_pose *p) {
  s->body = 0;
  add_base(s, p);
  for (int k = 1; k < p->spec->nlink; k++) {
    s->body = k;
    add_link(s, p, k);
  }
  for (int i = 0; i < p->spec->nload; i++) {
    s->body = CD_BODY_LOAD + i;
    const cd_load_spec *l = &p->spec->load[i];
    if (l->point < 0 || l->point >= p->spec->npoint || l->mass <= 0) continue;
    /* a lump of rock (2500 kg/m^3) of the load's mass */
    double r = clampd(cbrt(3 * l->mass / (4 * M_PI * 2500.0)), 0.05, 1.5);
    add_sphere(s, CD_PART_LOAD, COL_LOAD, p->alpha, p->points + 3 * l->point, r);
  }
  s->body = CD_BODY_GROUND;
}

/* Path of a tracked point and its label (drawn over the picture by the
 * overlay, with a start circle and an end square). */
void cd_scene_add_path(cd_scene *s, const double *xyz, int n, int stride, const char *name,
                       int index) {
  if (n < 1) return;
  if (s->npts + n > s->cappts) {
    int cap = s->cappts ? s->cappts : 1024;
    while (cap < s->npts + n) cap *= 2;
    double *np = realloc(s->pts, sizeof *np * 3 * (size_t)cap);
    if (!np) {
      s->oom = 1;
      return;
    }
    s->pts = np;
    s->cappts = cap;
  }
  for (int i = 0; i < n; i++)
    memcpy(s->pts + 3 * (s->npts + i), xyz + (size_t)i * stride, 3 * sizeof(double));
  double rgb[3];
  cd_palette_series(index, rgb);
  cd_shape *h = push(s, CD_SH_POLYLINE, CD_PART_PATH, rgb, 1.0f);
  if (!h) return;
  h->first = s->npts;
  h->count = n;
  h->width = 3.0;
  s->npts += n;
  const double *b = xyz; /* the label sits at the last finite point */
  for (int i = n - 1; i >= 0; i--) {
    const double *q = xyz + (size_t)i * stride;
    if (isfinite(q[0]) && isfinite(q[1]) && isfinite(q[2])) {
      b = q;
      break;
    }
  }
  if (s->nlab == s->caplab) {
    const int cap = s->caplab ? 2 * s->caplab : 16;
    cd_label *more = realloc(s->lab, sizeof *more * (size_t)cap);
    if (more)
      s->lab = more, s->caplab = cap;
    else
      s->oom = 1;
  }
  if (s->nlab < s->caplab) {
    cd_label *l = &s->lab[s->nlab++];
    memcpy(l->world, b, sizeof l->world);
    snprintf(l->text, sizeof l->text, "%s", name);
    memcpy(l->color, rgb, sizeof rgb);
  }
}

/* Round grid step for an extent (1, 2 or 5 times a power of ten). */
static double grid_step(double extent) {
  double raw = extent / 8, p = pow(10, floor(log10(raw))), m = raw / p;
  return (m < 1.5 ? 1 : m < 3.5 ? 2 : 5) * p;
}

/* Ground plane under the box with a grid of round step. */
void cd_scene_add_ground(cd_scene *s, const double lo[3], const double hi[3], double z) {
  double ext = fmax(hi[0] - lo[0], hi[1] - lo[1]);
  double st = grid_step(ext > 1 ? ext : 1);
  double x0 = floor((lo[0] - 0.06 * ext) / st) * st, x1 = ceil((hi[0] + 0.06 * ext) / st) * st;
  double y0 = floor((lo[1] - 0.06 * ext) / st) * st, y1 = ceil((hi[1] + 0.06 * ext) / st) * st;
  cd_shape *h = push(s, CD_SH_GROUND, CD_PART_GROUND, COL_GROUND, 1.0f);
  if (!h) return;
  static const double I[12] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};
  memcpy(h->M, I, sizeof I);
  h->M[3] = 0.5 * (x0 + x1);
  h->M[7] = 0.5 * (y0 + y1);
  h->M[11] = z;
  h->size[0] = 0.5 * (x1 - x0);
  h->size[1] = 0.5 * (y1 - y0);
  h->size[2] = st;
}

/* ------------------------------------------------------------- bounds */
/* Grows lo..hi by point w. */
static void grow(double lo[3], double hi[3], const double w[3]) {
  for (int i = 0; i < 3; i++) {
    if (w[i] < lo[i]) lo[i] = w[i];
    if (w[i] > hi[i]) hi[i] = w[i];
  }
}

/* The 8 corners (in {O}) of the local bounding box of solid h, grown by
 * pad on every side; 0 for a polyline. */
static int solid_corners(const cd_shape *h, double pad, double w[8][3]) {
  double e[3], c[3] = {0, 0, 0};
  switch (h->kind) {
  case CD_SH_BOX: e[0] = h->size[0] / 2, e[1] = h->size[1] / 2, e[2] = h->size[2] / 2; break;
  case CD_SH_CYLINDER:
  case CD_SH_CONE:
  case CD_SH_SPRING: e[0] = e[1] = h->size[0], e[2] = h->size[1] / 2, c[2] = h->size[1] / 2; break;
  case CD_SH_SPHERE: e[0] = e[1] = e[2] = h->size[0]; break;
  case CD_SH_GROUND: e[0] = h->size[0], e[1] = h->size[1], e[2] = 0; break;
  default: return 0; /* polyline */
  }
  for (int i = 0; i < 3; i++) e[i] += pad;
  for (int corner = 0; corner < 8; corner++) {
    double l[3] = {c[0] + ((corner & 1) ? e[0] : -e[0]), c[1] + ((corner & 2) ? e[1] : -e[1]),
                   c[2] + ((corner & 4) ? e[2] : -e[2])};
    xform(h->M, l, w[corner]);
  }
  return 8;
}

/* Calls emit for every corner of every shape (ground included): 8 for a
 * solid (of its local bounding box), each vertex of a polyline. */
static void corners(const cd_scene *s, void (*emit)(void *, const double *), void *ctx) {
  for (int k = 0; k < s->nsh; k++) {
    const cd_shape *h = &s->sh[k];
    double w[8][3];
    int n = solid_corners(h, 0, w);
    for (int i = 0; i < n; i++) emit(ctx, w[i]);
    if (n == 0)
      for (int i = 0; i < h->count; i++) emit(ctx, s->pts + 3 * (h->first + i));
  }
}

/* Pixel columns x0[b] .. x1[b] that the solids of s may cover in band b
 * (rows b bh .. (b + 1) bh counted from the bottom of the picture, as GL
 * counts them), for nb bands; an empty band gets x0 >= x1. Conservative:
 * each solid counts as the convex hull of its bounding box's corners
 * (springs with their wire, the ground with its thickness), grown by 2 px;
 * a corner that is not finite makes every band whole. */
void cd_scene_spans(const cd_scene *s, int bh, int nb, int *x0, int *x1) {
  const cd_camera *c = &s->cam;
  const double m = 2;
  for (int b = 0; b < nb; b++) x0[b] = c->width, x1[b] = 0;
  for (int k = 0; k < s->nsh; k++) {
    const cd_shape *h = &s->sh[k];
    double w[8][3], px[8], py[8], ylo = INFINITY, yhi = -INFINITY;
    /* the spring's wire lies outside its helix radius; the ground's slab
     * goes 1 mm under its plane */
    int n = solid_corners(h,
                          h->kind == CD_SH_SPRING   ? h->width
                          : h->kind == CD_SH_GROUND ? 1e-3
                                                    : 0,
                          w);
    for (int i = 0; i < n; i++) {
      cd_camera_project(c, w[i], &px[i], &py[i], NULL);
      py[i] = c->height - py[i]; /* from the bottom */
      if (!isfinite(px[i]) || !isfinite(py[i])) {
        for (int b = 0; b < nb; b++) x0[b] = 0, x1[b] = c->width;
        return;
      }
      ylo = fmin(ylo, py[i]), yhi = fmax(yhi, py[i]);
    }
    if (n == 0) continue;
    int b0 = (int)fmax(0, floor((ylo - m) / bh)), b1 = (int)fmin(nb - 1, floor((yhi + m) / bh));
    for (int b = b0; b <= b1; b++) {
      /* the hull's extent in the band: corners inside it and the
       * crossings of every pair of corners with its edges */
      const double ya = b * bh - m, yb = (b + 1) * bh + m;
      double lo = INFINITY, hi = -INFINITY;
      for (int i = 0; i < n; i++) {
        if (py[i] >= ya && py[i] <= yb) lo = fmin(lo, px[i]), hi = fmax(hi, px[i]);
        for (int j = i + 1; j < n; j++)
          for (int e = 0; e < 2; e++) {
            const double y = e ? yb : ya;
            if ((py[i] - y) * (py[j] - y) >= 0 || py[i] == py[j]) continue;
            const double x = px[i] + (px[j] - px[i]) * (y - py[i]) / (py[j] - py[i]);
            lo = fmin(lo, x), hi = fmax(hi, x);
          }
      }
      if (lo > hi) continue;
      const int a = (int)fmax(0, floor(lo - m)), z = (int)fmin(c->width, ceil(hi + m));
      if (a < x0[b]) x0[b] = a;
      if (z > x1[b]) x1[b] = z;
    }
  }
}

typedef struct {
  double *lo, *hi;
} box_ctx;

/* corners() callback: grows a box. */
static void emit_box(void *ctx, const double *w) {
  box_ctx *b = ctx;
  grow(b->lo, b->hi, w);
}

/* Grows lo..hi by the corners of every shape (ground included). */
void cd_scene_bounds(const cd_scene *s, double lo[3], double hi[3]) {
  box_ctx b = {lo, hi};
  corners(s, emit_box, &b);
}

/* corners() callback: appends to a cd_cloud. */
static void emit_cloud(void *ctx, const double *w) {
  cd_cloud *c = ctx;
  if (c->oom || !isfinite(w[0]) || !isfinite(w[1]) || !isfinite(w[2])) return;
  if (c->n == c->cap) {
    int cap = c->cap ? 2 * c->cap : 4096;
    double *p = realloc(c->p, sizeof *p * 3 * (size_t)cap);
    if (!p) {
      c->oom = 1;
      return;
    }
    c->p = p;
    c->cap = cap;
  }
  memcpy(c->p + 3 * c->n++, w, 3 * sizeof(double));
}

/* Appends the corners of every shape of s to the cloud. */
void cd_scene_cloud(const cd_scene *s, cd_cloud *c) { corners(s, emit_cloud, c); }

/* Appends point w to the cloud (skipped if not finite). */
void cd_cloud_add(cd_cloud *c, const double w[3]) { emit_cloud(c, w); }

/* ------------------------------------------------------------- camera */
/* View direction (forward, into the scene) and up vector of a named view. */
int cd_view_dirs(const char *view, double f[3], double u[3]) {
  double az, el;
  if (!view || !strcmp(view, "iso"))
    az = -55, el = 28;
  else if (!strcmp(view, "side"))
    az = -90, el = 0;
  else if (!strcmp(view, "front"))
    az = 0, el = 0;
  else if (!strcmp(view, "top"))
    az = -90, el = 90;
  else
    return -1;
  return cd_view_dirs_angles(az, el, f, u);
}

/* View direction and up vector of an eye at azimuth az (deg, from +x
 * towards +y) and elevation el (deg, -90..90) seen from the centre. */
int cd_view_dirs_angles(double az, double el, double f[3], double u[3]) {
  if (!isfinite(az) || !isfinite(el) || el < -90 || el > 90) return -1;
  double a = az * M_PI / 180, e = el * M_PI / 180;
  /* eye direction from the centre; forward is its opposite */
  double d[3] = {cos(e) * cos(a), cos(e) * sin(a), sin(e)};
  int pole = fabs(el) == 90;
  if (pole) d[0] = d[1] = 0, d[2] = el > 0 ? 1 : -1;
  for (int i = 0; i < 3; i++) f[i] = -d[i];
  if (pole) { /* looking straight down (or up): screen up points away from the azimuth */
    u[0] = -cos(a), u[1] = -sin(a), u[2] = 0;
    if (fabs(az + 90) < 1e-12) u[0] = 0, u[1] = 1; /* "top": exactly +y up */
  } else {                                         /* up: world z made orthogonal to f */
    double z[3] = {0, 0, 1}, k = dot3(z, f);
    for (int i = 0; i < 3; i++) u[i] = z[i] - k * f[i];
    double n = norm3(u);
    for (int i = 0; i < 3; i++) u[i] /= n;
  }
  return 0;
}

/* Orthographic camera that frames the box lo..hi (see cd_camera_fit_cloud). */
void cd_camera_fit(cd_camera *c, const double f[3], const double u[3], const double lo[3],
                   const double hi[3], int width, int height) {
  double p[8][3];
  for (int k = 0; k < 8; k++) {
    p[k][0] = (k & 1) ? hi[0] : lo[0];
    p[k][1] = (k & 2) ? hi[1] : lo[1];
    p[k][2] = (k & 4) ? hi[2] : lo[2];
  }
  cd_camera_fit_cloud(c, f, u, &p[0][0], 8, width, height);
}

/* Orthographic camera that frames the n points p (x y z each), with bands
 * at the top (title) and bottom (time) kept free. */
void cd_camera_fit_cloud(cd_camera *c, const double f[3], const double u[3], const double *pts,
                         int n, int width, int height) {
  memset(c, 0, sizeof *c);
  memcpy(c->f, f, sizeof c->f);
  memcpy(c->u, u, sizeof c->u);
  cross3(f, u, c->r);
  double rmin = INFINITY, rmax = -INFINITY, umin = INFINITY, umax = -INFINITY;
  double dmin = INFINITY, dmax = -INFINITY;
  for (int k = 0; k < n; k++) {
    const double *p = pts + 3 * k;
    double a = dot3(p, c->r), b = dot3(p, c->u), d = dot3(p, c->f);
    rmin = fmin(rmin, a), rmax = fmax(rmax, a);
    umin = fmin(umin, b), umax = fmax(umax, b);
    dmin = fmin(dmin, d), dmax = fmax(dmax, d);
  }
  if (n < 1) rmin = rmax = umin = umax = dmin = dmax = 0;
  /* usable fraction of the picture: 4% margins left/right, 11% top band,
   * 7% bottom band */
  double fw = 0.92, fh = 0.82, aspect = (double)width / height;
  double hw = 0.5 * (rmax - rmin) / fw, hh = 0.5 * (umax - umin) / fh;
  if (hw < 1e-3) hw = 1e-3;
  if (hh < 1e-3) hh = 1e-3;
  if (hw / hh > aspect)
    hh = hw / aspect;
  else
    hw = hh * aspect;
  /* the content's centre sits in the middle of the usable band, which is
   * shifted down by (0.11 - 0.07) / 2 of the height */
  double cr = 0.5 * (rmin + rmax), cu = 0.5 * (umin + umax) + 0.04 * hh;
  double cd = 0.5 * (dmin + dmax);
  for (int i = 0; i < 3; i++) c->c[i] = cr * c->r[i] + cu * c->u[i] + cd * c->f[i];
  c->hw = hw;
  c->hh = hh;
  double half = 0.5 * (dmax - dmin) + 0.05 * (hw + hh) + 0.1;
  c->dnear = -half;
  c->dfar = half;
  c->width = width;
  c->height = height;
}

/* Pixel coordinates (from the top-left) and depth of a world point. */
void cd_camera_project(const cd_camera *c, const double p[3], double *x, double *y, double *depth) {
  double d[3] = {p[0] - c->c[0], p[1] - c->c[1], p[2] - c->c[2]};
  if (x) *x = (dot3(d, c->r) / c->hw + 1) * 0.5 * c->width;
  if (y) *y = (1 - dot3(d, c->u) / c->hh) * 0.5 * c->height;
  if (depth) *depth = dot3(d, c->f);
}

/* Widens the depth range so that the box lo..hi is not clipped. */
void cd_camera_cover_depth(cd_camera *c, const double lo[3], const double hi[3]) {
  for (int k = 0; k < 8; k++) {
    double p[3] = {(k & 1) ? hi[0] : lo[0], (k & 2) ? hi[1] : lo[1], (k & 4) ? hi[2] : lo[2]}, d;
    cd_camera_project(c, p, NULL, NULL, &d);
    if (d - 0.1 < c->dnear) c->dnear = d - 0.1;
    if (d + 0.1 > c->dfar) c->dfar = d + 0.1;
  }
}
