/* Crane spec: defaults, JSON reading (to SI units and radians), free, copy.
 * The contract is docs/spec.md; the rules that relate
 * several fields are in spec_validate.c. */
#include "cranedyn.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sha256.h"
#include "spec_read.h"

static const double DEG = 3.14159265358979323846 / 180.0;

/* The one place of the spec's defaults. Fields that depend on others are
 * set after reading by cd_spec_derived_defaults (output_dt = dt; for HHT
 * beta = (1 - alpha)^2 / 4 and gamma = 1/2 - alpha). */
int cd_spec_defaults(cd_spec *s) {
  memset(s, 0, sizeof *s);
  s->gravity = 9.81;
  s->support = CD_SUPPORT_FLEXIBLE;
  s->angles = CD_ANGLES_LARGE;
  s->name = strdup("");
  s->link = calloc(1, sizeof *s->link);
  if (s->link) s->link[0].name = strdup("base");
  if (!s->name || !s->link || !s->link[0].name) {
    free(s->name);
    if (s->link) free(s->link[0].name);
    free(s->link);
    memset(s, 0, sizeof *s);
    return -1;
  }
  s->nlink = 1;
  s->t_end = 0;
  s->dt = 0;
  s->output_dt = 0; /* absent: every step is sampled (= dt) */
  s->initial_state = CD_INIT_EQUILIBRIUM;
  s->method = CD_METHOD_NEWMARK;
  s->beta = 0.25;
  s->gamma = 0.5;
  s->alpha = 0;
  s->tol = 1e-10;
  s->max_iter = 50;
  return 0;
}

/* *a (of n entries of size bytes) grown or shrunk to m, new entries zero;
 * 0 ok, -1 out of memory (*a unchanged). */
static int resize(void **a, int n, int m, size_t size) {
  if (m == n) return 0;
  void *p = realloc(*a, (size_t)(m > 0 ? m : 1) * size);
  if (!p) return -1;
  if (m > n) memset((char *)p + (size_t)n * size, 0, (size_t)(m - n) * size);
  *a = p;
  return 0;
}

static void free_profile(cd_profile *p) {
  free(p->kt);
  free(p->kacc);
  free(p->kx);
  free(p->kv);
  p->kt = p->kacc = p->kx = p->kv = NULL;
  p->nknots = 0;
}

int cd_spec_resize(cd_spec *s, int nlink, int nsde, int npoint, int nload) {
  if (nlink < 0 || nsde < 0 || npoint < 0 || nload < 0) return -1;
  /* what goes away first (it cannot fail), then what grows */
  for (int i = nlink; i < s->nlink; i++) free(s->link[i].name), free_profile(&s->link[i].drive);
  for (int i = nsde; i < s->nsde; i++) free(s->sde[i].name);
  for (int i = npoint; i < s->npoint; i++) free(s->point[i].name);
  for (int i = nload; i < s->nload; i++) free(s->load[i].name);
  s->nlink = nlink < s->nlink ? nlink : s->nlink;
  s->nsde = nsde < s->nsde ? nsde : s->nsde;
  s->npoint = npoint < s->npoint ? npoint : s->npoint;
  s->nload = nload < s->nload ? nload : s->nload;
  if (resize((void **)&s->link, s->nlink, nlink, sizeof *s->link) ||
      resize((void **)&s->sde, s->nsde, nsde, sizeof *s->sde) ||
      resize((void **)&s->point, s->npoint, npoint, sizeof *s->point) ||
      resize((void **)&s->load, s->nload, nload, sizeof *s->load))
    return -1;
  s->nlink = nlink, s->nsde = nsde, s->npoint = npoint, s->nload = nload;
  return 0;
}

/* Are two names (either maybe not read) the same? */
static int same_name(const char *a, const char *b) { return a && b && !strcmp(a, b); }

/* Defaults that follow from other fields, where the text gave none. */
void cd_spec_derived_defaults(cd_spec *s, const sr_given *g) {
  if (!g->output_dt) s->output_dt = s->dt;
  if (s->method == CD_METHOD_HHT) {
    if (!g->beta) s->beta = (1 - s->alpha) * (1 - s->alpha) / 4;
    if (!g->gamma) s->gamma = 0.5 - s->alpha;
  }
}

/* ---------------------------------------------------------------- links */

