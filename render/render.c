/* Public API of the render layer: picture names, checks of the request,
 * and the way from model + result to PNG, SVG or PDF bytes. */
#include "cdrender.h"

#include <cairo.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "render_int.h"

static const char *const NAMES[] = {"initial", "final",    "configurations", "trajectory", "z",
                                    "drives",  "supports", "base",           "profiles",   NULL};
enum { NNAMES = 9 };

/* The picture names, in order (static). */
const char *const *cd_render_names(int *n) {
  if (n) *n = NNAMES;
  return NAMES;
}

/* 1 for a 3D picture, 0 for a chart, -1 for an unknown name. */
int cd_render_is_3d(const char *name) {
  if (!name) return -1;
  for (int i = 0; i < NNAMES; i++)
    if (!strcmp(name, NAMES[i])) return i < 4;
  return -1;
}

static int warm_up(cd_renderer *r);

/* A renderer with its GL context, warmed up (NULL if no context). */
cd_renderer *cd_render_new(void) {
  cd_renderer *r = calloc(1, sizeof *r);
  if (!r) return NULL;
  r->gl = cd_gl_new();
  if (!r->gl) {
    free(r);
    return NULL;
  }
  cd_scene_init(&r->scene);
  cd_text_warm_up();
  if (warm_up(r)) {
    cd_render_free(r);
    return NULL;
  }
  return r;
}

/* Frees a renderer (NULL is fine). */
void cd_render_free(cd_renderer *r) {
  if (!r) return;
  if (r->pic) cairo_surface_destroy(r->pic);
  if (r->chart) cairo_surface_destroy(r->chart);
  cd_png_enc_free(&r->png);
  cd_gl_free(r->gl);
  cd_scene_free(&r->scene);
  free(r);
}

/* Picture size from the options or the default; -2 when out of limits. */
static int size_of(const cd_render_opts *o, int is3d, int *w, int *h) {
  *w = o && o->width ? o->width : (is3d ? 1280 : 1200);
  *h = o && o->height ? o->height : (is3d ? 960 : 800);
  if (*w < CD_RENDER_MIN_SIZE || *w > CD_RENDER_MAX_SIZE || *h < CD_RENDER_MIN_SIZE ||
      *h > CD_RENDER_MAX_SIZE)
    return CD_RENDER_ESIZE;
  return 0;
}

/* Checks a view name (NULL is iso). */
static int view_ok(const cd_render_opts *o) {
  double f[3], u[3];
  return cd_view_dirs(o ? o->view : NULL, f, u) == 0;
}

/* cd_model_frames with the signature the scene builder takes. */
static void model_frames(const void *ctx, const double *qfull, double (*B)[12]) {
  cd_model_frames(ctx, qfull, B);
}

/* Does the result fit the model (sizes the pictures index by)? */
static int result_ok(const cd_model *m, const cd_result *res) {
  const cd_spec *s = cd_model_spec(m);
  return res && res->n >= 1 && res->t && res->q && res->nfull == cd_model_nfull(m) &&
         res->npoint <= s->npoint && res->nsde <= s->nsde && (res->npoint == 0 || res->points) &&
         (res->ndrive == 0 || res->P) && (res->nsde == 0 || res->sde);
}

/* Draws a scene and writes its texts into r->pic. */
int cd_render_scene_pic(cd_renderer *r, const cd_scene *s) {
  const unsigned char *rgba;
  if (cd_gl_draw(r->gl, s, &rgba)) return CD_RENDER_EFAIL;
  r->pic = cd_overlay_scene(s, rgba, r->pic);
  return r->pic ? 0 : CD_RENDER_EFAIL;
}

/* Draws a scene, writes its texts and encodes it. */
static int scene_png(cd_renderer *r, const cd_scene *s, unsigned char **png, size_t *len) {
  if (cd_render_scene_pic(r, s)) return CD_RENDER_EFAIL;
  int rc = cd_png_encode_bgrx(&r->png, cairo_image_surface_get_data(r->pic), s->cam.width,
                              s->cam.height, cairo_image_surface_get_stride(r->pic), CD_PNG_LEVEL,
                              CD_PNG_FILTER, png, len);
  if ((long)s->cam.width * s->cam.height > 2 * 1280L * 960) { /* keep no big buffers */
    cairo_surface_destroy(r->pic);
    r->pic = NULL;
    cd_gl_trim(r->gl);
    cd_png_enc_free(&r->png);
  }
  return rc;
}

