/* The glTF binary of a run, parsed back: the container, one node per link
 * with the engine's frames at three times (translation within 1e-6 m,
 * rotation within 1e-6), points at the result's positions, the
 * exaggeration applied to the base. */
#include <cJSON.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cdrender.h"
#include "render/fixture.h"
#include "test.h"

typedef struct {
  cJSON *json;
  const unsigned char *bin;
  size_t binlen;
} glb_doc;

/* Splits a GLB into its JSON (parsed) and BIN chunks. 0 ok. */
static int glb_parse(const unsigned char *b, size_t n, glb_doc *d) {
  uint32_t h[5], bh[2];
  if (n < 28) return -1;
  memcpy(h, b, sizeof h);
  if (h[0] != 0x46546C67u || h[1] != 2 || h[2] != n || h[4] != 0x4E4F534Au) return -1;
  if (20 + (size_t)h[3] + 8 > n) return -1;
  memcpy(bh, b + 20 + h[3], sizeof bh);
  if (bh[1] != 0x004E4942u || 28 + (size_t)h[3] + bh[0] != n) return -1;
  d->json = cJSON_ParseWithLength((const char *)b + 20, h[3]);
  d->bin = b + 28 + h[3];
  d->binlen = bh[0];
  return d->json ? 0 : -1;
}

/* Float k of accessor a (component c of element i). */
static double acc_at(const glb_doc *d, int a, int i, int c) {
  cJSON *acc = cJSON_GetArrayItem(cJSON_GetObjectItem(d->json, "accessors"), a);
  int view = cJSON_GetObjectItem(acc, "bufferView")->valueint;
  const char *type = cJSON_GetObjectItem(acc, "type")->valuestring;
  int comps = !strcmp(type, "VEC4") ? 4 : !strcmp(type, "VEC3") ? 3 : 1;
  cJSON *bv = cJSON_GetArrayItem(cJSON_GetObjectItem(d->json, "bufferViews"), view);
  size_t off = (size_t)cJSON_GetObjectItem(bv, "byteOffset")->valuedouble;
  float f;
  memcpy(&f, d->bin + off + sizeof(float) * ((size_t)i * comps + c), sizeof f);
  return f;
}

/* Index of the node named name, or -1. */
static int node_named(const glb_doc *d, const char *name) {
  cJSON *nodes = cJSON_GetObjectItem(d->json, "nodes");
  for (int i = 0; i < cJSON_GetArraySize(nodes); i++) {
    cJSON *nm = cJSON_GetObjectItem(cJSON_GetArrayItem(nodes, i), "name");
    if (nm && !strcmp(nm->valuestring, name)) return i;
  }
  return -1;
}

/* The output accessor of the animation channel (node, path), or -1. */
static int channel_output(const glb_doc *d, int node, const char *path, int *input) {
  cJSON *an = cJSON_GetArrayItem(cJSON_GetObjectItem(d->json, "animations"), 0);
  cJSON *ch = cJSON_GetObjectItem(an, "channels"), *sa = cJSON_GetObjectItem(an, "samplers");
  for (int i = 0; i < cJSON_GetArraySize(ch); i++) {
    cJSON *c = cJSON_GetArrayItem(ch, i), *t = cJSON_GetObjectItem(c, "target");
    if (cJSON_GetObjectItem(t, "node")->valueint != node ||
        strcmp(cJSON_GetObjectItem(t, "path")->valuestring, path))
      continue;
    cJSON *s = cJSON_GetArrayItem(sa, cJSON_GetObjectItem(c, "sampler")->valueint);
    *input = cJSON_GetObjectItem(s, "input")->valueint;
    return cJSON_GetObjectItem(s, "output")->valueint;
  }
  return -1;
}

/* Rotation matrix (row-major 3x3) of a unit quaternion x y z w. */
static void quat_matrix(const double q[4], double R[9]) {
  double x = q[0], y = q[1], z = q[2], w = q[3];
  R[0] = 1 - 2 * (y * y + z * z), R[1] = 2 * (x * y - z * w), R[2] = 2 * (x * z + y * w);
  R[3] = 2 * (x * y + z * w), R[4] = 1 - 2 * (x * x + z * z), R[5] = 2 * (y * z - x * w);
  R[6] = 2 * (x * z - y * w), R[7] = 2 * (y * z + x * w), R[8] = 1 - 2 * (x * x + y * y);
}

/* Checks every link node against the engine's frames at samples idx, and
 * every point node against pts (the result's or exaggerated ones). */