/* "#rrggbb" or [r, g, b] in 0..1. */
static void read_color(rd *r, const cJSON *o, const char *path, cd_visual *v) {
  const cJSON *it = sr_get(r, o, path, "color", 0);
  if (!it) return;
  if (cJSON_IsString(it)) {
    const char *c = it->valuestring;
    int ok = strlen(c) == 7 && c[0] == '#';
    for (int i = 1; ok && i < 7; i++)
      ok = (c[i] >= '0' && c[i] <= '9') || (c[i] >= 'a' && c[i] <= 'f') ||
           (c[i] >= 'A' && c[i] <= 'F');
    if (!ok) {
      sr_fail(r, path, "color", "expected \"#rrggbb\" or [r, g, b]");
      return;
    }
    for (int i = 0; i < 3; i++) {
      char h[3] = {c[1 + 2 * i], c[2 + 2 * i], 0};
      v->color[i] = (double)strtol(h, NULL, 16) / 255.0;
    }
    v->has_color = 1;
    return;
  }
  if (!cJSON_IsArray(it)) {
    sr_fail(r, path, "color", "expected \"#rrggbb\" or [r, g, b]");
    return;
  }
  double c[3];
  if (!sr_vec(r, o, path, "color", 3, 0, c)) return;
  for (int i = 0; i < 3; i++)
    if (!(c[i] >= 0 && c[i] <= 1)) {
      sr_fail(r, path, "color", "components must be in [0, 1]");
      return;
    }
  memcpy(v->color, c, sizeof c);
  v->has_color = 1;
}

/* Drawing hints: {"shape": "box"|"cylinder"|"none", "size", "color"}. */
static void read_visual(rd *r, const cJSON *parent, const char *ppath, cd_visual *v) {
  static const char *const keys[] = {"shape", "size", "color", NULL};
  static const char *const shapes[] = {"box", "cylinder", "none", NULL};
  char path[RD_PATH];
  const cJSON *o = sr_object(r, parent, ppath, "visual", 0);
  if (!o) return;
  sr_join(path, ppath, "visual");
  sr_keys(r, o, path, keys);
  int shape;
  if (sr_enum(r, o, path, "shape", shapes, 0, &shape)) v->shape = (cd_shape_kind)(shape + 1);
  if (sr_get(r, o, path, "size", 0)) {
    int n = v->shape == CD_SHAPE_BOX ? 3 : v->shape == CD_SHAPE_CYLINDER ? 2 : 0;
    if (n == 0) {
      sr_fail(r, path, "size", "needs shape \"box\" or \"cylinder\"");
    } else if (sr_vec(r, o, path, "size", n, 0, v->size)) {
      for (int i = 0; i < n; i++)
        if (!(v->size[i] > 0)) {
          sr_fail(r, path, "size", "entries must be > 0");
          break;
        }
      v->has_size = 1;
    }
  }
  read_color(r, o, path, v);
}

/* Mass, centre of mass and inertia of a link or the base (all required). */
static void read_inertial(rd *r, const cJSON *o, const char *path, cd_link_spec *L) {
  sr_num_pos(r, o, path, "mass", 1, 1, &L->mass);
  sr_vec(r, o, path, "com", 3, 1, L->com);
  char p[RD_PATH];
  sr_join(p, path, "inertia");
  if (sr_vec(r, o, path, "inertia", 6, 1, L->inertia)) cd_spec_check_inertia(r, p, L->inertia, 1);
}

/* Knots of a table profile: times non-decreasing, a time at most twice. */
static void read_table(rd *r, const cJSON *o, const char *path, cd_profile *p, double scale) {
  const cJSON *t = sr_array(r, o, path, "t", 1);
  const cJSON *a = sr_array(r, o, path, "acc", 1);
  if (!t || !a) return;
  int n = cJSON_GetArraySize(t);
  if (n < 1 || n > CD_SPEC_MAX_KNOTS) {
    sr_fail(r, path, "t", "must have 1 to %d entries", CD_SPEC_MAX_KNOTS);
    return;
  }
  if (cJSON_GetArraySize(a) != n) {
    sr_fail(r, path, "acc", "must have as many entries as t (%d)", n);
    return;
  }
  p->kt = malloc((size_t)n * sizeof *p->kt);
  p->kacc = malloc((size_t)n * sizeof *p->kacc);
  if (!p->kt || !p->kacc) {
    free(p->kt);
    free(p->kacc);
    p->kt = p->kacc = NULL;
    sr_fail(r, path, "t", "out of memory");
    return;
  }
  p->nknots = n;
  char tp[RD_PATH], ap[RD_PATH], ip[RD_PATH];
  sr_join(tp, path, "t");
  sr_join(ap, path, "acc");
  const cJSON *ct = t->child, *ca = a->child;
  for (int i = 0; i < n; i++, ct = ct->next, ca = ca->next) {
    sr_index(ip, tp, i);
    p->kt[i] = 0;
    if (sr_num_item(r, ct, ip, &p->kt[i])) {
      if (p->kt[i] < 0)
        cd_errors_add(r->err, ip, "must be >= 0");
      else if (i > 0 && p->kt[i] < p->kt[i - 1])
        cd_errors_add(r->err, ip, "must be >= the time before it");
      else if (i > 1 && p->kt[i] == p->kt[i - 1] && p->kt[i] == p->kt[i - 2])
        cd_errors_add(r->err, ip, "a time may appear at most twice");
    }
    sr_index(ip, ap, i);
    double acc = 0;
    sr_num_item(r, ca, ip, &acc);
    p->kacc[i] = acc * scale;
  }
}

