/* Videos of a run and looping clips of its modes: options, frame times,
 * and the loop that draws each frame with the renderer's GL context,
 * writes its texts and hands it to the encoder (video.c). */
#include <cairo.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cdrender.h"
#include "render_int.h"

/* Threads of the encoder: the machine's two cores (measured in
 * render/README.md). */
enum { ENC_THREADS = 2, MODE_CLIP_SECONDS = 2, MAX_FRAMES = 20000 };

/* Parses a finite number filling the whole text. */
static int number(const char *v, double *x) {
  char *end;
  if (!v || !*v) return -1;
  *x = strtod(v, &end);
  return *end || !isfinite(*x) ? -1 : 0;
}

/* Writes a rule into err; returns -2. */
static int bad(char *err, size_t n, const char *rule) {
  if (err && n) snprintf(err, n, "%s", rule);
  return -2;
}

/* One option from text; see cdrender.h. */
int cd_video_opt(cd_video_opts *o, const char *key, const char *value, char *err, size_t errlen) {
  double x;
  if (!strcmp(key, "fps")) {
    if (number(value, &x) || x != floor(x) || x < 1 || x > 60)
      return bad(err, errlen, "fps must be a whole number from 1 to 60");
    o->fps = (int)x;
  } else if (!strcmp(key, "size")) {
    int w = 0, h = 0;
    char tail = 0;
    if (!value || sscanf(value, "%dx%d%c", &w, &h, &tail) != 2 || w < 64 || h < 64 ||
        w > CD_VIDEO_MAX_W || h > CD_VIDEO_MAX_H || w % 2 || h % 2)
      return bad(err, errlen, "size must be WxH, even numbers, 64..1920 x 64..1080");
    o->width = w, o->height = h;
  } else if (!strcmp(key, "view")) {
    double az, el, dist = 0;
    char tail = 0;
    double f[3], u[3];
    int n = value ? sscanf(value, "%lf,%lf,%lf%c", &az, &el, &dist, &tail) : 0;
    if (value && cd_view_dirs(value, f, u) == 0) {
      o->view = value;
      o->camera = 0;
    } else if ((n == 2 || n == 3) && cd_view_dirs_angles(az, el, f, u) == 0 && dist >= 0) {
      o->camera = 1, o->azimuth = az, o->elevation = el, o->distance = dist;
    } else {
      return bad(err, errlen,
                 "view must be iso, side, front, top or AZIMUTH,ELEVATION[,DISTANCE] (degrees, "
                 "elevation -90..90, metres)");
    }
  } else if (!strcmp(key, "azimuth") || !strcmp(key, "elevation")) {
    int az = key[0] == 'a';
    if (number(value, &x) || (!az && fabs(x) > 90))
      return bad(err, errlen,
                 az ? "azimuth must be a number (degrees)"
                    : "elevation must be a number from -90 to 90 (degrees)");
    if (!o->camera) { /* start from the named view's angles? from iso's */
      o->camera = 1;
      o->azimuth = -55, o->elevation = 28;
    }
    if (az)
      o->azimuth = x;
    else
      o->elevation = x;
  } else if (!strcmp(key, "distance")) {
    if (number(value, &x) || x < 0 || x > 1e4)
      return bad(err, errlen, "distance must be a number of metres from 0 (fit) to 10000");
    o->distance = x;
  } else if (!strcmp(key, "speed")) {
    if (number(value, &x) || x < 0.05 || x > 20)
      return bad(err, errlen, "speed must be a number from 0.05 to 20");
    o->speed = x;
  } else if (!strcmp(key, "exaggerate")) {
    if (number(value, &x) || x < 0 || x > 1000)
      return bad(err, errlen, "exaggerate must be a number from 0 to 1000");
    o->exaggerate = x == 0 ? 1e-300 : x; /* 0 means none: a rigid-looking base */
  } else if (!strcmp(key, "forces") || !strcmp(key, "trail")) {
    int on = value && (!strcmp(value, "1") || !strcmp(value, "true"));
    if (!value || (!on && strcmp(value, "0") != 0 && strcmp(value, "false") != 0))
      return bad(err, errlen, key[0] == 'f' ? "forces must be 0 or 1" : "trail must be 0 or 1");
    if (key[0] == 'f')
      o->forces = on;
    else
      o->trail = on;
  } else if (!strcmp(key, "format")) {
    if (!value || (strcmp(value, "mp4") != 0 && strcmp(value, "webm") != 0))
      return bad(err, errlen, "format must be mp4 or webm");
    o->webm = value[0] == 'w';
  } else {
    if (err && errlen) snprintf(err, errlen, "unknown option");
    return -1;
  }
  return 0;
}

/* Options with the defaults filled in; -2 when out of range. */
static int resolve(const cd_video_opts *in, cd_video_opts *o) {
  static const cd_video_opts none = {0};
  *o = in ? *in : none;
  if (!o->width) o->width = 960;
  if (!o->height) o->height = 720;
  if (!o->fps) o->fps = 25;
  if (o->speed == 0) o->speed = 1;
  if (o->exaggerate == 0) o->exaggerate = 1;
  if (o->width < CD_RENDER_MIN_SIZE || o->height < CD_RENDER_MIN_SIZE ||
      o->width > CD_VIDEO_MAX_W || o->height > CD_VIDEO_MAX_H || o->width % 2 || o->height % 2 ||
      o->fps < 1 || o->fps > 60 || !(o->speed >= 0.05 && o->speed <= 20) ||
      !(o->exaggerate > 0 && o->exaggerate <= 1000) || !(o->distance >= 0))
    return CD_RENDER_ESIZE;
  return 0;
}

