/* The crane as glTF 2.0 binary (.glb): one node per body (the base, each
 * chain link, each load, each support from its pad to the base), meshes
 * made from the same shapes as the pictures (render/mesh.c) with the same
 * colours as materials, the ground with the pads, the tracked points as
 * named nodes, and one animation over the whole manoeuvre (translation and
 * rotation per node at every output sample; the supports also scale along
 * their axis). Every node hangs under a root that turns the crane's z-up
 * frame {O} into glTF's y-up, so a node's own transform is its frame in
 * {O}. Written with cJSON and a byte buffer; no other library. */
#include <cJSON.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cdrender.h"
#include "cdutil.h"
#include "render_int.h"

enum { MAX_MATS = 64 };

typedef struct {
  cd_buf bin;    /* the BIN chunk */
  cJSON *root;   /* the JSON chunk */
  cJSON *views;  /* bufferViews */
  cJSON *access; /* accessors */
  float col[MAX_MATS][4];
  int nmat;
  cJSON *mats;
} glb;

/* Appends floats to the BIN chunk as a bufferView and an accessor of
 * `type` ("SCALAR", "VEC3", "VEC4") with min/max when asked; returns the
 * accessor's index, -1 when out of memory. */
static int put_floats(glb *g, const float *f, int count, int comps, const char *type, int minmax,
                      int target) {
  while (g->bin.n % 4) cd_buf_putc(&g->bin, 0);
  size_t off = g->bin.n, bytes = sizeof(float) * (size_t)count * comps;
  cd_buf_put(&g->bin, f, bytes);
  if (g->bin.oom) return -1;
  cJSON *v = cJSON_CreateObject();
  cJSON_AddNumberToObject(v, "buffer", 0);
  cJSON_AddNumberToObject(v, "byteOffset", (double)off);
  cJSON_AddNumberToObject(v, "byteLength", (double)bytes);
  if (target) cJSON_AddNumberToObject(v, "target", target);
  cJSON_AddItemToArray(g->views, v);
  cJSON *a = cJSON_CreateObject();
  cJSON_AddNumberToObject(a, "bufferView", cJSON_GetArraySize(g->views) - 1);
  cJSON_AddNumberToObject(a, "componentType", 5126); /* FLOAT */
  cJSON_AddNumberToObject(a, "count", count);
  cJSON_AddStringToObject(a, "type", type);
  if (minmax) {
    double lo[4], hi[4];
    for (int c = 0; c < comps; c++) lo[c] = INFINITY, hi[c] = -INFINITY;
    for (int i = 0; i < count; i++)
      for (int c = 0; c < comps; c++) {
        double x = f[(size_t)i * comps + c];
        lo[c] = fmin(lo[c], x), hi[c] = fmax(hi[c], x);
      }
    cJSON_AddItemToObject(a, "min", cJSON_CreateDoubleArray(lo, comps));
    cJSON_AddItemToObject(a, "max", cJSON_CreateDoubleArray(hi, comps));
  }
  cJSON_AddItemToArray(g->access, a);
  return cJSON_GetArraySize(g->access) - 1;
}

/* Are two rgba colours equal? */
static int same_color(const float a[4], const float b[4]) {
  return a[0] == b[0] && a[1] == b[1] && a[2] == b[2] && a[3] == b[3];
}

/* Index of the material of colour c (made on first use). */
static int material(glb *g, const float c[4]) {
  for (int i = 0; i < g->nmat; i++)
    if (same_color(g->col[i], c)) return i;
  if (g->nmat == MAX_MATS) return 0;
  memcpy(g->col[g->nmat], c, sizeof g->col[0]);
  cJSON *m = cJSON_CreateObject();
  char name[48];
  snprintf(name, sizeof name, "rgb %.3f %.3f %.3f", c[0], c[1], c[2]);
  cJSON_AddStringToObject(m, "name", name);
  cJSON *pbr = cJSON_AddObjectToObject(m, "pbrMetallicRoughness");
  double bc[4] = {c[0], c[1], c[2], 1};
  cJSON_AddItemToObject(pbr, "baseColorFactor", cJSON_CreateDoubleArray(bc, 4));
  cJSON_AddNumberToObject(pbr, "metallicFactor", 0);
  cJSON_AddNumberToObject(pbr, "roughnessFactor", 0.6);
  cJSON_AddItemToArray(g->mats, m);
  return g->nmat++;
}

