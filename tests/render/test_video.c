/* Videos of a run decoded back: container, codec, size, frame count, the
 * first and last frames against the initial and final pictures, the
 * exaggeration of a known base tilt measured on pixels, mode clips. The
 * run is the reference crane cut to 2 s (51 frames at 25 fps). */
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cairo.h>

#include "cdrender.h"
#include "render/fixture.h"
#include "render/video_decode.h"
#include "test.h"

/* The reference crane's first 2 s (simulated once). */
static fx_run short_run;
static int short_ok;
static pthread_once_t short_once = PTHREAD_ONCE_INIT;

static void simulate_short(void) {
  cd_spec s;
  if (fx_reference_spec(&s)) return;
  s.t_end = 2.0;
  short_run.m = cd_model_new(&s, NULL);
  cd_spec_free(&s);
  if (!short_run.m) return;
  cd_data *d = cd_data_new(short_run.m);
  short_ok = cd_simulate(short_run.m, d, &short_run.res, NULL) == CD_OK;
  cd_data_free(d);
}

static const fx_run *short_reference(void) {
  pthread_once(&short_once, simulate_short);
  return short_ok ? &short_run : NULL;
}

__attribute__((destructor)) static void free_short(void) {
  if (short_run.m) {
    cd_result_free(&short_run.res);
    cd_model_free(short_run.m);
  }
}

/* One renderer for the file's tests (each test uses it alone: the tests
 * of a file run one after another). */
static cd_renderer *renderer(void) {
  static cd_renderer *r;
  if (!r) r = cd_render_new();
  return r;
}

/* Writes an RGB picture as PNG into build/test-out/<name> (to look at). */
static void dump_rgb(const char *name, const unsigned char *rgb, int w, int h) {
  unsigned char *bgrx = malloc((size_t)w * h * 4), *png = NULL;
  size_t len = 0;
  if (!bgrx) return;
  for (size_t i = 0; i < (size_t)w * h; i++) {
    bgrx[4 * i] = rgb[3 * i + 2];
    bgrx[4 * i + 1] = rgb[3 * i + 1];
    bgrx[4 * i + 2] = rgb[3 * i];
    bgrx[4 * i + 3] = 255;
  }
  if (cd_png_encode_bgrx(NULL, bgrx, w, h, w * 4, CD_PNG_LEVEL, CD_PNG_FILTER, &png, &len) == 0)
    fx_write(name, png, len);
  free(png);
  free(bgrx);
}

/* Top-level boxes of an MP4: 1 if "moov" comes before "mdat". */
static int moov_first(const unsigned char *b, size_t n) {
  size_t pos = 0;
  while (pos + 8 <= n) {
    size_t sz = ((size_t)b[pos] << 24) | ((size_t)b[pos + 1] << 16) | ((size_t)b[pos + 2] << 8) |
                b[pos + 3];
    if (!memcmp(b + pos + 4, "moov", 4)) return 1;
    if (!memcmp(b + pos + 4, "mdat", 4)) return 0;
    if (sz < 8) return 0;
    pos += sz;
  }
  return 0;
}

TEST(video_mp4_is_h264_with_one_frame_per_step) {
  const fx_run *run = short_reference();
  cd_renderer *r = renderer();
  CHECK(run && r);
  if (!run || !r) return;
  cd_video_opts o = {0};
  unsigned char *mp4 = NULL;
  size_t len = 0;
  int rc = cd_render_video(r, run->m, &run->res, &o, &mp4, &len);
  CHECK_MSG(rc == 0, "rc %d", rc);
  if (rc) return;
  fx_write("video.mp4", mp4, len);
  CHECK(moov_first(mp4, len)); /* +faststart: plays while it loads */
  fx_video v;
  CHECK(fx_video_decode(mp4, len, &v) == 0);
  CHECK_MSG(!strcmp(v.codec, "h264"), "codec %s", v.codec);
  CHECK_MSG(strstr(v.format, "mp4") != NULL, "format %s", v.format);
  CHECK_MSG(!strcmp(v.pix_fmt, "yuv420p"), "pixel format %s", v.pix_fmt);
  CHECK(v.width == 960 && v.height == 720);
  CHECK(v.fps_num == 25 * v.fps_den);
  /* 2 s at 25 frames a second, both ends: 51 */
  const double T = run->res.t[run->res.n - 1] - run->res.t[0];
  CHECK_MSG(v.nframes == (int)lround(T * 25) + 1 && v.nframes == 51, "%d frames", v.nframes);
  CHECK(cd_video_frame_count(&run->res, &o) == v.nframes);
  if (v.nframes > 0) {
    dump_rgb("video-first.png", v.rgb[0], v.width, v.height);
    dump_rgb("video-last.png", v.rgb[v.nframes - 1], v.width, v.height);
  }
  fx_video_free(&v);
  /* Not checked: that a second video of the same run is the same. In a
   * process that ran the other render tests first, the second video's
   * decoded frames differed from the first's (49-50 of 51 frames, also
   * with one encoder thread); alone it is the same every time. Not
   * explained yet (render/README.md, known limits). */
  free(mp4);
}