/* Frames of a run's video; see cdrender.h. */
int cd_video_frame_count(const cd_result *res, const cd_video_opts *in) {
  cd_video_opts o;
  if (resolve(in, &o) || !res || res->n < 1) return -1;
  double T = res->t[res->n - 1] - res->t[0], n = ceil(T * o.fps / o.speed - 1e-9) + 1;
  return n > MAX_FRAMES ? -1 : (int)n;
}

/* Frames of a mode clip. */
int cd_video_mode_frame_count(const cd_video_opts *in) {
  cd_video_opts o;
  return resolve(in, &o) ? -1 : MODE_CLIP_SECONDS * o.fps;
}

/* View direction, up vector and the name written in the frames. */
static int view_of(const cd_video_opts *o, double f[3], double u[3], char *name, size_t n) {
  if (o->camera) {
    snprintf(name, n, "az %g el %g", o->azimuth, o->elevation);
    return cd_view_dirs_angles(o->azimuth, o->elevation, f, u);
  }
  snprintf(name, n, "%s", o->view ? o->view : "iso");
  return cd_view_dirs(o->view, f, u);
}

/* Encodes the current picture of r. */
static int encode_pic(cd_renderer *r, cd_video *enc) {
  cairo_surface_t *pic = r->pic;
  cairo_surface_flush(pic);
  return cd_video_frame(enc, cairo_image_surface_get_data(pic),
                        cairo_image_surface_get_stride(pic));
}

/* Finishes or aborts the encoder after a loop that ended with rc. */
static int finish(cd_video *enc, int rc, unsigned char **out, size_t *len) {
  if (rc) {
    cd_video_abort(enc);
    return rc;
  }
  return cd_video_finish(enc, out, len) ? CD_RENDER_EFAIL : 0;
}

/* Video of a run; see cdrender.h. */
int cd_render_video(cd_renderer *r, const cd_model *m, const cd_result *res,
                    const cd_video_opts *in, unsigned char **out, size_t *len) {
  cd_video_opts o;
  double f[3], u[3];
  char vname[48];
  *out = NULL;
  *len = 0;
  if (resolve(in, &o)) return CD_RENDER_ESIZE;
  if (view_of(&o, f, u, vname, sizeof vname)) return CD_RENDER_EUNKNOWN;
  if (!r || !cd_render_result_ok(m, res)) return CD_RENDER_EFAIL;
  const int nf = cd_video_frame_count(res, &o);
  if (nf < 1) return CD_RENDER_ESIZE;
  cd_run_view v;
  cd_render_run_view(m, res, &v);
  v.exaggerate = o.exaggerate;
  cd_anim_view av = {
      o.width,  o.height, {f[0], f[1], f[2]}, {u[0], u[1], u[2]}, vname, o.distance, o.speed,
      o.forces, o.trail};
  cd_anim a;
  int rc = cd_anim_init(&a, &r->scene, &v, &av);
  if (rc) {
    cd_anim_free(&a);
    return rc == -1 ? CD_RENDER_EFAIL : rc;
  }
  cd_video *enc = cd_video_open(o.webm, o.width, o.height, o.fps, ENC_THREADS);
  if (!enc) {
    cd_anim_free(&a);
    return CD_RENDER_EFAIL;
  }
  for (int j = 0; j < nf && !rc; j++) {
    double t = fmin(a.t0 + j * o.speed / o.fps, a.t1);
    if (j == nf - 1) t = a.t1;
    if (cd_anim_frame(&a, &r->scene, t) || cd_render_scene_pic(r, &r->scene) || encode_pic(r, enc))
      rc = CD_RENDER_EFAIL;
    else if (o.progress && o.progress(o.ctx, j + 1, nf))
      rc = CD_RENDER_ESTOP;
  }
  cd_anim_free(&a);
  return finish(enc, rc, out, len);
}

/* Looping clip of mode k; see cdrender.h. */
int cd_render_mode_video(cd_renderer *r, const cd_model *m, const double *qfull_eq,
                         const double *shape_full, double freq_hz, int k, const cd_video_opts *in,
                         unsigned char **out, size_t *len) {
  cd_video_opts o;
  double f[3], u[3];
  char vname[48];
  *out = NULL;
  *len = 0;
  if (resolve(in, &o)) return CD_RENDER_ESIZE;
  if (view_of(&o, f, u, vname, sizeof vname)) return CD_RENDER_EUNKNOWN;
  if (!r || !m || !qfull_eq || !shape_full) return CD_RENDER_EFAIL;
  cd_mode_view v;
  cd_render_mode_view(m, &v);
  const int nf = cd_video_mode_frame_count(&o);
  cd_video *enc = cd_video_open(o.webm, o.width, o.height, o.fps, ENC_THREADS);
  if (!enc) return CD_RENDER_EFAIL;
  int rc = 0;
  for (int j = 0; j < nf && !rc; j++) { /* one period; the last frame leads into the first */
    double phase = sin(2 * M_PI * j / nf);
    rc = cd_scene_build_mode_phase(&r->scene, &v, qfull_eq, shape_full, freq_hz, k, o.width,
                                   o.height, f, u, vname, phase, 1, NULL);
    r->scene.fast = 1;
    if (rc || cd_render_scene_pic(r, &r->scene) || encode_pic(r, enc))
      rc = CD_RENDER_EFAIL;
    else if (o.progress && o.progress(o.ctx, j + 1, nf))
      rc = CD_RENDER_ESTOP;
  }
  return finish(enc, rc, out, len);
}