/* World (x) of local point p in the 3x4 frame M, and the inverse. */
static void xf(const double *M, const double p[3], double w[3]) {
  for (int i = 0; i < 3; i++)
    w[i] = M[4 * i] * p[0] + M[4 * i + 1] * p[1] + M[4 * i + 2] * p[2] + M[4 * i + 3];
}
static void xf_inv(const double *M, const double w[3], double p[3]) {
  double d[3] = {w[0] - M[3], w[1] - M[7], w[2] - M[11]};
  for (int i = 0; i < 3; i++) p[i] = M[i] * d[0] + M[4 + i] * d[1] + M[8 + i] * d[2];
}

/* The unit mesh of a shape and its per-axis scale (spring: sized). */
static int shape_mesh(const cd_shape *h, const cd_mesh unit[4], cd_mesh *tmp, cd_mesh *m,
                      double sc[3]) {
  sc[0] = sc[1] = sc[2] = 1;
  switch (h->kind) {
  case CD_SH_BOX: *m = unit[0], sc[0] = h->size[0], sc[1] = h->size[1], sc[2] = h->size[2]; break;
  case CD_SH_CYLINDER: *m = unit[1], sc[0] = sc[1] = h->size[0], sc[2] = h->size[1]; break;
  case CD_SH_CONE: *m = unit[2], sc[0] = sc[1] = h->size[0], sc[2] = h->size[1]; break;
  case CD_SH_SPHERE: *m = unit[3], sc[0] = sc[1] = sc[2] = h->size[0]; break;
  case CD_SH_SPRING:
    tmp->v = malloc(sizeof(float) * cd_mesh_spring_floats(h->size[2]));
    if (!tmp->v) return -1;
    tmp->n = cd_mesh_spring(tmp->v, h->size[0], h->size[1], h->size[2], h->width);
    *m = *tmp;
    break;
  default: return 1; /* not a solid */
  }
  return 0;
}

/* Mesh of a body: its shapes (world, at the first sample) in the body's
 * frame F, one primitive per colour. Returns the mesh index or -1 (none). */