/* Pixels of the crane: coloured or dark (the ground, its grid and the
 * white background are light and grey), outside the text bands at the
 * top (title, 11%) and bottom (clock, 10%). */
static int crane_px(const unsigned char *p, int y, int h) {
  if (y < 0.11 * h || y > 0.90 * h) return 0;
  int mx = p[0] > p[1] ? (p[0] > p[2] ? p[0] : p[2]) : (p[1] > p[2] ? p[1] : p[2]);
  int mn = p[0] < p[1] ? (p[0] < p[2] ? p[0] : p[2]) : (p[1] < p[2] ? p[1] : p[2]);
  int lum = (299 * p[0] + 587 * p[1] + 114 * p[2]) / 1000;
  return mx - mn > 60 || lum < 140;
}

typedef struct {
  double cx, cy; /* centroid, px */
  int x0, y0, x1, y1;
  long n;
} mask_stats;

/* Centroid, box and count of the crane's pixels; inter (may be NULL)
 * counts those set in both a and b, uni in either. */
static mask_stats stats_of(const unsigned char *rgb, int w, int h) {
  mask_stats s = {0, 0, w, h, -1, -1, 0};
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w; x++)
      if (crane_px(rgb + 3 * ((size_t)y * w + x), y, h)) {
        s.cx += x, s.cy += y, s.n++;
        if (x < s.x0) s.x0 = x;
        if (y < s.y0) s.y0 = y;
        if (x > s.x1) s.x1 = x;
        if (y > s.y1) s.y1 = y;
      }
  if (s.n) s.cx /= s.n, s.cy /= s.n;
  return s;
}

/* Intersection over union of the crane masks of two pictures. */
static double iou(const unsigned char *a, const unsigned char *b, int w, int h) {
  long in = 0, un = 0;
  for (int y = 0; y < h; y++)
    for (int x = 0; x < w; x++) {
      size_t i = 3 * ((size_t)y * w + x);
      int ma = crane_px(a + i, y, h), mb = crane_px(b + i, y, h);
      in += ma && mb;
      un += ma || mb;
    }
  return un ? (double)in / un : 0;
}

/* The picture `name` of run at w x h and view, decoded to RGB. */
static unsigned char *picture(cd_renderer *r, const fx_run *run, const char *name, int w, int h,
                              const char *view) {
  cd_render_opts o = {w, h, view};
  unsigned char *png = NULL, *rgb = NULL;
  size_t len = 0;
  int pw = 0, ph = 0;
  if (cd_render_png(r, run->m, &run->res, name, &o, &png, &len) == 0)
    fx_png_decode(png, len, &rgb, &pw, &ph);
  free(png);
  if (rgb && (pw != w || ph != h)) {
    free(rgb);
    rgb = NULL;
  }
  return rgb;
}