/* Drive profile of a link; scale converts degrees (revolute) to radians. */
static void read_drive(rd *r, const cJSON *parent, const char *ppath, cd_link_spec *L,
                       double scale) {
  static const char *const profiles[] = {"trapezoid", "cycloidal", "table", NULL};
  static const char *const k_trap[] = {"profile", "from", "to", "t0", "t1", "ramp", NULL};
  static const char *const k_cyc[] = {"profile", "from", "to", "t0", "t1", NULL};
  static const char *const k_tab[] = {"profile", "from", "t", "acc", NULL};
  static const char *const k_any[] = {"profile", "from", "to",  "t0", "t1",
                                      "ramp",    "t",    "acc", NULL};
  char path[RD_PATH];
  const cJSON *o = sr_object(r, parent, ppath, "drive", 0);
  if (!o) return;
  sr_join(path, ppath, "drive");
  L->driven = 1;
  cd_profile *p = &L->drive;
  int kind = -1;
  sr_enum(r, o, path, "profile", profiles, 1, &kind);
  sr_keys(r, o, path, kind == 0 ? k_trap : kind == 1 ? k_cyc : kind == 2 ? k_tab : k_any);
  if (kind < 0) return;
  p->kind = (cd_profile_kind)(kind + 1);
  if (sr_num(r, o, path, "from", 1, &p->from)) p->from *= scale;
  p->to = p->from;
  if (kind == 2) {
    read_table(r, o, path, p, scale);
  } else {
    if (sr_num(r, o, path, "to", 1, &p->to)) p->to *= scale;
    sr_num_pos(r, o, path, "t0", 0, 0, &p->t0);
    if (sr_num(r, o, path, "t1", 1, &p->t1) && !(p->t1 > p->t0))
      sr_fail(r, path, "t1", "must be > t0");
    if (kind == 0 && sr_num(r, o, path, "ramp", 1, &p->ramp) && !(p->ramp > 0 && p->ramp <= 0.5))
      sr_fail(r, path, "ramp", "must be in (0, 0.5]");
  }
  /* the drive starts at rest at "from" (times are >= 0) */
  L->q0 = p->from;
  L->qd0 = 0;
}

/* {q, qd} of a joint; scale converts degrees to radians. */
static void read_joint_initial(rd *r, const cJSON *parent, const char *ppath, cd_link_spec *L,
                               double scale) {
  static const char *const keys[] = {"q", "qd", NULL};
  char path[RD_PATH];
  const cJSON *o = sr_object(r, parent, ppath, "initial", 0);
  if (!o) return;
  sr_join(path, ppath, "initial");
  sr_keys(r, o, path, keys);
  double q = L->q0, qd = L->qd0;
  if (sr_num(r, o, path, "q", 0, &q)) q *= scale;
  if (sr_num(r, o, path, "qd", 0, &qd)) qd *= scale;
  if (!L->driven) {
    L->q0 = q, L->qd0 = qd;
    return;
  }
  /* a driven link starts where its profile starts, at rest: an initial
   * state that says the same is accepted, one that contradicts it is not */
  double x, v, a;
  cd_profile_eval(&L->drive, 0, +1, &x, &v, &a);
  if (fabs(q - x) > 1e-9 * (1 + fabs(x)) || fabs(qd - v) > 1e-9)
    sr_fail(r, ppath, "initial",
            "contradicts the drive: a driven link starts at its profile's value at t = 0, at rest");
}

/* Joint spring {c, b, q0}: c, b as given (N m/rad or N/m), q0 in deg or m.
 * On a driven joint it loads the drive (its force is part of P). */