static int body_mesh(glb *g, cJSON *meshes, const cd_scene *s, int body, const double *F,
                     const cd_mesh unit[4], const char *name, int ground) {
  cJSON *prims = cJSON_CreateArray();
  float done[MAX_MATS][4];
  int ndone = 0;
  for (int k = 0; k < s->nsh; k++) {
    const cd_shape *h0 = &s->sh[k];
    int mine = ground ? (h0->kind == CD_SH_GROUND || h0->body == CD_BODY_GROUND)
                      : h0->body == body && h0->kind != CD_SH_GROUND;
    if (!mine || h0->kind == CD_SH_POLYLINE) continue;
    int seen = 0;
    for (int i = 0; i < ndone; i++) seen |= same_color(done[i], h0->color);
    if (seen || ndone == MAX_MATS) continue;
    memcpy(done[ndone++], h0->color, sizeof done[0]);
    cd_buf pos = {0}, nrm = {0};
    for (int j = k; j < s->nsh; j++) { /* every shape of this body and colour */
      const cd_shape *h = &s->sh[j];
      int his = ground ? (h->kind == CD_SH_GROUND || h->body == CD_BODY_GROUND)
                       : h->body == body && h->kind != CD_SH_GROUND;
      if (!his || !same_color(h->color, h0->color)) continue;
      cd_mesh m, tmp = {NULL, 0};
      double sc[3], M[12];
      memcpy(M, h->M, sizeof M);
      if (h->kind == CD_SH_GROUND) { /* a thin slab, top at the ground's height */
        static const cd_shape slab = {.kind = CD_SH_BOX};
        if (shape_mesh(&slab, unit, &tmp, &m, sc)) continue;
        sc[0] = 2 * h->size[0], sc[1] = 2 * h->size[1], sc[2] = 0.02;
        M[11] -= 0.01;
      } else if (shape_mesh(h, unit, &tmp, &m, sc)) {
        continue;
      }
      for (int v = 0; v < m.n; v++) {
        const float *q = m.v + 6 * v;
        double lp[3] = {q[3] * sc[0], q[4] * sc[1], q[5] * sc[2]}, w[3], b[3];
        double ln[3] = {q[0] / sc[0], q[1] / sc[1], q[2] / sc[2]}, wn[3], bn[3];
        xf(M, lp, w);
        xf_inv(F, w, b);
        for (int i = 0; i < 3; i++)
          wn[i] = M[4 * i] * ln[0] + M[4 * i + 1] * ln[1] + M[4 * i + 2] * ln[2];
        for (int i = 0; i < 3; i++) bn[i] = F[i] * wn[0] + F[4 + i] * wn[1] + F[8 + i] * wn[2];
        double nn = sqrt(bn[0] * bn[0] + bn[1] * bn[1] + bn[2] * bn[2]);
        float fp[3] = {(float)b[0], (float)b[1], (float)b[2]};
        float fn[3] = {(float)(bn[0] / nn), (float)(bn[1] / nn), (float)(bn[2] / nn)};
        cd_buf_put(&pos, fp, sizeof fp);
        cd_buf_put(&nrm, fn, sizeof fn);
      }
      free(tmp.v);
    }
    int nv = (int)(pos.n / (3 * sizeof(float)));
    if (nv > 0 && !pos.oom && !nrm.oom) {
      int ap = put_floats(g, (const float *)(void *)pos.p, nv, 3, "VEC3", 1, 34962);
      int an = put_floats(g, (const float *)(void *)nrm.p, nv, 3, "VEC3", 0, 34962);
      cJSON *pr = cJSON_CreateObject();
      cJSON *at = cJSON_AddObjectToObject(pr, "attributes");
      cJSON_AddNumberToObject(at, "POSITION", ap);
      cJSON_AddNumberToObject(at, "NORMAL", an);
      cJSON_AddNumberToObject(pr, "material", material(g, h0->color));
      cJSON_AddItemToArray(prims, pr);
    }
    cd_buf_free(&pos);
    cd_buf_free(&nrm);
  }
  if (cJSON_GetArraySize(prims) == 0) {
    cJSON_Delete(prims);
    return -1;
  }
  cJSON *me = cJSON_CreateObject();
  cJSON_AddStringToObject(me, "name", name);
  cJSON_AddItemToObject(me, "primitives", prims);
  cJSON_AddItemToArray(meshes, me);
  return cJSON_GetArraySize(meshes) - 1;
}

/* Unit quaternion (x y z w) of the rotation part of a 3x4 frame. */
static void quat_of_frame(const double *M, double q[4]) {
  double m00 = M[0], m01 = M[1], m02 = M[2], m10 = M[4], m11 = M[5], m12 = M[6], m20 = M[8],
         m21 = M[9], m22 = M[10], tr = m00 + m11 + m22;
  if (tr > 0) {
    double s = sqrt(tr + 1) * 2;
    q[3] = 0.25 * s, q[0] = (m21 - m12) / s, q[1] = (m02 - m20) / s, q[2] = (m10 - m01) / s;
  } else if (m00 > m11 && m00 > m22) {
    double s = sqrt(1 + m00 - m11 - m22) * 2;
    q[3] = (m21 - m12) / s, q[0] = 0.25 * s, q[1] = (m01 + m10) / s, q[2] = (m02 + m20) / s;
  } else if (m11 > m22) {
    double s = sqrt(1 + m11 - m00 - m22) * 2;
    q[3] = (m02 - m20) / s, q[0] = (m01 + m10) / s, q[1] = 0.25 * s, q[2] = (m12 + m21) / s;
  } else {
    double s = sqrt(1 + m22 - m00 - m11) * 2;
    q[3] = (m10 - m01) / s, q[0] = (m02 + m20) / s, q[1] = (m12 + m21) / s, q[2] = 0.25 * s;
  }
  double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  for (int i = 0; i < 4; i++) q[i] /= n;
}

