/* cranedyn render: public header of the render layer.
 *
 * Turns a model and its result into pictures with no window and no display:
 * 3D scenes through OSMesa (OpenGL in memory), charts and all text with
 * cairo, PNG bytes with libdeflate. No global mutable state: every thread that
 * renders 3D pictures owns its cd_renderer (its GL context and buffers).
 * The same input gives the same bytes.
 */
#ifndef CDRENDER_H
#define CDRENDER_H

#include <stddef.h>

#include "cdutil.h"
#include "cranedyn.h"

/* One per thread: owns its OSMesa context, buffers and compiled state.
 * Use a renderer from one thread at a time (best: make, use and free it in
 * the same worker thread); different renderers run in parallel. Creating
 * one costs ~0.3 s and ~50 MB (the 4x multisampled 1280 x 960 framebuffer
 * and picture buffers), so keep it for the worker's life. */
typedef struct cd_renderer cd_renderer;

/* New renderer; the GL shader compilation is paid here (a warm-up frame).
 * NULL if no GL context could be made. */
cd_renderer *cd_render_new(void);
void cd_render_free(cd_renderer *r);

typedef struct {
  int width, height; /* px; 0 = default of the picture */
  const char *view;  /* "iso" (default), "side", "front", "top"; NULL = iso */
} cd_render_opts;

enum { CD_RENDER_MIN_SIZE = 64, CD_RENDER_MAX_SIZE = 4096 };

/* Status codes of the cd_render_* calls. */
enum {
  CD_RENDER_OK = 0,
  CD_RENDER_EUNKNOWN = -1, /* unknown picture name, view or format */
  CD_RENDER_ESIZE = -2,    /* width or height outside 64..4096 */
  CD_RENDER_EFAIL = -3     /* GL, cairo or the PNG encoder failed (or no memory) */
};

/* Names of the pictures of one run, in order: "initial", "final",
 * "configurations", "trajectory", "z", "drives", "supports", "base",
 * "profiles". The array is static and constant. */
const char *const *cd_render_names(int *n);
/* 1 if picture `name` is a 3D scene, 0 if a chart, -1 if unknown. */
int cd_render_is_3d(const char *name);

/* Renders picture `name` of a run to PNG bytes (malloc'd, caller frees).
 * 0 ok, -1 unknown name or view, -2 bad size (limits 64..4096), -3 render
 * failure. opts may be NULL (1280x960 iso for 3D, 1200x800 for charts).
 * r may be NULL for charts. */
int cd_render_png(cd_renderer *r, const cd_model *m, const cd_result *res, const char *name,
                  const cd_render_opts *opts, unsigned char **png, size_t *len);

/* Charts also as SVG or PDF bytes (cairo); names as above except the 3D
 * ones (-1 for those). format: "svg" or "pdf". */
int cd_render_chart_vector(const cd_model *m, const cd_result *res, const char *name,
                           const char *format, const cd_render_opts *opts, unsigned char **out,
                           size_t *len);

/* Overlay of several runs (comparison charts): labels[i] names run i.
 * Chart names only (-1 for 3D ones); nruns 1..8. r may be NULL. */
int cd_render_compare_png(cd_renderer *r, const cd_model *const *models,
                          const cd_result *const *results, const char *const *labels, int nruns,
                          const char *name, const cd_render_opts *opts, unsigned char **png,
                          size_t *len);

/* ------------------------------------------------------------- modes */
/* Mode k of cd_modes mapped onto the full pose vector (cd_model_nfull
 * values): cd_modes gives shapes (nfree x nfree, column k = mode k) over
 * the free coordinates, coord[i] being the generalised coordinate of row i;
 * generalised coordinate c is full index c + nfull - ncoord (a rigid base
 * has no coordinates of its own but keeps its 6 full slots). Entries of
 * coordinates that are not free (drives, a rigid base) are 0.
 * 0 ok, -1 k or a coordinate out of range. */
int cd_render_mode_shape_full(const cd_model *m, int nfree, const double *shapes, const int *coord,
                              int k, double *shape_full);