static void read_spring(rd *r, const cJSON *parent, const char *ppath, cd_link_spec *L,
                        double scale) {
  static const char *const keys[] = {"c", "b", "q0", NULL};
  char path[RD_PATH];
  const cJSON *o = sr_object(r, parent, ppath, "spring", 0);
  if (!o) return;
  sr_join(path, ppath, "spring");
  sr_keys(r, o, path, keys);
  L->has_spring = 1;
  sr_num_pos(r, o, path, "c", 0, 0, &L->spring_c);
  sr_num_pos(r, o, path, "b", 0, 0, &L->spring_b);
  if (sr_num(r, o, path, "q0", 0, &L->spring_q0)) L->spring_q0 *= scale;
}

/* One chain link: name, joint, dh, inertia, and drive or initial/spring. */
static void read_link(rd *r, const cJSON *o, const char *path, cd_link_spec *L) {
  static const char *const keys[] = {"name",  "joint",   "dh",     "mass",   "com", "inertia",
                                     "drive", "initial", "spring", "visual", NULL};
  static const char *const dh_keys[] = {"a", "alpha", "d", "theta", NULL};
  static const char *const joints[] = {"revolute", "prismatic", NULL};
  if (!cJSON_IsObject(o)) {
    cd_errors_add(r->err, path, "expected an object");
    return;
  }
  sr_keys(r, o, path, keys);
  sr_name(r, o, path, "name", 1, &L->name);
  int joint = CD_JOINT_REVOLUTE;
  sr_enum(r, o, path, "joint", joints, 1, &joint);
  L->joint = (cd_joint_kind)joint;
  const cJSON *dh = sr_object(r, o, path, "dh", 1);
  if (dh) {
    char p[RD_PATH];
    sr_join(p, path, "dh");
    sr_keys(r, dh, p, dh_keys);
    sr_num(r, dh, p, "a", 0, &L->a);
    if (sr_num(r, dh, p, "alpha", 0, &L->alpha)) L->alpha *= DEG;
    sr_num(r, dh, p, "d", 0, &L->d);
    if (sr_num(r, dh, p, "theta", 0, &L->theta)) L->theta *= DEG;
  }
  read_inertial(r, o, path, L);
  double scale = L->joint == CD_JOINT_REVOLUTE ? DEG : 1.0;
  read_drive(r, o, path, L, scale);
  read_joint_initial(r, o, path, L, scale);
  read_spring(r, o, path, L, scale);
  read_visual(r, o, path, &L->visual);
}

/* ----------------------------------------------------------------- base */

/* One SDE element {c, b, point, unilateral}. */
static void read_sde_elem(rd *r, const cJSON *parent, const char *ppath, const char *axis,
                          cd_sde_elem *e) {
  static const char *const keys[] = {"c", "b", "point", "unilateral", NULL};
  char path[RD_PATH];
  const cJSON *o = sr_object(r, parent, ppath, axis, 0);
  if (!o) return;
  sr_join(path, ppath, axis);
  sr_keys(r, o, path, keys);
  e->present = 1;
  sr_num_pos(r, o, path, "c", 0, 0, &e->c);
  sr_num_pos(r, o, path, "b", 0, 0, &e->b);
  sr_vec(r, o, path, "point", 3, 0, e->point);
  sr_bool(r, o, path, "unilateral", 0, &e->unilateral);
}

/* The SDE list of the base; names default to "E1", "E2", ... */
static void read_sdes(rd *r, const cJSON *base, cd_spec *s) {
  static const char *const keys[] = {"name", "at", "x", "y", "z", NULL};
  static const char *const axes[] = {"x", "y", "z"};
  const cJSON *a = sr_array(r, base, "base", "sdes", 0);
  if (!a) return;
  const int n = cJSON_GetArraySize(a);
  if (cd_spec_resize(s, s->nlink, n, s->npoint, s->nload) != 0) {
    sr_fail(r, "base", "sdes", "out of memory");
    return;
  }
  const cJSON *o = a->child;
  for (int k = 0; k < n; k++, o = o->next) {
    cd_sde *e = &s->sde[k];
    char path[RD_PATH], dflt[24];
    sr_index(path, "base.sdes", k);
    snprintf(dflt, sizeof dflt, "E%d", k + 1);
    sr_set(r, path, "name", dflt, &e->name);
    if (!cJSON_IsObject(o)) {
      cd_errors_add(r->err, path, "expected an object");
      continue;
    }
    sr_keys(r, o, path, keys);
    sr_name(r, o, path, "name", 0, &e->name);
    for (int i = 0; i < k; i++)
      if (same_name(s->sde[i].name, e->name))
        sr_fail(r, path, "name", "name \"%s\" used twice", e->name);
    sr_vec(r, o, path, "at", 3, 1, e->at);
    for (int i = 0; i < 3; i++) read_sde_elem(r, o, path, axes[i], &e->e[i]);
  }
}

