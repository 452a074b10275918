/* cranedyn render: internal interfaces between the render files.
 *
 * scene.c      state in, list of shapes and a camera out (pure, no GL)
 * gl_osmesa.c  the only file that makes a GL context; draws a scene
 * overlay.c    text drawn with cairo over a rendered scene
 * ticks.c      round axis ticks
 * chart.c      a generic figure of panels and series, drawn with cairo
 * figures.c    the charts of a run (z, drives, ...) as figures
 * png.c        PNG writing to memory (libdeflate)
 * render.c     the public API
 * Matrices are row-major; frames are 3x4 (rotation | origin) as the engine's.
 */
#ifndef CD_RENDER_INT_H
#define CD_RENDER_INT_H

#include <cairo.h>
#include <stddef.h>

#include "cdrender.h"
#include "cdutil.h"

/* A PNG encoder's memory kept from picture to picture (one per renderer:
 * the deflate state and the filtered rows, ~4 MB a picture, cost ~8 ms of
 * page faults when made anew each time). Zero-initialised is empty. */
typedef struct {
  void *c;   /* struct libdeflate_compressor * */
  int level; /* of c */
  cd_buf raw, out;
} cd_png_enc;

/* cairo write callback of every vector output: appends to the cd_buf
 * closure, or discards with a NULL one (chart.c). */
cairo_status_t cd_cairo_write(void *closure, const unsigned char *data, unsigned int len);

/* ----------------------------------------------------------- palette */
/* Colours shared by the 3D paths and the charts (per point, per series). */
void cd_palette_series(int i, double rgb[3]);
/* Colour of chain link p (1..nlink-1) unless its spec overrides it. */
void cd_palette_link(int p, double rgb[3]);
/* Colour of a part that is not a link (CD_PART_*; pads: CD_PART_SUPPORT + 100). */
void cd_palette_part(int part, double rgb[3]);

/* ------------------------------------------------------------- scene */
typedef enum {
  CD_SH_BOX,      /* centre M origin, full extents size[0..2] along M axes */
  CD_SH_CYLINDER, /* base at M origin along M's z: radius size[0], length size[1] */
  CD_SH_SPHERE,   /* centre M origin, radius size[0] */
  CD_SH_SPRING,   /* helix from M origin along M's z: radius size[0], length
                     size[1], turns size[2]; wire radius 'width' (m) */
  CD_SH_POLYLINE, /* pts[first .. first+count-1], 'width' in px; drawn by
                     the overlay over the picture, not by GL */
  CD_SH_GROUND,   /* plane at M origin, half extents size[0..1], grid step size[2] */
  CD_SH_CONE      /* base at M origin, tip along M's z: radius size[0], length size[1] */
} cd_shape_kind_t;

/* What a shape belongs to (tests classify pixels by it). */
enum {
  CD_PART_GROUND = 0,
  CD_PART_BASE = 1,
  CD_PART_SUPPORT = 2,
  CD_PART_LOAD = 3,
  CD_PART_PATH = 4,
  CD_PART_JOINT = 5,
  CD_PART_FORCE = 6, /* support force arrows of the videos */
  CD_PART_LINK = 16  /* + link index p */
};

/* What a shape moves with (the glTF nodes): link k (0 = the base), a
 * load, a support (spring or leg from its pad to the base: stretches), or
 * nothing (ground, pads, paths). */
enum { CD_BODY_GROUND = -1, CD_BODY_LOAD = 1000, CD_BODY_SUPPORT = 2000 };

typedef struct {
  int kind;         /* cd_shape_kind_t */
  int part;         /* CD_PART_* */
  int body;         /* CD_BODY_* or the link index */
  double M[12];     /* placement (3x4, axes orthonormal) */
  double size[3];   /* m, meaning per kind */
  double width;     /* spring wire radius (m) or polyline width (px) */
  float color[4];   /* rgba, 0..1; alpha < 1 = ghost */
  int first, count; /* polyline vertices in cd_scene.pts */
} cd_shape;