/* A picture of the default size with texts in every font size the
 * pictures use, drawn twice and encoded: the first pictures' extra costs
 * (llvmpipe binning buffers, glyph caches, zlib and malloc arenas; 25 ms
 * measured) are paid here. */
static int warm_up(cd_renderer *r) {
  cd_scene *s = &r->scene;
  cd_scene_clear(s);
  double f[3], u[3], lo[3] = {-2, -2, 0}, hi[3] = {2, 2, 3};
  cd_view_dirs("iso", f, u);
  cd_scene_add_ground(s, lo, hi, 0);
  double path[6] = {0, 0, 1, 1, 1, 2};
  cd_scene_add_path(s, path, 2, 3, "P", 0);
  s->legend = 1;
  snprintf(s->title, sizeof s->title, "Initial configuration");
  snprintf(s->subtitle, sizeof s->subtitle, "warm-up | view iso");
  snprintf(s->corner, sizeof s->corner, "t = 0.00 s");
  cd_camera_fit(&s->cam, f, u, lo, hi, 1280, 960);
  for (int i = 0; i < 2; i++) {
    unsigned char *png = NULL;
    size_t len;
    if (scene_png(r, s, &png, &len)) return -1;
    free(png);
  }
  cd_scene_clear(s);
  return 0;
}

/* Chart of nruns runs to PNG (vec = 0) or SVG/PDF (vec = 1, 2). */
static int chart_out(const cd_model *const *models, const cd_result *const *results,
                     const char *const *labels, int nruns, const char *name, int w, int h, int vec,
                     cd_renderer *r, unsigned char **out, size_t *len) {
  const cd_spec *specs[8];
  for (int i = 0; i < nruns; i++) {
    if (!models[i] || !result_ok(models[i], results[i])) return CD_RENDER_EFAIL;
    specs[i] = cd_model_spec(models[i]);
  }
  cd_figure *f = malloc(sizeof *f);
  if (!f) return CD_RENDER_EFAIL;
  double *scratch = NULL;
  int rc = cd_figure_build(f, name, specs, results, labels, nruns, &scratch);
  if (rc == 0)
    rc = vec ? cd_chart_vector(f, w, h, vec == 2, out, len)
             : cd_chart_png(f, w, h, r ? &r->png : NULL, r ? &r->chart : NULL, out, len, NULL);
  else
    rc = rc == -1 ? CD_RENDER_EUNKNOWN : CD_RENDER_EFAIL;
  free(scratch);
  cd_figure_free(f);
  free(f);
  return rc;
}

/* Picture `name` of a run as PNG bytes; see cdrender.h. */
int cd_render_png(cd_renderer *r, const cd_model *m, const cd_result *res, const char *name,
                  const cd_render_opts *opts, unsigned char **png, size_t *len) {
  int is3d = cd_render_is_3d(name), w, h;
  *png = NULL;
  *len = 0;
  if (is3d < 0 || !view_ok(opts)) return CD_RENDER_EUNKNOWN;
  if (size_of(opts, is3d, &w, &h)) return CD_RENDER_ESIZE;
  if (!m || !result_ok(m, res)) return CD_RENDER_EFAIL;
  if (!is3d) return chart_out(&m, &res, NULL, 1, name, w, h, 0, r, png, len);
  if (!r) return CD_RENDER_EFAIL;
  cd_run_view v = {cd_model_spec(m), res, model_frames, m, NULL, 0};
  int rc = cd_scene_build_run(&r->scene, &v, name, w, h, opts ? opts->view : NULL);
  if (rc) return rc == -1 ? CD_RENDER_EUNKNOWN : CD_RENDER_EFAIL;
  return scene_png(r, &r->scene, png, len);
}