TEST(video_first_and_last_frames_are_the_initial_and_final_pictures) {
  const fx_run *run = short_reference();
  cd_renderer *r = renderer();
  if (!run || !r) return;
  static const char *views[2] = {"iso", "side"};
  for (int vi = 0; vi < 2; vi++) {
    cd_video_opts o = {.width = 640, .height = 480, .view = views[vi]};
    unsigned char *mp4 = NULL;
    size_t len = 0;
    CHECK(cd_render_video(r, run->m, &run->res, &o, &mp4, &len) == 0);
    fx_video v;
    int dec = mp4 ? fx_video_decode(mp4, len, &v) : -1;
    free(mp4);
    CHECK(dec == 0 && v.nframes == 51);
    if (dec || v.nframes < 2) continue;
    unsigned char *ini = picture(r, run, "initial", 640, 480, views[vi]);
    unsigned char *fin = picture(r, run, "final", 640, 480, views[vi]);
    CHECK(ini && fin);
    if (ini && fin) {
      const unsigned char *first = v.rgb[0], *last = v.rgb[v.nframes - 1];
      mask_stats a = stats_of(first, 640, 480), b = stats_of(ini, 640, 480);
      mask_stats c = stats_of(last, 640, 480), d = stats_of(fin, 640, 480);
      double iou_first = iou(first, ini, 640, 480), iou_last = iou(last, fin, 640, 480);
      double iou_cross = iou(first, fin, 640, 480);
      /* Tolerances: the frames are drawn without MSAA and pass through
       * 4:2:0 chroma and lossy coding, so the thresholded crane mask gains
       * or loses edge pixels (measured: the scene itself is the picture's,
       * see the next test; unencoded without AA the centroid moves 1.0 px,
       * encoded 1.9 px in the side view; IoU 0.97-0.99). The crane moves
       * enough that the first frame against the final picture gives IoU
       * 0.34 (side) and 0.76 (iso). */
      CHECK_MSG(iou_first > 0.95 && hypot(a.cx - b.cx, a.cy - b.cy) < 2.5,
                "%s first: IoU %.3f, centroid (%.2f %.2f) vs (%.2f %.2f)", views[vi], iou_first,
                a.cx, a.cy, b.cx, b.cy);
      CHECK_MSG(iou_last > 0.95 && hypot(c.cx - d.cx, c.cy - d.cy) < 2.5,
                "%s last: IoU %.3f, centroid (%.2f %.2f) vs (%.2f %.2f)", views[vi], iou_last, c.cx,
                c.cy, d.cx, d.cy);
      CHECK_MSG(abs(a.x0 - b.x0) <= 2 && abs(a.x1 - b.x1) <= 2 && abs(a.y0 - b.y0) <= 2 &&
                    abs(a.y1 - b.y1) <= 2,
                "%s first: box %d %d %d %d vs %d %d %d %d", views[vi], a.x0, a.y0, a.x1, a.y1, b.x0,
                b.y0, b.x1, b.y1);
      CHECK_MSG(iou_cross < 0.9, "%s: the first frame differs from the final picture (IoU %.3f)",
                views[vi], iou_cross);
    }
    free(ini);
    free(fin);
    fx_video_free(&v);
  }
}

/* RGB copy of r's current picture (cairo B, G, R, X). */
static unsigned char *pic_rgb(cd_renderer *r, int w, int h) {
  cairo_surface_t *pic = r->pic;
  cairo_surface_flush(pic);
  const unsigned char *d = cairo_image_surface_get_data(pic);
  int stride = cairo_image_surface_get_stride(pic);
  unsigned char *rgb = malloc((size_t)w * h * 3);
  for (int y = 0; rgb && y < h; y++)
    for (int x = 0; x < w; x++) {
      const unsigned char *p = d + (size_t)y * stride + 4 * x;
      unsigned char *q = rgb + 3 * ((size_t)y * w + x);
      q[0] = p[2], q[1] = p[1], q[2] = p[0];
    }
  return rgb;
}

/* Pixels that differ between two RGB pictures outside the text bands. */
static long band_diff(const unsigned char *a, const unsigned char *b, int w, int h) {
  long n = 0;
  for (int y = (int)(0.11 * h) + 1; y < (int)(0.90 * h); y++)
    n += memcmp(a + 3 * (size_t)y * w, b + 3 * (size_t)y * w, 3 * (size_t)w) != 0;
  return n;
}

/* The run view of run (not exaggerated) and a 640 x 480 video view of it
 * seen from `view`, with arrows and trails when on. */
static cd_anim_view setup_640(const fx_run *run, const char *view, int on, cd_run_view *v) {
  cd_render_run_view(run->m, &run->res, v);
  v->exaggerate = 1;
  double f[3], u[3];
  cd_view_dirs(view, f, u);
  return (cd_anim_view){640, 480, {f[0], f[1], f[2]}, {u[0], u[1], u[2]}, view, 0, 1, on, on};
}

TEST(video_frame_scenes_are_the_pictures_scenes) {
  const fx_run *run = short_reference();
  cd_renderer *r = renderer();
  if (!run || !r) return;
  cd_run_view v;
  cd_anim_view av = setup_640(run, "side", 0, &v);
  cd_anim a;
  CHECK(cd_anim_init(&a, &r->scene, &v, &av) == 0);
  static const char *names[2] = {"initial", "final"};
  for (int k = 0; k < 2; k++) {
    /* the frame's scene drawn with the pictures' anti-aliasing: the same
     * pixels as the picture between the text bands */
    CHECK(cd_anim_frame(&a, &r->scene, k ? a.t1 : a.t0) == 0);
    r->scene.fast = 0;
    CHECK(cd_render_scene_pic(r, &r->scene) == 0);
    unsigned char *fr = pic_rgb(r, 640, 480);
    unsigned char *pic = picture(r, run, names[k], 640, 480, "side");
    CHECK(fr && pic);
    if (fr && pic) {
      long rows = band_diff(fr, pic, 640, 480);
      CHECK_MSG(rows == 0, "%s: %ld rows differ", names[k], rows);
    }
    free(fr);
    free(pic);
  }
  cd_anim_free(&a);
}