typedef struct {
  int node;
  float *tr, *rot, *scale; /* (n x 3), (n x 4), (n x 3) or NULL */
  double prev[4];          /* the last quaternion (kept on one hemisphere) */
} track;

/* Records frame F (and scale z, 0 = none) of a track at sample i. */
static void record(track *t, int i, const double *F, double sz) {
  double q[4];
  quat_of_frame(F, q);
  if (i > 0 && q[0] * t->prev[0] + q[1] * t->prev[1] + q[2] * t->prev[2] + q[3] * t->prev[3] < 0)
    for (int k = 0; k < 4; k++) q[k] = -q[k]; /* the shorter way between samples */
  memcpy(t->prev, q, sizeof q);
  for (int k = 0; k < 3; k++) t->tr[3 * i + k] = (float)F[4 * k + 3];
  for (int k = 0; k < 4; k++) t->rot[4 * i + k] = (float)q[k];
  if (t->scale) t->scale[3 * i] = t->scale[3 * i + 1] = 1, t->scale[3 * i + 2] = (float)sz;
}

/* A node with a name, mesh (or -1) and its pose at the first sample. */
static int add_node(cJSON *nodes, cJSON *kids, const char *name, int mesh, const track *t) {
  cJSON *n = cJSON_CreateObject();
  cJSON_AddStringToObject(n, "name", name);
  if (mesh >= 0) cJSON_AddNumberToObject(n, "mesh", mesh);
  double tr[3] = {t->tr[0], t->tr[1], t->tr[2]},
         q[4] = {t->rot[0], t->rot[1], t->rot[2], t->rot[3]};
  cJSON_AddItemToObject(n, "translation", cJSON_CreateDoubleArray(tr, 3));
  cJSON_AddItemToObject(n, "rotation", cJSON_CreateDoubleArray(q, 4));
  cJSON_AddItemToArray(nodes, n);
  int id = cJSON_GetArraySize(nodes) - 1;
  cJSON_AddItemToArray(kids, cJSON_CreateNumber(id));
  return id;
}

/* One channel of the animation: sampler (input = times) and target. */
static void channel(glb *g, cJSON *samplers, cJSON *channels, int times, int node, const char *path,
                    const float *v, int n, int comps) {
  int acc = put_floats(g, v, n, comps, comps == 4 ? "VEC4" : "VEC3", 0, 0);
  cJSON *s = cJSON_CreateObject();
  cJSON_AddNumberToObject(s, "input", times);
  cJSON_AddNumberToObject(s, "output", acc);
  cJSON_AddStringToObject(s, "interpolation", "LINEAR");
  cJSON_AddItemToArray(samplers, s);
  cJSON *c = cJSON_CreateObject();
  cJSON_AddNumberToObject(c, "sampler", cJSON_GetArraySize(samplers) - 1);
  cJSON *tg = cJSON_AddObjectToObject(c, "target");
  cJSON_AddNumberToObject(tg, "node", node);
  cJSON_AddStringToObject(tg, "path", path);
  cJSON_AddItemToArray(channels, c);
}

/* The support shape of body b in s (spring or leg), or NULL. */
static const cd_shape *support_shape(const cd_scene *s, int b) {
  for (int k = 0; k < s->nsh; k++)
    if (s->sh[k].body == b) return &s->sh[k];
  return NULL;
}