typedef struct {
  double world[3]; /* anchor in {O} */
  char text[48];
  double color[3];
} cd_label;

typedef struct {
  double c[3];             /* centre of the view, {O} */
  double r[3], u[3], f[3]; /* right, up, forward (into the scene) unit vectors */
  double hw, hh;           /* m, half width and height of the orthographic view */
  double dnear, dfar;      /* m, depth range along f measured from c */
  int width, height;       /* px */
} cd_camera;

typedef struct {
  cd_shape *sh;
  int nsh, cap;
  double *pts; /* (npts x 3) m */
  int npts, cappts;
  cd_label *lab; /* (nlab) one per labelled path */
  int nlab, caplab;
  double lo[3], hi[3]; /* bounding box of the shapes (ground excluded) */
  cd_camera cam;
  char title[160], subtitle[200], corner[64];
  int legend; /* draw a legend of the labelled paths */
  int fast;   /* drawn without anti-aliasing (the frames of videos) */
  int whole;  /* resolve every pixel, not only the spans (tests compare) */
  int body;   /* body of the shapes being added (CD_BODY_*) */
  int oom;    /* an allocation failed */
} cd_scene;

/* A pose of the crane as the scene needs it. */
typedef struct {
  const cd_spec *spec;
  const double (*B)[12]; /* (nlink) frames at the pose */
  const double *points;  /* (npoint x 3) m, {O}, tracked points at the pose */
  const double *B0;      /* base frame at the initial (unloaded) pose: pads */
  float alpha;           /* 1 = solid, < 1 ghost */
} cd_pose;

void cd_scene_init(cd_scene *s);
void cd_scene_free(cd_scene *s);
void cd_scene_clear(cd_scene *s);
/* Adds base, supports, links, joints and loads of the crane at a pose. */
void cd_scene_add_crane(cd_scene *s, const cd_pose *p);
/* Adds the path of a point (n points of 3, stride in doubles) and its
 * label; colour from the series palette. */
void cd_scene_add_path(cd_scene *s, const double *xyz, int n, int stride, const char *name,
                       int index);
/* Ground plane at height z under the box lo..hi with a round grid step. */
void cd_scene_add_ground(cd_scene *s, const double lo[3], const double hi[3], double z);
/* Height of the ground under the crane (pads, or base bottom if no SDE). */
double cd_scene_ground_z(const cd_spec *spec, const double *B0);
/* 0 ok, -1 unknown view name. */
int cd_view_dirs(const char *view, double f[3], double u[3]);
/* The same for an eye at azimuth az and elevation el (degrees); -1 when
 * not finite or |el| > 90. */
int cd_view_dirs_angles(double az, double el, double f[3], double u[3]);
/* Camera of a view framing the box lo..hi on a width x height picture. */
void cd_camera_fit(cd_camera *c, const double f[3], const double u[3], const double lo[3],
                   const double hi[3], int width, int height);
/* Pixel of a point: x from the left, y from the top (continuous, the pixel
 * is floor of each); depth along f from the centre. */
void cd_camera_project(const cd_camera *c, const double p[3], double *x, double *y, double *depth);
/* Grows the box lo..hi by the extents of every shape of s. */
void cd_scene_bounds(const cd_scene *s, double lo[3], double hi[3]);
/* A growing list of points (x y z each) for framing. */
typedef struct {
  double *p;
  int n, cap, oom;
} cd_cloud;
/* Appends the corners of every shape of s (finite ones) to the cloud. */
void cd_scene_cloud(const cd_scene *s, cd_cloud *c);
void cd_cloud_add(cd_cloud *c, const double w[3]);
/* Pixel columns x0[b] .. x1[b] the solids of s may cover in each band b of
 * bh rows counted from the bottom of the picture (nb bands; an empty band
 * has x0 >= x1): conservative, 2 px of margin. The GL draw resolves only
 * these. */