/* The base: support, angles, inertia, initial pose, SDEs, visual. */
static void read_base(rd *r, const cJSON *root, cd_spec *s, sr_given *g) {
  static const char *const keys[] = {"support", "angles",  "mass",   "com", "inertia",
                                     "sdes",    "initial", "visual", NULL};
  static const char *const ikeys[] = {"q", "qd", NULL};
  static const char *const supports[] = {"flexible", "rigid", NULL};
  static const char *const angles[] = {"large", "small", NULL};
  const cJSON *o = sr_object(r, root, "", "base", 1);
  if (!o) {
    g->sdes_bad = 1;
    return;
  }
  sr_keys(r, o, "base", keys);
  int v;
  if (sr_enum(r, o, "base", "support", supports, 0, &v)) s->support = (cd_support_kind)v;
  if (sr_enum(r, o, "base", "angles", angles, 0, &v)) s->angles = (cd_angles_kind)v;
  read_inertial(r, o, "base", &s->link[0]);
  const cJSON *in = sr_object(r, o, "base", "initial", 0);
  if (in) {
    sr_keys(r, in, "base.initial", ikeys);
    if (sr_vec(r, in, "base.initial", "q", 6, 0, s->base_q0))
      for (int i = 3; i < 6; i++) s->base_q0[i] *= DEG;
    if (sr_vec(r, in, "base.initial", "qd", 6, 0, s->base_qd0))
      for (int i = 3; i < 6; i++) s->base_qd0[i] *= DEG;
  }
  int before = r->err->n;
  read_sdes(r, o, s);
  g->sdes_bad = r->err->n > before;
  read_visual(r, o, "base", &s->link[0].visual);
}

/* -------------------------------------------------------- points, loads */

/* Link index of a name ("base" = 0), -1 if unknown. */
static int link_index(const cd_spec *s, const char *name) {
  for (int i = 0; i < s->nlink; i++)
    if (same_name(s->link[i].name, name)) return i;
  return -1;
}

/* Named points on links: {name, link, at: [x, y, z] | "com"}. */
static void read_points(rd *r, const cJSON *root, cd_spec *s, const sr_given *g) {
  static const char *const keys[] = {"name", "link", "at", NULL};
  const cJSON *a = sr_array(r, root, "", "points", 0);
  if (!a) return;
  /* a name that failed to read already has its error: no second one here */
  int names_known = !g->links_bad;
  for (int i = 1; i < s->nlink; i++)
    if (!s->link[i].name) names_known = 0;
  const int n = cJSON_GetArraySize(a);
  if (cd_spec_resize(s, s->nlink, s->nsde, n, s->nload) != 0) {
    sr_fail(r, "", "points", "out of memory");
    return;
  }
  const cJSON *o = a->child;
  for (int k = 0; k < n; k++, o = o->next) {
    cd_point_spec *p = &s->point[k];
    char path[RD_PATH];
    sr_index(path, "points", k);
    p->link = -1;
    if (!cJSON_IsObject(o)) {
      cd_errors_add(r->err, path, "expected an object");
      continue;
    }
    sr_keys(r, o, path, keys);
    if (sr_name(r, o, path, "name", 1, &p->name))
      for (int i = 0; i < k; i++)
        if (same_name(s->point[i].name, p->name))
          sr_fail(r, path, "name", "name \"%s\" used twice", p->name);
    const char *lname = sr_text(r, o, path, "link", 1);
    if (lname) {
      p->link = link_index(s, lname);
      if (p->link < 0 && names_known) sr_fail(r, path, "link", "unknown link \"%s\"", lname);
    }
    const cJSON *at = sr_get(r, o, path, "at", 1);
    if (cJSON_IsString(at) && !strcmp(at->valuestring, "com"))
      p->is_com = 1;
    else if (cJSON_IsArray(at))
      sr_vec(r, o, path, "at", 3, 1, p->at);
    else if (at)
      sr_fail(r, path, "at", "expected [x, y, z] or \"com\"");
  }
}