/* Writes the GLB container: header, JSON chunk, BIN chunk. */
static int container(glb *g, unsigned char **out, size_t *len) {
  while (g->bin.n % 4) cd_buf_putc(&g->bin, 0);
  cJSON *bufs = cJSON_AddArrayToObject(g->root, "buffers");
  cJSON *b = cJSON_CreateObject();
  cJSON_AddNumberToObject(b, "byteLength", (double)g->bin.n);
  cJSON_AddItemToArray(bufs, b);
  char *js = cJSON_PrintUnformatted(g->root);
  if (!js || g->bin.oom) {
    free(js);
    return -1;
  }
  size_t jl = strlen(js), jp = (jl + 3) / 4 * 4;
  size_t total = 12 + 8 + jp + 8 + g->bin.n;
  unsigned char *o = malloc(total);
  if (!o) {
    free(js);
    return -1;
  }
  uint32_t hdr[5] = {0x46546C67u, 2, (uint32_t)total, (uint32_t)jp, 0x4E4F534Au};
  memcpy(o, hdr, sizeof hdr); /* little-endian host (x86-64, as the build) */
  for (size_t i = 0; i < jp; i++) o[20 + i] = i < jl ? (unsigned char)js[i] : ' '; /* padded */
  uint32_t bh[2] = {(uint32_t)g->bin.n, 0x004E4942u};
  memcpy(o + 20 + jp, bh, sizeof bh);
  memcpy(o + 28 + jp, g->bin.p, g->bin.n);
  free(js);
  *out = o;
  *len = total;
  return 0;
}