void cd_scene_spans(const cd_scene *s, int bh, int nb, int *x0, int *x1);
/* Camera of a view framing the points of a cloud. */
void cd_camera_fit_cloud(cd_camera *c, const double f[3], const double u[3], const double *pts,
                         int n, int width, int height);

/* A run as the 3D pictures need it; frames() is cd_model_frames in the
 * library and a hand-made kinematics in the tests. */
typedef struct {
  const cd_spec *spec;
  const cd_result *res;
  void (*frames)(const void *ctx, const double *qfull, double (*B)[12]);
  const void *ctx;
  /* optional: point k at a full pose (cd_model_point), needed for poses
   * between samples and for exaggeration */
  void (*point)(const void *ctx, const double *qfull, int k, double r[3]);
  double exaggerate; /* factor on the base's displacement; 0 or 1 = none */
} cd_run_view;
/* Full pose q with the base's displacement from spec->base_q0 scaled by k. */
void cd_run_exaggerate(const cd_spec *sp, double k, const double *q, int nfull, double *qe);
/* Pose of the crane at full pose q (exaggerated as v says): frames into B;
 * points from sample_pts, or computed into pts (with v->point) when
 * exaggerated or sample_pts is NULL. 1 if all finite. */
int cd_run_pose(const cd_run_view *v, const double *q, const double *sample_pts, double (*B)[12],
                double *pts, const double *B0, float alpha, cd_pose *p);
/* Frames at the base's initial (unloaded) pose (the pads' place). */
void cd_run_base0(const cd_run_view *v, double (*B0)[12]);
/* Camera framing the whole motion of a run (exaggerated as v says) on a
 * w x h picture seen along f with up u, and its ground shape; s is
 * scratch (left empty). 0 ok, -1 bad result, -3 nothing finite or no
 * memory. Every 3D picture of a run (and every video frame) shares it. */
int cd_scene_run_camera(cd_scene *s, const cd_run_view *v, int w, int h, const double f[3],
                        const double u[3], cd_camera *cam, cd_shape *ground);
/* Appends a copy of shape h. */
void cd_scene_push_copy(cd_scene *s, const cd_shape *h);
/* Solid cylinder from a to b of radius r; cone from its base at a to its
 * tip at b, base radius r. */
void cd_scene_add_cylinder(cd_scene *s, int part, const double rgb[3], const double a[3],
                           const double b[3], double r);
void cd_scene_add_cone(cd_scene *s, int part, const double rgb[3], const double a[3],
                       const double b[3], double r);

/* ---------------------------------------------------------- video frames */
/* How a video sees a run (scene_anim.c). */
typedef struct {
  int width, height;
  double f[3], u[3];     /* view direction and up */
  const char *view_name; /* written in the frame */
  double distance;       /* m of a 40 degree camera: the view's height; 0 = fit */
  double speed;          /* playback rate (written in the frame when not 1) */
  int forces, trail;
} cd_anim_view;

typedef struct {
  cd_run_view v; /* with point and exaggerate */
  cd_anim_view o;
  cd_camera cam;
  cd_shape ground;
  double (*B0)[12];   /* (nlink) frames at the base's initial pose */
  double (*B)[12];    /* (nlink) scratch: the frames of a frame's pose */
  double *pts;        /* (npoint x 3) scratch: its points */
  double *q;          /* (nfull) scratch: its interpolated pose */
  double *F;          /* (nsde x 3) scratch: its support forces */
  double *trail;      /* (n x npoint x 3) exaggerated points of the samples */
  double static_load; /* N, mean support force at the first sample */
  double arrow_scale; /* m per N; 0 = no arrows */
  double t0, t1;
  int hint; /* sample of the last frame */
} cd_anim;

/* Camera, paths and arrow scale of a video of v (v->point required);
 * scratch is any scene (left empty). 0 ok, -1 bad input, -3 no memory or
 * nothing finite. cd_anim_free releases it (also after a failure). */