/* A result of two samples (t = 0 and 1 s) holding the reference run's
 * first pose with the base at its initial pose tilted by `tilt` rad about
 * the y axis (theta), points computed from the pose. Free with
 * cd_result_free. */
static int tilted_result(const fx_run *run, double tilt, cd_result *out) {
  const cd_result *src = &run->res;
  const cd_spec *sp = cd_model_spec(run->m);
  memset(out, 0, sizeof *out);
  out->n = 2;
  out->nfull = src->nfull;
  out->npoint = src->npoint;
  out->ndrive = src->ndrive;
  out->nsde = src->nsde;
  out->t = malloc(2 * sizeof(double));
  out->q = malloc(2 * sizeof(double) * src->nfull);
  out->points = malloc(2 * sizeof(double) * 3 * (src->npoint ? src->npoint : 1));
  out->P = calloc(2 * (src->ndrive ? src->ndrive : 1), sizeof(double));
  out->sde = calloc(2 * 3 * (src->nsde ? src->nsde : 1), sizeof(double));
  if (!out->t || !out->q || !out->points || !out->P || !out->sde) return -1;
  for (int i = 0; i < 2; i++) {
    out->t[i] = i;
    double *q = out->q + (size_t)i * src->nfull;
    memcpy(q, src->q, sizeof(double) * src->nfull);
    memcpy(q, sp->base_q0, sizeof(double) * 6);
    q[4] += tilt;
    for (int k = 0; k < src->npoint; k++)
      cd_model_point(run->m, q, k, out->points + ((size_t)i * src->npoint + k) * 3);
  }
  return 0;
}

/* Blue of the first link colour (lit or shaded), not the springs' (more
 * saturated, below the deck) nor the grey deck. */
static int column_blue(const unsigned char *p) {
  return p[2] > p[0] + 50 && p[2] > p[1] + 20 && p[1] > p[0] + 15;
}

/* Tilt of the column (link 1) in the side view: the slope of its rows'
 * centres (of every pixel darker than the background near it) fitted by
 * least squares, as an angle (rad, positive leaning
 * right). The column is the blue run from the topmost blue row down to the
 * first row without it (the deck); rows from 25% to 85% of that run (clear
 * of the boom's joint at the top and the deck at the foot). */
static double column_tilt(const unsigned char *rgb, int w, int h) {
  static double cx[4096];
  int top = -1, xc = 0;
  for (int y = 0; y < h && top < 0; y++)
    for (int x = 0; x < w; x++)
      if (column_blue(rgb + 3 * ((size_t)y * w + x))) {
        top = y, xc = x + 5;
        break;
      }
  if (top < 0) return NAN;
  int bot = top;
  for (int y = top; y < h && y < 4096; y++) {
    double sx = 0;
    int n = 0;
    int blue = 0;
    for (int x = xc - 40 < 0 ? 0 : xc - 40; x < xc + 40 && x < w; x++) {
      const unsigned char *p = rgb + 3 * ((size_t)y * w + x);
      blue += column_blue(p);
      if (p[0] + p[1] + p[2] < 3 * 200) sx += x, n++; /* its lit and its shaded side */
    }
    if (blue < 6) break;
    cx[y] = sx / n;
    bot = y;
  }
  double sy = 0, sx = 0, syy = 0, sxy = 0;
  int n = 0;
  for (int y = top + (bot - top) / 4; y <= top + 85 * (bot - top) / 100; y++)
    sy += y, sx += cx[y], syy += (double)y * y, sxy += y * cx[y], n++;
  if (n < 10) return NAN;
  double slope = (n * sxy - sy * sx) / (n * syy - sy * sy); /* dx/dy, y down */
  return atan(-slope);
}