/* Chart `name` of a run as SVG or PDF bytes. */
int cd_render_chart_vector(const cd_model *m, const cd_result *res, const char *name,
                           const char *format, const cd_render_opts *opts, unsigned char **out,
                           size_t *len) {
  int is3d = cd_render_is_3d(name), w, h;
  *out = NULL;
  *len = 0;
  if (is3d != 0 || !format || (strcmp(format, "svg") != 0 && strcmp(format, "pdf") != 0))
    return CD_RENDER_EUNKNOWN;
  if (size_of(opts, 0, &w, &h)) return CD_RENDER_ESIZE;
  if (!m || !result_ok(m, res)) return CD_RENDER_EFAIL;
  return chart_out(&m, &res, NULL, 1, name, w, h, strcmp(format, "pdf") ? 1 : 2, NULL, out, len);
}

/* Chart `name` overlaying several runs, as PNG bytes. */
int cd_render_compare_png(cd_renderer *r, const cd_model *const *models,
                          const cd_result *const *results, const char *const *labels, int nruns,
                          const char *name, const cd_render_opts *opts, unsigned char **png,
                          size_t *len) {
  int w, h;
  /* charts need no GL context; a renderer lends its PNG encoder */
  *png = NULL;
  *len = 0;
  if (cd_render_is_3d(name) != 0 || nruns < 1 || nruns > 8) return CD_RENDER_EUNKNOWN;
  if (size_of(opts, 0, &w, &h)) return CD_RENDER_ESIZE;
  if (!models || !results) return CD_RENDER_EFAIL;
  return chart_out(models, results, labels, nruns, name, w, h, 0, r, png, len);
}

/* cd_model_point with the signature the mode scene takes. */
static void model_point(const void *ctx, const double *qfull, int k, double r[3]) {
  cd_model_point(ctx, qfull, k, r);
}

/* Name of full coordinate i (a rigid base's own six included). */
static const char *full_coord_name(const void *ctx, int i) {
  static const char *const base[6] = {"x", "y", "z", "psi", "theta", "phi"};
  const int c = i - (cd_model_nfull(ctx) - cd_model_ncoord(ctx));
  return c >= 0 ? cd_model_coord_name(ctx, c) : base[i];
}

/* Mode k of cd_modes over the full pose vector; see cdrender.h. */
int cd_render_mode_shape_full(const cd_model *m, int nfree, const double *shapes, const int *coord,
                              int k, double *shape_full) {
  const int nfull = cd_model_nfull(m), off = nfull - cd_model_ncoord(m);
  if (k < 0 || k >= nfree || nfree > cd_model_ncoord(m)) return -1;
  for (int i = 0; i < nfull; i++) shape_full[i] = 0;
  for (int i = 0; i < nfree; i++) {
    if (coord[i] < 0 || coord[i] + off >= nfull) return -1;
    shape_full[coord[i] + off] = shapes[(size_t)nfree * i + k];
  }
  return 0;
}

/* The views the scene builders take of a model and a run. */
void cd_render_run_view(const cd_model *m, const cd_result *res, cd_run_view *v) {
  *v = (cd_run_view){cd_model_spec(m), res, model_frames, m, model_point, 0};
}
void cd_render_mode_view(const cd_model *m, cd_mode_view *v) {
  *v = (cd_mode_view){cd_model_spec(m), cd_model_nfull(m), model_frames,
                      model_point,      full_coord_name,   m};
}

/* Does the result fit the model? (for the video calls) */
int cd_render_result_ok(const cd_model *m, const cd_result *res) { return m && result_ok(m, res); }

/* Picture of mode k as PNG bytes; see cdrender.h. */
int cd_render_mode_png(cd_renderer *r, const cd_model *m, const double *qfull_eq,
                       const double *shape_full, double freq_hz, int k, const cd_render_opts *opts,
                       unsigned char **png, size_t *len) {
  int w, h;
  *png = NULL;
  *len = 0;
  if (!view_ok(opts)) return CD_RENDER_EUNKNOWN;
  if (size_of(opts, 1, &w, &h)) return CD_RENDER_ESIZE;
  if (!r || !m || !qfull_eq || !shape_full) return CD_RENDER_EFAIL;
  cd_mode_view v;
  cd_render_mode_view(m, &v);
  int rc = cd_scene_build_mode(&r->scene, &v, qfull_eq, shape_full, freq_hz, k, w, h,
                               opts ? opts->view : NULL, NULL);
  if (rc) return rc == -1 ? CD_RENDER_EUNKNOWN : CD_RENDER_EFAIL;
  return scene_png(r, &r->scene, png, len);
}