int cd_anim_init(cd_anim *a, cd_scene *scratch, const cd_run_view *v, const cd_anim_view *o);
void cd_anim_free(cd_anim *a);
/* Scene of the frame at time t (frames in increasing t are cheapest):
 * the crane, paths up to t, arrows, ground, texts (name, spec hash, view,
 * exaggeration, arrow scale, clock). 0 ok, -3 non-finite pose or no memory. */
int cd_anim_frame(cd_anim *a, cd_scene *s, double t);
/* Scene of 3D picture `name` ("initial", "final", "configurations",
 * "trajectory") on a w x h picture seen from `view`. The camera frames the
 * whole motion, so every picture of a run shares it. 0 ok, -1 unknown
 * name or view, -3 no memory. */
int cd_scene_build_run(cd_scene *s, const cd_run_view *v, const char *name, int w, int h,
                       const char *view);
/* A model as the mode picture needs it (cd_model_* in the library). */
typedef struct {
  const cd_spec *spec;
  int nfull;
  void (*frames)(const void *ctx, const double *qfull, double (*B)[12]);
  void (*point)(const void *ctx, const double *qfull, int k, double r[3]);
  const char *(*coord_name)(const void *ctx, int full_index);
  const void *ctx;
} cd_mode_view;
/* Scene of mode k (0-based; titled k + 1): the crane at the full pose qeq
 * ghosted, and at qeq + scale * shape solid, scale chosen so that the
 * largest displacement is ~12% of the crane's size (no angle beyond
 * 0.5 rad); the scale goes to *scale_out (may be NULL). 0 ok, -1 unknown
 * view, -3 non-finite input, zero shape or no memory. */
int cd_scene_build_mode(cd_scene *s, const cd_mode_view *v, const double *qeq, const double *shape,
                        double freq_hz, int k, int w, int h, const char *view, double *scale_out);
/* The same seen along f with up u (view_name written in the subtitle),
 * the shape at `phase` of its scaled amplitude (1 = the picture); clip:
 * the camera frames both ends of the swing (-1 and +1), so that every
 * frame of a clip shares it. */
int cd_scene_build_mode_phase(cd_scene *s, const cd_mode_view *v, const double *qeq,
                              const double *shape, double freq_hz, int k, int w, int h,
                              const double f[3], const double u[3], const char *view_name,
                              double phase, int clip, double *scale_out);
/* Widens the camera's depth range to hold the box lo..hi. */
void cd_camera_cover_depth(cd_camera *c, const double lo[3], const double hi[3]);

/* ------------------------------------------------------------- meshes */
typedef struct {
  float *v; /* interleaved normal xyz, position xyz (malloc'd) */
  int n;    /* vertices (triangles * 3) */
} cd_mesh;
/* Unit shapes (mesh.c): cube [-0.5, 0.5]^3; cylinder of radius 1, z 0..1,
 * capped; cone of base radius 1 at z = 0 (capped), tip at z = 1; sphere
 * of radius 1. 0 ok, -1 no memory. */
int cd_mesh_cube(cd_mesh *m);
int cd_mesh_cylinder(cd_mesh *m);
int cd_mesh_cone(cd_mesh *m);
int cd_mesh_sphere(cd_mesh *m);
/* Floats of a spring's helix tube, and the tube (radius R, length L along
 * z, turns, wire radius) written into p; returns its vertex count. */
size_t cd_mesh_spring_floats(double turns);
int cd_mesh_spring(float *p, double R, double L, double turns, double wire);

/* ---------------------------------------------------------------- GL */
typedef struct cd_gl cd_gl;
cd_gl *cd_gl_new(void);
void cd_gl_free(cd_gl *g);
/* Draws s with its camera into an RGBA buffer (row 0 = top, owned by g,
 * valid until the next call). 0 ok, -1 failure. */