/* Point masses {name, point, mass, inertia} fixed at a named point. */
static void read_loads(rd *r, const cJSON *root, cd_spec *s) {
  static const char *const keys[] = {"name", "point", "mass", "inertia", NULL};
  const cJSON *a = sr_array(r, root, "", "loads", 0);
  if (!a) return;
  const int n = cJSON_GetArraySize(a);
  if (cd_spec_resize(s, s->nlink, s->nsde, s->npoint, n) != 0) {
    sr_fail(r, "", "loads", "out of memory");
    return;
  }
  const cJSON *o = a->child;
  for (int k = 0; k < n; k++, o = o->next) {
    cd_load_spec *L = &s->load[k];
    char path[RD_PATH], dflt[24];
    sr_index(path, "loads", k);
    snprintf(dflt, sizeof dflt, "load%d", k + 1);
    sr_set(r, path, "name", dflt, &L->name);
    L->point = -1;
    if (!cJSON_IsObject(o)) {
      cd_errors_add(r->err, path, "expected an object");
      continue;
    }
    sr_keys(r, o, path, keys);
    sr_name(r, o, path, "name", 0, &L->name);
    const char *pname = sr_text(r, o, path, "point", 1);
    if (pname) {
      for (int i = 0; i < s->npoint; i++)
        if (same_name(s->point[i].name, pname)) {
          L->point = i;
          break;
        }
      int names_known = 1;
      for (int i = 0; i < s->npoint; i++)
        if (!s->point[i].name) names_known = 0;
      /* a load at a "com" point sits at the centre of the rest of its link */
      if (L->point < 0 && names_known) sr_fail(r, path, "point", "unknown point \"%s\"", pname);
    }
    sr_num_pos(r, o, path, "mass", 1, 1, &L->mass);
    char ip[RD_PATH];
    sr_join(ip, path, "inertia");
    if (sr_vec(r, o, path, "inertia", 6, 0, L->inertia))
      cd_spec_check_inertia(r, ip, L->inertia, 0);
    for (int i = 0; i < k; i++)
      if (same_name(s->load[i].name, L->name))
        sr_fail(r, path, "name", "name \"%s\" used twice", L->name);
  }
}

/* ----------------------------------------------------------- simulation */

/* Integrator settings {method, beta, gamma, alpha, tol, max_iter}. */
static void read_integrator(rd *r, const cJSON *sim, cd_spec *s, sr_given *g) {
  static const char *const keys[] = {"method", "beta", "gamma", "alpha", "tol", "max_iter", NULL};
  static const char *const methods[] = {"newmark", "hht", NULL};
  const char *path = "simulation.integrator";
  const cJSON *o = sr_object(r, sim, "simulation", "integrator", 0);
  if (!o) return;
  sr_keys(r, o, path, keys);
  int m;
  if (sr_enum(r, o, path, "method", methods, 0, &m)) s->method = (cd_method_kind)m;
  g->beta = sr_num_pos(r, o, path, "beta", 0, 1, &s->beta);
  g->gamma = sr_num_pos(r, o, path, "gamma", 0, 1, &s->gamma);
  if (sr_num(r, o, path, "alpha", 0, &s->alpha)) {
    if (s->method != CD_METHOD_HHT && s->alpha != 0)
      sr_fail(r, path, "alpha", "only with method \"hht\"");
    else if (!(s->alpha >= -1.0 / 3.0 && s->alpha <= 0))
      sr_fail(r, path, "alpha", "must be in [-1/3, 0]");
  }
  if (sr_num(r, o, path, "tol", 0, &s->tol) && !(s->tol > 0))
    sr_fail(r, path, "tol", "must be > 0");
  sr_int(r, o, path, "max_iter", 0, 1, 1000, &s->max_iter);
}

/* {t_end, dt, output_dt, initial_state, integrator}. */
static void read_simulation(rd *r, const cJSON *root, cd_spec *s, sr_given *g) {
  static const char *const keys[] = {"t_end",         "dt",         "output_dt",
                                     "initial_state", "integrator", NULL};
  static const char *const inits[] = {"equilibrium", "given", NULL};
  const cJSON *o = sr_object(r, root, "", "simulation", 1);
  if (!o) return;
  sr_keys(r, o, "simulation", keys);
  sr_num_pos(r, o, "simulation", "t_end", 1, 1, &s->t_end);
  sr_num_pos(r, o, "simulation", "dt", 1, 1, &s->dt);
  g->output_dt = sr_num_pos(r, o, "simulation", "output_dt", 0, 1, &s->output_dt);
  int v;
  if (sr_enum(r, o, "simulation", "initial_state", inits, 0, &v))
    s->initial_state = (cd_init_kind)v;
  read_integrator(r, o, s, g);
}