/* Picture of mode k (0-based, titled "Mode k+1: f Hz") as PNG bytes: the
 * crane at the equilibrium qfull_eq (full pose, e.g. sample 0 of a run that
 * starts from equilibrium) ghosted, and deformed by shape_full (from
 * cd_render_mode_shape_full) scaled to a visible amplitude, solid; the
 * scale is written in the subtitle. opts as cd_render_png's (1280x960 iso).
 * 0 ok, -1 unknown view, -2 bad size, -3 failure (no renderer, non-finite
 * pose, zero shape). */
int cd_render_mode_png(cd_renderer *r, const cd_model *m, const double *qfull_eq,
                       const double *shape_full, double freq_hz, int k, const cd_render_opts *opts,
                       unsigned char **png, size_t *len);

/* ------------------------------------------------------------ videos */
/* Options of a video; zero values are the defaults. */
typedef struct {
  int width, height;         /* px, even, 64..1920 x 64..1080; 0 = 960 x 720 */
  int fps;                   /* frames per second of playback, 1..60; 0 = 25 */
  const char *view;          /* "iso" (default), "side", "front", "top" */
  int camera;                /* 1: azimuth and elevation below instead of view */
  double azimuth, elevation; /* deg: eye from +x towards +y; above the ground */
  double distance;           /* m > 0: the view shows what a 40 degree camera at
                                that distance sees; 0 = fit the motion */
  double speed;              /* playback rate (2 = twice as fast), 0.05..20; 0 = 1 */
  double exaggerate;         /* factor on the base's translation and rotation
                                (so on the support deflections), 0..1000; 0 = 1 */
  int forces;                /* support force arrows, scaled to the static load */
  int trail;                 /* paths of the tracked points up to the frame's time */
  int webm;                  /* 0: H.264 in MP4, 1: VP9 in WebM */
  /* called after each frame; a nonzero return stops the video (-4) */
  int (*progress)(void *ctx, int done, int total);
  void *ctx;
} cd_video_opts;

enum { CD_RENDER_ESTOP = -4, CD_VIDEO_MAX_W = 1920, CD_VIDEO_MAX_H = 1080 };

/* Sets one option from text, as the service's query and cranesim's flags
 * give them: fps, size (WxH), view (iso|side|front|top or AZ,EL[,DIST]),
 * azimuth, elevation, distance, speed, exaggerate, forces (0/1), trail
 * (0/1), format (mp4|webm). 0 ok; -1 unknown key; -2 bad value, with the
 * rule in err. */
int cd_video_opt(cd_video_opts *o, const char *key, const char *value, char *err, size_t errlen);
/* Frames of the video of a run (one per 1/fps of playback, both ends
 * included: the first at the first sample, the last at the last), or -1
 * when the options are out of range. */
int cd_video_frame_count(const cd_result *res, const cd_video_opts *o);
/* Frames of a mode clip: one period of the swing in 2 s of playback. */
int cd_video_mode_frame_count(const cd_video_opts *o);

/* Video of a run (malloc'd bytes): each frame is the crane at the frame's
 * time (poses interpolated between samples), with the run's name, spec
 * hash, view, exaggeration and the clock written in it; the camera is the
 * one of the run's 3D pictures at that size. 0 ok, -1 unknown view, -2 bad
 * size or option, -3 failure, -4 stopped by progress. */
int cd_render_video(cd_renderer *r, const cd_model *m, const cd_result *res, const cd_video_opts *o,
                    unsigned char **out, size_t *len);
/* Looping clip of mode k: the crane swinging through one period of the
 * mode's shape (scaled as in cd_render_mode_png) around the equilibrium,
 * drawn ghosted. Codes as cd_render_video. */
int cd_render_mode_video(cd_renderer *r, const cd_model *m, const double *qfull_eq,
                         const double *shape_full, double freq_hz, int k, const cd_video_opts *o,
                         unsigned char **out, size_t *len);