int cd_gl_draw(cd_gl *g, const cd_scene *s, const unsigned char **rgba);
/* Frees the colour buffer if a picture larger than two tiles made it grow. */
void cd_gl_trim(cd_gl *g);

/* ------------------------------------------------------------ overlay */
/* A cairo RGB24 picture of w x h: reuse (a cairo_surface_t or NULL) when
 * it has that size, else a new one (reuse destroyed). NULL on failure. */
void *cd_rgb24_pic(void *reuse, int w, int h);
/* Copies an RGBA picture into a cairo RGB24 picture (returned as a
 * cairo_surface_t *; `reuse` is an earlier one to fill again if its size
 * fits, or NULL) and writes the scene's title, time, labels and legend on
 * it. NULL on failure (reuse is then destroyed). */
void *cd_overlay_scene(const cd_scene *s, const unsigned char *rgba, void *reuse);
/* Pays the font set-up once (called by cd_render_new). */
void cd_text_warm_up(void);

/* -------------------------------------------------------------- ticks */
typedef struct {
  double lo, hi, step; /* axis limits and tick step */
  double first;        /* first tick; tick i is first + i * step */
  int n;               /* number of ticks */
  int decimals;        /* digits after the point in labels */
} cd_ticks;
/* Round ticks covering [min, max] (the limits are the outer ticks), about
 * `target` of them. */
void cd_ticks_make(double min, double max, int target, cd_ticks *t);
/* Round ticks inside the exact limits [min, max] (time axes end at t_end). */
void cd_ticks_tight(double min, double max, int target, cd_ticks *t);
/* Label of tick value v ("-0" printed as "0"). */
void cd_ticks_label(const cd_ticks *t, double v, char *buf, size_t n);

/* -------------------------------------------------------------- chart */
enum { CD_CHART_MAX_PANELS = 9 };

typedef struct {
  const double *x, *y; /* x[i * xstride], y[i * ystride] */
  int n, xstride, ystride;
  double scale; /* y is drawn as y * scale (unit change) */
  double color[3];
  int dash;       /* 0 solid, 1 dashed, 2 dotted, 3 dash-dot */
  char label[64]; /* legend text; "" = no entry */
} cd_series;

typedef struct {
  char title[96], xlabel[64], ylabel[64];
  int zero_line;     /* emphasise y = 0 */
  int first, count;  /* its series in cd_figure.s */
  double xmin, xmax; /* x range when there are no series (xmax > xmin) */
  char message[96];  /* written in the middle of an empty panel */
} cd_panel;

typedef struct {
  char title[160];
  char note[160]; /* small text under the title (run, spec hash) */
  int rows, cols, npanel;
  cd_panel p[CD_CHART_MAX_PANELS];
  cd_series *s; /* (ns) malloc'd by cd_figure_build, cd_figure_free */
  int ns, caps;
  int oom;          /* a series did not fit in memory */
  char runs[8][64]; /* compare: run labels, line style = run index */
  int nruns;
} cd_figure;

/* Where panel k's plot area lies and how it maps data to pixels, for the
 * tests: px = x0 + (x - xt.lo) / (xt.hi - xt.lo) * w, likewise y (flipped). */
typedef struct {
  double x0, y0, w, h; /* px, top-left and size of the plot area */
  cd_ticks xt, yt;
} cd_panel_map;

/* Lays out and draws f on a cairo context (cairo_t *) of width x height.
 * maps (may be NULL) receives each panel's mapping. 0 ok. */
int cd_chart_draw(void *cr, const cd_figure *f, int width, int height, cd_panel_map *maps);
/* Figure to PNG bytes with encoder enc (may be NULL; 0 ok, -3 failure).
 * reuse (may be NULL) holds a cairo_surface_t kept from the last chart, or
 * NULL: drawn on again when it has the size (every chart paints its whole
 * background first, so the pixels are those of a fresh picture; a fresh
 * 3.8 MB picture costs its page faults each time), and given the one drawn
 * on unless that is large. */