/* ------------------------------------------------------------------ top */

/* Names a link may not take: the base and the base's coordinates, which
 * share the result's "q" object with the links. */
static int reserved_name(const char *n) {
  static const char *const r[] = {"base", "x", "y", "z", "psi", "theta", "phi"};
  for (size_t i = 0; i < sizeof r / sizeof r[0]; i++)
    if (!strcmp(r[i], n)) return 1;
  return 0;
}

/* Every part of the document, in a fixed order whatever the key order. */
static void read_spec(rd *r, const cJSON *root, const cd_spec_limits *lim, cd_spec *s,
                      sr_given *g) {
  static const char *const keys[] = {"name",   "description", "gravity",    "base", "links",
                                     "points", "loads",       "simulation", NULL};
  sr_keys(r, root, "", keys);
  sr_str(r, root, "", "name", 0, &s->name);
  const cJSON *d = sr_get(r, root, "", "description", 0);
  if (d && !cJSON_IsString(d)) sr_fail(r, "", "description", "expected a string");
  sr_num_pos(r, root, "", "gravity", 0, 0, &s->gravity);
  read_base(r, root, s, g);
  const cJSON *links = sr_array(r, root, "", "links", 1);
  g->links_bad = !links;
  if (links) {
    int n = cJSON_GetArraySize(links);
    if (lim && lim->max_links > 0 && n > lim->max_links) {
      sr_fail(r, "", "links", "at most %d links besides the base (a limit of this service)",
              lim->max_links);
      n = 0;
      g->links_bad = 1;
    }
    if (cd_spec_resize(s, 1 + n, s->nsde, s->npoint, s->nload) != 0) {
      sr_fail(r, "", "links", "out of memory");
      n = 0;
    }
    const cJSON *o = links->child;
    for (int k = 0; k < n; k++, o = o->next) {
      char path[RD_PATH];
      sr_index(path, "links", k);
      cd_link_spec *L = &s->link[k + 1];
      read_link(r, o, path, L);
      if (!L->name) continue;
      if (reserved_name(L->name)) sr_fail(r, path, "name", "\"%s\" is reserved", L->name);
      for (int i = 1; i <= k; i++)
        if (same_name(s->link[i].name, L->name))
          sr_fail(r, path, "name", "name \"%s\" used twice", L->name);
    }
  }
  read_points(r, root, s, g);
  read_loads(r, root, s);
  read_simulation(r, root, s, g);
}

/* 1-based line and column of byte offset pos (never past a NUL of text). */
static void line_column(const char *text, size_t pos, int *line, int *col) {
  int l = 1, c = 1;
  for (size_t i = 0; i < pos && text[i]; i++) {
    if (text[i] == '\n') {
      l++;
      c = 1;
    } else {
      c++;
    }
  }
  *line = l;
  *col = c;
}

/* JSON syntax error at byte offset pos. */
static cd_status json_error(cd_errors *err, const char *text, size_t pos, const char *what) {
  line_column(text, pos, &err->line, &err->column);
  cd_errors_add(err, "", "%s at line %d, column %d", what, err->line, err->column);
  return CD_EJSON;
}

/* Parses the text into a tree; NULL with the error filled in. */
cJSON *cd_json_parse(const char *json, size_t len, cd_errors *err, cd_status *st) {
  const char *nul = len ? memchr(json, 0, len) : NULL;
  if (nul) {
    *st = json_error(err, json, (size_t)(nul - json), "malformed JSON: NUL byte");
    return NULL;
  }
  /* cJSON_ParseWithLengthOpts only accepts the text when the length counts
   * a terminating NUL (platform-facts, pitfall 2), so parse a copy. */
  char *buf = malloc(len + 1);
  if (!buf) {
    *st = CD_ENOMEM;
    return NULL;
  }
  if (len) memcpy(buf, json, len);
  buf[len] = 0;
  const char *end = NULL;
  cJSON *root = cJSON_ParseWithLengthOpts(buf, len + 1, &end, 1);
  if (!root) {
    size_t pos = end && end >= buf && end <= buf + len ? (size_t)(end - buf) : len;
    *st = json_error(err, buf, pos, "malformed JSON");
  }
  free(buf);
  return root;
}