/* ------------------------------------------------------------- glTF */
/* The crane of a run as glTF 2.0 binary (.glb, malloc'd): a node per body
 * (base, each chain link by its name, "load NAME", "support NAME" from its
 * pad to the base, stretching), the ground with the pads, "point NAME" per
 * tracked point, meshes of the pictures' shapes with their colours, under
 * a root node turning {O} (z up) into glTF's y up, so that each node's
 * translation and rotation are its frame in {O}; one animation
 * "manoeuvre" with a key per output sample (translation, rotation; scale
 * of the supports). exaggerate: factor on the base's motion as for the
 * videos (0 = 1). 0 ok, -3 failure. */
int cd_render_gltf(const cd_model *m, const cd_result *res, double exaggerate, unsigned char **out,
                   size_t *len);

/* ----------------------------------------------------------- reports */
/* Natural frequencies of a run as cd_modes gave them (status CD_OK), or
 * its failure (status and message, written in the report). */
typedef struct {
  cd_status status;
  int nfree;
  const double *freq_hz; /* (nfree) Hz, ascending */
  const double *shapes;  /* (nfree x nfree), column k = mode k; NULL = no pictures */
  const int *coord;      /* (nfree) generalised coordinate of each row */
  const char *message;   /* on failure; may be NULL */
} cd_report_modes;

typedef struct {
  const char *title; /* NULL = "Dynamic analysis report" / "Study report" */
  int mode_pictures; /* lowest modes drawn: 0 = 3, < 0 = none, at most 8 */
} cd_report_opts;

/* Engineering report of one run: title block (crane, engine version and
 * build, spec SHA-256, integration settings), the model (DH table, SDE
 * table, masses and loads), drive profiles, configurations, paths and
 * z(t) of the tracked points, drive and support forces with their peaks,
 * base tilt, tipping figures and lift-off events, natural frequencies with
 * pictures of the lowest modes. Numbers are the result's doubles
 * (cd_result_json prints the same), rounded as the report states.
 * r may be NULL (the 3D pictures are then left out, with a note); modes
 * may be NULL (no frequencies section). PDF: A4 pages; HTML: one file with
 * its CSS and images inline, no scripts. Bytes malloc'd (caller frees).
 * 0 ok, -3 failure (result not of the model, no memory, cairo). */
int cd_report_pdf(cd_renderer *r, const cd_model *m, const cd_result *res,
                  const cd_report_modes *modes, const cd_report_opts *o, unsigned char **out,
                  size_t *len);
int cd_report_html(cd_renderer *r, const cd_model *m, const cd_result *res,
                   const cd_report_modes *modes, const cd_report_opts *o, unsigned char **out,
                   size_t *len);

/* Report of a study: per variant its label, changes, status, peak drive
 * forces, min/max support z forces, max base tilt, tipping flag and the
 * largest deviation from its rigid twin (the numbers cd_study_json gives),
 * each variant's spec hash, and overlaid charts of the first 8 variants
 * that ran. items (st->nvariant) and twins (st->ntwin, may be NULL) as for
 * cd_study_json. 0 ok, -3 failure. */
int cd_report_study_pdf(cd_renderer *r, const cd_study *st, const cd_study_item *items,
                        const cd_study_item *twins, const cd_report_opts *o, unsigned char **out,
                        size_t *len);
int cd_report_study_html(cd_renderer *r, const cd_study *st, const cd_study_item *items,
                         const cd_study_item *twins, const cd_report_opts *o, unsigned char **out,
                         size_t *len);

/* ------------------------------------------------------------ base64 */
/* Appends the base64 (RFC 4648, padded) of n bytes. */
void cd_base64_put(cd_buf *b, const unsigned char *in, size_t n);
/* The base64 of n bytes, malloc'd and NUL terminated; NULL out of memory. */
char *cd_base64(const unsigned char *in, size_t n, size_t *outlen);
/* The same between double quotes: a JSON string (base64 needs no escape),
 * malloc'd to its size and NUL terminated; NULL out of memory. */
char *cd_base64_json(const unsigned char *in, size_t n, size_t *outlen);

#endif