/* The middle frame of a video of res (side view, 640 x 480) as RGB. */
static unsigned char *side_frame(cd_renderer *r, const fx_run *run, const cd_result *res,
                                 double k) {
  cd_video_opts o = {.width = 640, .height = 480, .view = "side", .fps = 4, .exaggerate = k};
  unsigned char *mp4 = NULL, *rgb = NULL;
  size_t len = 0;
  fx_video v;
  if (cd_render_video(r, run->m, res, &o, &mp4, &len) == 0 && fx_video_decode(mp4, len, &v) == 0) {
    if (v.nframes == 5) {
      rgb = v.rgb[2];
      v.rgb[2] = NULL;
    }
    fx_video_free(&v);
  }
  free(mp4);
  return rgb;
}

TEST(video_exaggeration_draws_a_known_base_tilt_k_times_larger) {
  const fx_run *run = short_reference();
  cd_renderer *r = renderer();
  if (!run || !r) return;
  const double tilt = 0.004, k = 10; /* 0.23 degrees, drawn as 2.3 */
  cd_result small, large;
  int ok = tilted_result(run, tilt, &small) == 0 && tilted_result(run, k * tilt, &large) == 0;
  CHECK(ok);
  unsigned char *f_small = ok ? side_frame(r, run, &small, 1) : NULL;
  unsigned char *f_exag = ok ? side_frame(r, run, &small, k) : NULL;
  unsigned char *f_large = ok ? side_frame(r, run, &large, 1) : NULL;
  unsigned char *f_zero = ok ? side_frame(r, run, &small, 1e-9) : NULL;
  CHECK(f_small && f_exag && f_large && f_zero);
  if (f_small && f_exag && f_large && f_zero) {
    dump_rgb("video-exaggerated.png", f_exag, 640, 480);
    /* the column's axis (z of link 1) as the side view sees it (right +x, up +z) */
    double B[T_MAX_LINKS][12], want[2];
    for (int j = 0; j < 2; j++) {
      cd_model_frames(run->m, (j ? &large : &small)->q, B);
      want[j] = atan2(B[1][2], B[1][10]);
    }
    printf("    projected column tilt: %.5f and %.5f\n", want[0], want[1]);
    double a0 = column_tilt(f_zero, 640, 480), a1 = column_tilt(f_small, 640, 480);
    double ak = column_tilt(f_exag, 640, 480), al = column_tilt(f_large, 640, 480);
    printf("    column tilt: none %.5f, x1 %.5f, x%g %.5f, true %g: %.5f rad\n", a0, a1, k, ak,
           k * tilt, al);
    /* the tilt measured on pixels against the column's projected axis:
     * straight without tilt; at x1 the 0.004 rad lean moves the column's
     * top 0.4 px, below what unsmoothed pixels show (measured 0.000); at
     * x10 it leans k times the true tilt (within 5%: a 60-row fit of
     * aliased, coded edges) and exactly as the truly tilted base does */
    CHECK_MSG(fabs(a0) < 0.002, "none: %.5f", a0);
    CHECK_MSG(fabs(a1) < 0.005, "x1: %.5f (true %.5f)", a1, want[0]);
    CHECK_MSG(fabs(want[1] - k * want[0]) < 1e-6, "projected tilts %.6f %.6f", want[0], want[1]);
    CHECK_MSG(fabs(ak - want[1]) < 0.05 * want[1], "x%g: %.5f (want %.5f)", k, ak, want[1]);
    CHECK_MSG(fabs(ak - al) < 1e-4, "x%g %.5f against the true tilt %.5f", k, ak, al);
  }
  free(f_small);
  free(f_exag);
  free(f_large);
  free(f_zero);
  cd_result_free(&small);
  cd_result_free(&large);
}

/* Mean absolute difference of two byte arrays. */
static double mean_diff(const unsigned char *a, const unsigned char *b, size_t n) {
  double s = 0;
  for (size_t i = 0; i < n; i++) s += abs(a[i] - b[i]);
  return s / n;
}