/* The crane of a run as glTF binary; see cdrender.h. */
int cd_render_gltf(const cd_model *m, const cd_result *res, double exaggerate, unsigned char **out,
                   size_t *len) {
  *out = NULL;
  *len = 0;
  if (!cd_render_result_ok(m, res) || !(exaggerate >= 0 && exaggerate <= 1000))
    return CD_RENDER_EFAIL;
  const cd_spec *sp = cd_model_spec(m);
  cd_run_view v;
  cd_render_run_view(m, res, &v);
  v.exaggerate = exaggerate == 0 ? 1 : exaggerate;
  /* samples with increasing float times (the animation's input) */
  int *use = malloc(sizeof(int) * (size_t)res->n), n = 0;
  float *times = malloc(sizeof(float) * (size_t)res->n);
  if (!use || !times) {
    free(use);
    free(times);
    return CD_RENDER_EFAIL;
  }
  for (int i = 0; i < res->n; i++)
    if (n == 0 || (float)res->t[i] > times[n - 1]) times[n] = (float)res->t[i], use[n++] = i;
  const int nb = sp->nlink + sp->nload + sp->nsde, np = res->npoint;
  /* per body and point its track; the frames of the links now and at the
   * start, the points, the first length of each support, the first frame
   * of each body */
  track *tk = calloc((size_t)nb + (size_t)np, sizeof *tk);
  double(*B0)[12] = calloc((size_t)sp->nlink, sizeof *B0);
  double(*B)[12] = calloc((size_t)sp->nlink, sizeof *B);
  double *pts = calloc(3 * (size_t)np + 1, sizeof *pts);
  double *L0 = calloc((size_t)sp->nsde + 1, sizeof *L0);
  double(*F0)[12] = calloc((size_t)nb, sizeof *F0);
  int rc = tk && B0 && B && pts && L0 && F0 ? 0 : -1;
  for (int b = 0; b < nb + np && tk; b++) {
    tk[b].tr = malloc(sizeof(float) * 3 * (size_t)n);
    tk[b].rot = malloc(sizeof(float) * 4 * (size_t)n);
    if (b >= sp->nlink + sp->nload && b < nb) tk[b].scale = malloc(sizeof(float) * 3 * (size_t)n);
    if (!tk[b].tr || !tk[b].rot || (b >= sp->nlink + sp->nload && b < nb && !tk[b].scale)) rc = -1;
  }
  cd_scene s, s0;
  cd_scene_init(&s);
  cd_scene_init(&s0);
  if (!rc) cd_run_base0(&v, B0);
  /* every sample: the crane's scene, the frames of its bodies */
  for (int j = 0; j < n && !rc; j++) {
    const int i = use[j];
    cd_pose p;
    if (!cd_run_pose(&v, res->q + (size_t)i * res->nfull, res->points + (size_t)i * 3 * np, B, pts,
                     B0[0], 1.0f, &p)) {
      rc = -1;
      break;
    }
    cd_scene *sc = j == 0 ? &s0 : &s;
    cd_scene_clear(sc);
    cd_scene_add_crane(sc, &p);
    if (sc->oom) rc = -1;
    for (int k = 0; k < sp->nlink; k++) {
      record(&tk[k], j, B[k], 0);
      if (j == 0) memcpy(F0[k], B[k], sizeof B[k]);
    }
    for (int l = 0; l < sp->nload; l++) { /* at its point, turning with the point's link */
      double F[12];
      const int pt = sp->load[l].point, link = sp->point[pt].link;
      memcpy(F, B[link], sizeof F);
      for (int r = 0; r < 3; r++) F[4 * r + 3] = p.points[3 * pt + r];
      record(&tk[sp->nlink + l], j, F, 0);
      if (j == 0) memcpy(F0[sp->nlink + l], F, sizeof F);
    }
    for (int e = 0; e < sp->nsde; e++) { /* pad to base: frame of the shape, stretched */
      const cd_shape *h = support_shape(sc, CD_BODY_SUPPORT + e);
      const cd_shape *h0 = support_shape(&s0, CD_BODY_SUPPORT + e);
      track *t = &tk[sp->nlink + sp->nload + e];
      if (j == 0) {
        if (h) memcpy(F0[sp->nlink + sp->nload + e], h->M, sizeof h->M);
        L0[e] = h ? h->size[1] : 0;
      }
      if (h && h0 && L0[e] > 0)
        record(t, j, h->M, h->size[1] / L0[e]);
      else if (h0) /* lifted: drawn as nothing at this sample */
        record(t, j, h0->M, 1e-6);
      else
        record(t, j, B[0], 1e-6);
    }
    for (int k = 0; k < np; k++) {
      double F[12] = {1, 0, 0, p.points[3 * k],    0, 1, 0, p.points[3 * k + 1],
                      0, 0, 1, p.points[3 * k + 2]};
      record(&tk[nb + k], j, F, 0);
    }
  }
  glb g = {{0}, cJSON_CreateObject(), NULL, NULL, {{0}}, 0, NULL};
  if (!rc) {
    cJSON *asset = cJSON_AddObjectToObject(g.root, "asset");
    cJSON_AddStringToObject(asset, "version", "2.0");
    cJSON_AddStringToObject(asset, "generator", "cranedyn " CD_VERSION);
    char copy[240];
    snprintf(copy, sizeof copy, "%.150s, spec sha256 %s", sp->name, sp->hash_hex);
    cJSON_AddStringToObject(asset, "copyright", copy);
    cJSON_AddNumberToObject(g.root, "scene", 0);
    cJSON *scenes = cJSON_AddArrayToObject(g.root, "scenes");
    cJSON *nodes = cJSON_AddArrayToObject(g.root, "nodes");
    cJSON *meshes = cJSON_AddArrayToObject(g.root, "meshes");
    g.mats = cJSON_AddArrayToObject(g.root, "materials");
    g.views = cJSON_AddArrayToObject(g.root, "bufferViews");
    g.access = cJSON_AddArrayToObject(g.root, "accessors");
    cJSON *sc = cJSON_CreateObject();
    cJSON_AddStringToObject(sc, "name", sp->name);
    cJSON *sroots = cJSON_AddArrayToObject(sc, "nodes");
    cJSON_AddItemToArray(scenes, sc);
    /* root: {O} is z-up, glTF y-up: -90 degrees about x */
    cJSON *root = cJSON_CreateObject();
    cJSON_AddStringToObject(root, "name", "crane (frame O, z up)");
    double rq[4] = {-sqrt(0.5), 0, 0, sqrt(0.5)};
    cJSON_AddItemToObject(root, "rotation", cJSON_CreateDoubleArray(rq, 4));
    cJSON *kids = cJSON_AddArrayToObject(root, "children");
    cJSON_AddItemToArray(nodes, root);
    cJSON_AddItemToArray(sroots, cJSON_CreateNumber(0));
    cd_mesh unit[4] = {{0}};
    if (cd_mesh_cube(&unit[0]) || cd_mesh_cylinder(&unit[1]) || cd_mesh_cone(&unit[2]) ||
        cd_mesh_sphere(&unit[3]))
      rc = -1;
    /* the ground and pads: one still node */
    cd_camera cam;
    cd_shape ground;
    double f[3], u[3];
    cd_view_dirs("iso", f, u);
    cd_scene tmp;
    cd_scene_init(&tmp);
    if (!rc && cd_scene_run_camera(&tmp, &v, 640, 480, f, u, &cam, &ground) == 0)
      cd_scene_push_copy(&s0, &ground);
    cd_scene_free(&tmp);
    static const double I[12] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};
    int gm = rc ? -1 : body_mesh(&g, meshes, &s0, CD_BODY_GROUND, I, unit, "ground and pads", 1);
    if (gm >= 0) {
      cJSON *gn = cJSON_CreateObject();
      cJSON_AddStringToObject(gn, "name", "ground and pads");
      cJSON_AddNumberToObject(gn, "mesh", gm);
      cJSON_AddItemToArray(nodes, gn);
      cJSON_AddItemToArray(kids, cJSON_CreateNumber(cJSON_GetArraySize(nodes) - 1));
    }
    for (int b = 0; b < nb && !rc; b++) {
      char *name = NULL;
      int named;
      if (b < sp->nlink)
        named = asprintf(&name, "%s", b == 0 ? "base" : sp->link[b].name);
      else if (b < sp->nlink + sp->nload)
        named = asprintf(&name, "load %s", sp->load[b - sp->nlink].name);
      else
        named = asprintf(&name, "support %s", sp->sde[b - sp->nlink - sp->nload].name);
      if (named < 0) {
        rc = -1;
        break;
      }
      int body = b < sp->nlink               ? b
                 : b < sp->nlink + sp->nload ? CD_BODY_LOAD + (b - sp->nlink)
                                             : CD_BODY_SUPPORT + (b - sp->nlink - sp->nload);
      int me = body_mesh(&g, meshes, &s0, body, F0[b], unit, name, 0);
      tk[b].node = add_node(nodes, kids, name, me, &tk[b]);
      free(name);
    }
    for (int k = 0; k < np && !rc; k++) {
      char *name = NULL;
      if (asprintf(&name, "point %s", sp->point[k].name) < 0) {
        rc = -1;
        break;
      }
      tk[nb + k].node = add_node(nodes, kids, name, -1, &tk[nb + k]);
      free(name);
    }
    for (int i = 0; i < 4; i++) free(unit[i].v);
    /* the animation */
    int tin = rc ? -1 : put_floats(&g, times, n, 1, "SCALAR", 1, 0);
    cJSON *anims = cJSON_AddArrayToObject(g.root, "animations");
    cJSON *an = cJSON_CreateObject();
    cJSON_AddStringToObject(an, "name", "manoeuvre");
    cJSON *samplers = cJSON_AddArrayToObject(an, "samplers");
    cJSON *channels = cJSON_AddArrayToObject(an, "channels");
    cJSON_AddItemToArray(anims, an);
    for (int b = 0; b < nb + np && !rc && n > 1; b++) {
      channel(&g, samplers, channels, tin, tk[b].node, "translation", tk[b].tr, n, 3);
      if (b < nb) channel(&g, samplers, channels, tin, tk[b].node, "rotation", tk[b].rot, n, 4);
      if (tk[b].scale) channel(&g, samplers, channels, tin, tk[b].node, "scale", tk[b].scale, n, 3);
    }
    if (n <= 1) cJSON_DeleteItemFromObject(g.root, "animations");
    cJSON *extras = cJSON_AddObjectToObject(g.root, "extras");
    cJSON_AddStringToObject(extras, "spec_sha256", sp->hash_hex);
    cJSON_AddNumberToObject(extras, "exaggerate", v.exaggerate);
    if (!rc) rc = container(&g, out, len);
  }
  cJSON_Delete(g.root);
  cd_buf_free(&g.bin);
  for (int b = 0; b < nb + np && tk; b++) free(tk[b].tr), free(tk[b].rot), free(tk[b].scale);
  free(tk);
  free(B0);
  free(B);
  free(pts);
  free(L0);
  free(F0);
  cd_scene_free(&s);
  cd_scene_free(&s0);
  free(use);
  free(times);
  return rc ? CD_RENDER_EFAIL : 0;
}