static void check_frames(const glb_doc *d, const cd_model *m, const cd_result *res,
                         const double *qs, const int idx[3], const char *what) {
  const cd_spec *sp = cd_model_spec(m);
  double B[T_MAX_LINKS][12];
  double worst_t = 0, worst_r = 0;
  for (int k = 0; k < sp->nlink; k++) {
    int node = node_named(d, k == 0 ? "base" : sp->link[k].name), in = -1;
    CHECK_MSG(node >= 0, "%s: node of link %d", what, k);
    int tr = node >= 0 ? channel_output(d, node, "translation", &in) : -1;
    int ro = node >= 0 ? channel_output(d, node, "rotation", &in) : -1;
    CHECK_MSG(tr >= 0 && ro >= 0, "%s: channels of link %d", what, k);
    if (tr < 0 || ro < 0) continue;
    for (int j = 0; j < 3; j++) {
      const int i = idx[j];
      CHECK(fabs(acc_at(d, in, i, 0) - res->t[i]) < 1e-6 * (1 + res->t[i]));
      cd_model_frames(m, qs + (size_t)i * res->nfull, B);
      double q[4], R[9];
      for (int c = 0; c < 4; c++) q[c] = acc_at(d, ro, i, c);
      quat_matrix(q, R);
      for (int r = 0; r < 3; r++) {
        worst_t = fmax(worst_t, fabs(acc_at(d, tr, i, r) - B[k][4 * r + 3]));
        for (int c = 0; c < 3; c++) worst_r = fmax(worst_r, fabs(R[3 * r + c] - B[k][4 * r + c]));
      }
    }
  }
  /* 1e-6 m: float32 holds ~10 m to 4.8e-7 m (half its 9.5e-7 step);
   * 1e-6 on rotation entries: float32 quaternion components (6e-8) turned
   * into a matrix */
  CHECK_MSG(worst_t < 1e-6, "%s: translation off by %.3g m", what, worst_t);
  CHECK_MSG(worst_r < 1e-6, "%s: rotation off by %.3g", what, worst_r);
  for (int k = 0; k < res->npoint; k++) {
    char name[80];
    snprintf(name, sizeof name, "point %s", sp->point[k].name);
    int node = node_named(d, name), in = -1;
    int tr = node >= 0 ? channel_output(d, node, "translation", &in) : -1;
    CHECK_MSG(tr >= 0, "%s: %s", what, name);
    for (int j = 0; j < 3 && tr >= 0; j++) {
      double p[3];
      cd_model_point(m, qs + (size_t)idx[j] * res->nfull, k, p);
      for (int c = 0; c < 3; c++)
        CHECK_MSG(fabs(acc_at(d, tr, idx[j], c) - p[c]) < 1e-6, "%s: %s at sample %d", what, name,
                  idx[j]);
    }
  }
}

TEST(gltf_nodes_follow_the_engine_frames) {
  const fx_run *run = fx_reference_run();
  if (!run) return;
  const cd_result *res = &run->res;
  unsigned char *glb = NULL;
  size_t len = 0;
  CHECK(cd_render_gltf(run->m, res, 1, &glb, &len) == 0);
  glb_doc d = {0};
  CHECK(glb && glb_parse(glb, len, &d) == 0);
  if (d.json) {
    fx_write("scene.glb", glb, len);
    cJSON *asset = cJSON_GetObjectItem(d.json, "asset");
    CHECK(!strcmp(cJSON_GetObjectItem(asset, "version")->valuestring, "2.0"));
    const int idx[3] = {0, res->n / 3, res->n - 1}; /* 0 s, 4 s, 12 s */
    check_frames(&d, run->m, res, res->q, idx, "x1");
    /* one mesh per body with the pictures' colours: the first link's
     * material is its palette colour */
    double rgb[3];
    cd_palette_link(1, rgb);
    char mat[48];
    snprintf(mat, sizeof mat, "rgb %.3f %.3f %.3f", rgb[0], rgb[1], rgb[2]);
    cJSON *mats = cJSON_GetObjectItem(d.json, "materials");
    int found = 0;
    for (int i = 0; i < cJSON_GetArraySize(mats); i++)
      found |= !strcmp(cJSON_GetObjectItem(cJSON_GetArrayItem(mats, i), "name")->valuestring, mat);
    CHECK_MSG(found, "material %s", mat);
    cJSON_Delete(d.json);
  }
  free(glb);
  /* exaggerated 20 times: the nodes follow the frames of the exaggerated
   * poses (the base's displacement from its initial pose times 20) */
  glb = NULL;
  CHECK(cd_render_gltf(run->m, res, 20, &glb, &len) == 0);
  memset(&d, 0, sizeof d);
  CHECK(glb && glb_parse(glb, len, &d) == 0);
  double *qe = malloc(sizeof(double) * (size_t)res->n * res->nfull);
  if (d.json && qe) {
    const cd_spec *sp = cd_model_spec(run->m);
    for (int i = 0; i < res->n; i++)
      for (int c = 0; c < res->nfull; c++) {
        double q = res->q[(size_t)i * res->nfull + c];
        qe[(size_t)i * res->nfull + c] = c < 6 ? sp->base_q0[c] + 20 * (q - sp->base_q0[c]) : q;
      }
    const int idx[3] = {0, res->n / 2, res->n - 1};
    check_frames(&d, run->m, res, qe, idx, "x20");
    /* and the base really moved more: its z drop from the unloaded pose */
    int in = -1, tr = channel_output(&d, node_named(&d, "base"), "translation", &in);
    double dz = acc_at(&d, tr, 0, 2) - sp->base_q0[2], dz1 = res->q[2] - sp->base_q0[2];
    CHECK_MSG(fabs(dz - 20 * dz1) < 1e-5 && fabs(dz1) > 1e-3, "base drop %.6f vs 20 x %.6f", dz,
              dz1);
    cJSON_Delete(d.json);
  }
  free(qe);
  free(glb);
}