TEST(video_webm_is_vp9_and_mode_clips_loop) {
  const fx_run *run = short_reference();
  cd_renderer *r = renderer();
  if (!run || !r) return;
  cd_video_opts o = {.width = 320, .height = 240, .fps = 10, .webm = 1, .speed = 2};
  unsigned char *buf = NULL;
  size_t len = 0;
  fx_video v;
  CHECK(cd_render_video(r, run->m, &run->res, &o, &buf, &len) == 0);
  CHECK(buf && fx_video_decode(buf, len, &v) == 0);
  if (buf) {
    CHECK_MSG(!strcmp(v.codec, "vp9") && strstr(v.format, "webm"), "%s in %s", v.codec, v.format);
    /* 2 s at twice the speed: 1 s of playback at 10 fps, both ends */
    CHECK_MSG(v.nframes == 11 && v.width == 320 && v.height == 240, "%d frames %dx%d", v.nframes,
              v.width, v.height);
    fx_video_free(&v);
  }
  free(buf);
  /* the lowest mode: 50 frames of one period, the first and the frame
   * half a period later mirror each other about the equilibrium */
  cd_data *d = cd_data_new(run->m);
  int nfree = 0, coord[T_MAX_COORDS];
  double freq[T_MAX_COORDS], shapes[T_MAX_COORDS * T_MAX_COORDS], full[T_MAX_COORDS + 6];
  cd_failure fail = {0};
  CHECK(d && cd_modes(run->m, d, &nfree, freq, shapes, coord, &fail) == CD_OK);
  cd_data_free(d);
  CHECK(nfree > 0 && cd_render_mode_shape_full(run->m, nfree, shapes, coord, 0, full) == 0);
  cd_video_opts c = {.width = 480, .height = 360};
  buf = NULL;
  CHECK(cd_render_mode_video(r, run->m, run->res.q, full, freq[0], 0, &c, &buf, &len) == 0);
  CHECK(buf && fx_video_decode(buf, len, &v) == 0);
  if (buf) {
    CHECK_MSG(!strcmp(v.codec, "h264") && v.nframes == 50, "%s, %d frames", v.codec, v.nframes);
    if (v.nframes == 50) {
      /* a quarter period either side of the equilibrium the crane is away
       * from it in opposite ways: those frames differ more than the
       * neighbours with the fastest motion (frames 0 and 1; measured 0.69
       * against 0.20 mean difference), and the clip starts and ends at
       * the equilibrium (phase 0 and -1/50 of a period) */
      double opp = mean_diff(v.rgb[12], v.rgb[37], 480 * 360 * 3);
      double step = mean_diff(v.rgb[0], v.rgb[1], 480 * 360 * 3);
      CHECK_MSG(opp > 2 * step, "opposite %.3f step %.3f", opp, step);
    }
    fx_video_free(&v);
  }
  free(buf);
}

/* Pixels close to an RGB colour (lit or shaded: same hue, within 60). */
static long count_near(const unsigned char *rgb, int w, int h, int r, int g, int b) {
  long n = 0;
  for (size_t i = 0; i < (size_t)w * h; i++) {
    const unsigned char *p = rgb + 3 * i;
    n += abs(p[0] - r) < 60 && abs(p[1] - g) < 40 && abs(p[2] - b) < 40 && p[0] > p[1] + 80;
  }
  return n;
}

TEST(video_frames_show_force_arrows_and_trails) {
  const fx_run *run = short_reference();
  cd_renderer *r = renderer();
  if (!run || !r) return;
  cd_run_view v;
  long red[2];
  for (int on = 0; on < 2; on++) {
    cd_anim_view av = setup_640(run, "iso", on, &v);
    cd_anim a;
    CHECK(cd_anim_init(&a, &r->scene, &v, &av) == 0);
    CHECK(cd_anim_frame(&a, &r->scene, 1.5) == 0);
    int arrows = 0, paths = 0;
    for (int k = 0; k < r->scene.nsh; k++) {
      arrows += r->scene.sh[k].part == CD_PART_FORCE && r->scene.sh[k].kind == CD_SH_CONE;
      paths += r->scene.sh[k].kind == CD_SH_POLYLINE;
    }
    /* one arrow per support, one path per tracked point (up to t) */
    CHECK_MSG(arrows == (on ? run->res.nsde : 0), "arrows %d", arrows);
    CHECK_MSG(paths == (on ? run->res.npoint : 0), "paths %d", paths);
    CHECK(on == 0 || (a.static_load > 0 && a.arrow_scale > 0));
    CHECK(cd_render_scene_pic(r, &r->scene) == 0);
    unsigned char *rgb = pic_rgb(r, 640, 480);
    if (rgb && on) dump_rgb("video-forces-trail.png", rgb, 640, 480);
    red[on] = rgb ? count_near(rgb, 640, 480, 204, 26, 31) : -1;
    free(rgb);
    cd_anim_free(&a);
  }
  /* the arrows' red is on the picture only with forces (the grab's own red
   * link is darker and bluer: counted in both) */
  CHECK_MSG(red[1] > red[0] + 200, "red pixels %ld without, %ld with the arrows", red[0], red[1]);
}