int cd_chart_png(const cd_figure *f, int width, int height, cd_png_enc *enc, void **reuse,
                 unsigned char **png, size_t *len, cd_panel_map *maps);
/* Figure to SVG or PDF bytes. */
int cd_chart_vector(const cd_figure *f, int width, int height, int pdf, unsigned char **out,
                    size_t *len);

/* ------------------------------------------------------------ figures */
/* Builds chart `name` of nruns runs into f; scratch holds the derived
 * series (caller frees *scratch). 0 ok, -1 unknown name. */
int cd_figure_build(cd_figure *f, const char *name, const cd_spec *const *specs,
                    const cd_result *const *res, const char *const *labels, int nruns,
                    double **scratch);
/* Frees what cd_figure_build allocated in f (its series). */
void cd_figure_free(cd_figure *f);

/* -------------------------------------------------------------- font */
/* Sets the project's font, DejaVu Sans (bold: DejaVu Sans Bold) loaded
 * from its file, on a cairo_t (font.c); never fontconfig's choice. */
void cd_font(void *cairo, int bold);
/* 1 if both font files were found. */
int cd_font_loaded(void);

/* ----------------------------------------------------------- renderer */
struct cd_renderer {
  cd_gl *gl;
  cd_scene scene; /* storage reused from picture to picture */
  void *pic;      /* cairo_surface_t: the last 3D picture with its texts, reused */
  void *chart;    /* cairo_surface_t: the last chart picture, reused */
  cd_png_enc png; /* the PNG encoder's memory */
};

/* Views of a model and run for the scene builders (render.c). */
void cd_render_run_view(const cd_model *m, const cd_result *res, cd_run_view *v);
void cd_render_mode_view(const cd_model *m, cd_mode_view *v);
/* 1 if res is a result of m with the sizes the pictures index by. */
int cd_render_result_ok(const cd_model *m, const cd_result *res);
/* Draws a scene with r's GL context and writes its texts into r->pic
 * (the cairo RGB24 picture, reused). 0 ok. */
int cd_render_scene_pic(cd_renderer *r, const cd_scene *s);

/* -------------------------------------------------------------- video */
/* An encoder writing a container to a private temporary file (video.c,
 * the only file using libav). */
typedef struct cd_video cd_video;
/* H.264 in MP4 (+faststart) or, webm = 1, VP9 in WebM; w and h even;
 * threads of the encoder. NULL on failure. */
cd_video *cd_video_open(int webm, int w, int h, int fps, int threads);
/* Encodes one frame of cairo RGB24 bytes (B, G, R, X) with its stride. 0 ok. */
int cd_video_frame(cd_video *v, const unsigned char *bgrx, int stride);
/* Flushes the encoder, writes the index and returns the file's bytes
 * (malloc'd); frees v. 0 ok. */
int cd_video_finish(cd_video *v, unsigned char **out, size_t *len);
/* Frees v without output. */
void cd_video_abort(cd_video *v);
/* libx264 preset (measured in render/README.md, `render_bench --video`). */
#define CD_VIDEO_X264_PRESET "veryfast"

/* ---------------------------------------------------------------- png */
void cd_png_enc_free(cd_png_enc *e);
/* Encodes a cairo RGB24 picture (B,G,R,X bytes, stride) as RGB PNG with a
 * libdeflate level (1..12) and one PNG filter type for all rows (0 none,
 * 1 sub, 2 up); e may be NULL (a one-off encoder). */
int cd_png_encode_bgrx(cd_png_enc *e, const unsigned char *data, int width, int height, int stride,
                       int level, int filter, unsigned char **png, size_t *len);
/* Level and filter of all pictures, chosen by measurement
 * (render/README.md, `render_bench --png`). */
enum { CD_PNG_LEVEL = 2, CD_PNG_FILTER = 0 };

#endif