/* SHA-256 of the canonical (unformatted) text of the tree. */
static int hash_tree(const cJSON *root, cd_spec *s) {
  char *text = cJSON_PrintUnformatted(root);
  if (!text) return -1;
  cd_sha256(text, strlen(text), s->hash);
  cd_sha256_hex(s->hash, s->hash_hex);
  cJSON_free(text);
  return 0;
}

/* Reads, converts and validates; every broken rule goes into err. */
cd_status cd_spec_parse(const char *json, size_t len, const cd_spec_limits *lim, cd_spec *s,
                        cd_errors *err) {
  cd_errors local;
  int own = err == NULL;
  if (own) {
    cd_errors_init(&local);
    err = &local;
  }
  int before = err->n;
  cd_status st = CD_OK;
  cJSON *root =
      cd_spec_defaults(s) != 0 ? NULL : cd_json_parse(json ? json : "", json ? len : 0, err, &st);
  if (!s->link) st = CD_ENOMEM;
  if (root) {
    rd r = {err};
    if (!cJSON_IsObject(root)) {
      cd_errors_add(err, "", "expected an object");
    } else {
      sr_given g = {0, 0, 0, 0, 0};
      read_spec(&r, root, lim, s, &g);
      cd_spec_derived_defaults(s, &g);
      cd_spec_check(&r, s, lim, &g);
    }
    if (err->n > before)
      st = CD_ESPEC;
    else if (hash_tree(root, s))
      st = CD_ENOMEM;
    cJSON_Delete(root);
  }
  if (st != CD_OK) cd_spec_free(s);
  if (own) cd_errors_free(&local);
  return st;
}

/* Frees the names, drive tables and arrays; *s stays safe to free again. */
void cd_spec_free(cd_spec *s) {
  cd_spec_resize(s, 0, 0, 0, 0);
  free(s->name);
  free(s->link);
  free(s->sde);
  free(s->point);
  free(s->load);
  s->name = NULL;
  s->link = NULL, s->sde = NULL, s->point = NULL, s->load = NULL;
}

/* *dst = a malloc'd copy of src (NULL stays NULL); 0 ok. */
static int copy_name(char **dst, const char *src) {
  *dst = src ? strdup(src) : NULL;
  return src && !*dst ? -1 : 0;
}

/* *dst = a malloc'd copy of the n doubles at src (none: NULL); 0 ok. */
static int copy_doubles(double **dst, const double *src, int n) {
  *dst = NULL;
  if (!src || n <= 0) return 0;
  if (!(*dst = malloc((size_t)n * sizeof **dst))) return -1;
  memcpy(*dst, src, (size_t)n * sizeof **dst);
  return 0;
}

/* Deep copy (names, arrays and drive tables; not the tabulation of a
 * table, which cd_profile_prepare makes); 0 on success, -1 out of memory. */
int cd_spec_copy(cd_spec *dst, const cd_spec *src) {
  memcpy(dst, src, sizeof *dst);
  dst->name = NULL;
  dst->link = NULL, dst->sde = NULL, dst->point = NULL, dst->load = NULL;
  dst->nlink = dst->nsde = dst->npoint = dst->nload = 0;
  int bad = cd_spec_resize(dst, src->nlink, src->nsde, src->npoint, src->nload) ||
            copy_name(&dst->name, src->name);
  for (int i = 0; !bad && i < src->nlink; i++) {
    cd_link_spec *l = &dst->link[i];
    *l = src->link[i];
    l->name = NULL;
    cd_profile *p = &l->drive;
    p->kt = p->kacc = p->kx = p->kv = NULL;
    bad = copy_name(&l->name, src->link[i].name) ||
          copy_doubles(&p->kt, src->link[i].drive.kt, p->nknots) ||
          copy_doubles(&p->kacc, src->link[i].drive.kacc, p->nknots);
  }
  for (int i = 0; !bad && i < src->nsde; i++) {
    dst->sde[i] = src->sde[i];
    bad = copy_name(&dst->sde[i].name, src->sde[i].name);
  }
  for (int i = 0; !bad && i < src->npoint; i++) {
    dst->point[i] = src->point[i];
    bad = copy_name(&dst->point[i].name, src->point[i].name);
  }
  for (int i = 0; !bad && i < src->nload; i++) {
    dst->load[i] = src->load[i];
    bad = copy_name(&dst->load[i].name, src->load[i].name);
  }
  if (bad) cd_spec_free(dst);
  return bad ? -1 : 0;
}
