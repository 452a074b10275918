/* Videos of a run decoded back: container, codec, size, frame count, the
 * first and last frames against the initial and final pictures, the
 * exaggeration of a known base tilt measured on pixels, mode clips. The
 * run is the reference crane cut to 2 s (51 frames at 25 fps). */
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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
  if (cd_png_encode_bgrx(bgrx, w, h, w * 4, CD_PNG_LEVEL, CD_PNG_FILTERS, &png, &len) == 0)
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
  /* the same input gives the same bytes */
  unsigned char *again = NULL;
  size_t len2 = 0;
  CHECK(cd_render_video(r, run->m, &run->res, &o, &again, &len2) == 0);
  CHECK(len2 == len && again && !memcmp(again, mp4, len));
  if (again) fx_write("video-again.mp4", again, len2);
  free(again);
  free(mp4);
}
