/* Render benchmark: per-picture milliseconds for the reference crane.
 * Usage: render_bench [reps] [width height]
 *        render_bench --png   (zlib level x filter table for the choice)
 *        render_bench --split [reps]   (each picture's stages: wall and CPU ms)
 *        render_bench --video | --video-webm   (the reference run's video)
 * Prints the renderer's set-up (GL context + shader warm-up), the first
 * picture of a fresh renderer, then min and median over reps of each of the
 * nine pictures (PNG included) and of the whole set, and the PNG sizes. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <cairo.h>

#include "cdrender.h"
#include "cranedyn.h"
#include "render_int.h"

/* Monotonic clock in ms. */
static double now_ms(void) { return cd_clock_s() * 1e3; }

/* qsort order of doubles. */
static int cmp(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return x < y ? -1 : x > y;
}

/* cd_model_frames with the scene builder's signature. */
static void frames(const void *ctx, const double *q, double (*B)[12]) {
  cd_model_frames(ctx, q, B);
}

/* Thread CPU ms of the calling thread. */
static double thread_cpu_ms(void) {
  struct timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec / 1e6;
}

/* Encodes one 3D picture and one chart with several zlib levels and
 * filters; prints ms of CPU (median of 5) and bytes of each. */
static int png_table(const cd_model *m, const cd_result *res) {
  cd_renderer *r = cd_render_new(); /* warm GL and fonts */
  cd_gl *g = cd_gl_new();
  cd_scene sc;
  cd_scene_init(&sc);
  cd_run_view v = {cd_model_spec(m), res, frames, m, NULL, 0};
  const unsigned char *rgba;
  if (!r || !g || cd_scene_build_run(&sc, &v, "configurations", 1280, 960, "iso") ||
      cd_gl_draw(g, &sc, &rgba))
    return 1;
  cairo_surface_t *pic[2];
  pic[0] = cd_overlay_scene(&sc, rgba, NULL);
  cd_figure *f = malloc(sizeof *f);
  double *scratch;
  const cd_spec *sp = cd_model_spec(m);
  if (!f || cd_figure_build(f, "supports", &sp, &res, NULL, 1, &scratch)) return 1;
  pic[1] = cairo_image_surface_create(CAIRO_FORMAT_RGB24, 1200, 800);
  cairo_t *cr = cairo_create(pic[1]);
  cd_chart_draw(cr, f, 1200, 800, NULL);
  cairo_destroy(cr);
  cairo_surface_flush(pic[1]);
  static const char *flt[] = {"NONE", "SUB", "UP"};
  static const int levels[] = {1, 2, 3, 4, 6, 9};
  printf("%-28s %-6s %5s %9s %9s  (libdeflate level, encoder kept)\n", "picture", "filter", "level",
         "CPU ms", "bytes");
  for (int k = 0; k < 2; k++)
    for (int i = 0; i < 3; i++)
      for (int l = 0; l < 6; l++) {
        double t[5];
        size_t len = 0;
        for (int rep = 0; rep < 5; rep++) {
          unsigned char *png;
          double t0 = thread_cpu_ms();
          cd_png_encode_bgrx(&r->png, cairo_image_surface_get_data(pic[k]),
                             cairo_image_surface_get_width(pic[k]),
                             cairo_image_surface_get_height(pic[k]),
                             cairo_image_surface_get_stride(pic[k]), levels[l], i, &png, &len);
          t[rep] = thread_cpu_ms() - t0;
          free(png);
        }
        qsort(t, 5, sizeof t[0], cmp);
        printf("%-28s %-6s %5d %9.1f %9zu\n",
               k ? "supports (chart 1200x800)" : "configurations (3D 1280x960)", flt[i], levels[l],
               t[2], len);
      }
  cairo_surface_destroy(pic[0]);
  cairo_surface_destroy(pic[1]);
  free(scratch);
  free(f);
  cd_scene_free(&sc);
  cd_gl_free(g);
  cd_render_free(r);
  return 0;
}

/* Process CPU seconds. */
static double cpu_s(void) {
  struct timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + t.tv_nsec / 1e9;
}

/* The video of the reference run (12 s, 25 fps, 960 x 720, the service's
 * defaults): frames per second of drawing alone (scene, GL, texts), of
 * encoding alone (the encoder's calls and its flush, frames drawn in
 * between and not counted), and of the whole cd_render_video; wall and
 * process CPU seconds of each. webm: VP9 instead of H.264. */
static int video_bench(const cd_model *m, const cd_result *res, int webm) {
  cd_renderer *r = cd_render_new();
  if (!r) return 1;
  cd_video_opts o = {.webm = webm};
  const int nf = cd_video_frame_count(res, &o);
  cd_run_view v;
  cd_render_run_view(m, res, &v);
  v.exaggerate = 1;
  double f[3], u[3];
  cd_view_dirs("iso", f, u);
  cd_anim_view av = {960, 720, {f[0], f[1], f[2]}, {u[0], u[1], u[2]}, "iso", 0, 1, 0, 0};
  cd_anim a;
  if (cd_anim_init(&a, &r->scene, &v, &av)) return 1;
  double draw_w = 0, draw_c = 0, enc_w = 0, enc_c = 0;
  cd_video *enc = cd_video_open(webm, 960, 720, 25, 2);
  if (!enc) return 1;
  for (int pass = 0; pass < 2; pass++) /* 0: drawing alone, 1: drawing and encoding */
    for (int j = 0; j < nf; j++) {
      double t = j == nf - 1 ? a.t1 : a.t0 + j / 25.0;
      double w0 = now_ms(), c0 = cpu_s();
      if (cd_anim_frame(&a, &r->scene, t) || cd_render_scene_pic(r, &r->scene)) return 1;
      if (pass == 0) {
        draw_w += now_ms() - w0, draw_c += cpu_s() - c0;
        continue;
      }
      cairo_surface_t *pic = r->pic;
      w0 = now_ms(), c0 = cpu_s();
      if (cd_video_frame(enc, cairo_image_surface_get_data(pic),
                         cairo_image_surface_get_stride(pic)))
        return 1;
      enc_w += now_ms() - w0, enc_c += cpu_s() - c0;
    }
  unsigned char *out;
  size_t len;
  double w0 = now_ms(), c0 = cpu_s();
  if (cd_video_finish(enc, &out, &len)) return 1;
  enc_w += now_ms() - w0, enc_c += cpu_s() - c0;
  free(out);
  cd_anim_free(&a);
  w0 = now_ms(), c0 = cpu_s();
  if (cd_render_video(r, m, res, &o, &out, &len)) return 1;
  double all_w = now_ms() - w0, all_c = cpu_s() - c0;
  printf("video %s, %d frames of 960x720 (reference run, 12 s at 25 fps)\n",
         webm ? "VP9 WebM (realtime, cpu-used 8)" : "H.264 MP4 (" CD_VIDEO_X264_PRESET ")", nf);
  printf("  drawing alone      %6.1f fps  (%5.2f s wall, %5.2f s CPU)\n", nf / (draw_w / 1e3),
         draw_w / 1e3, draw_c);
  printf("  encoding alone     %6.1f fps  (%5.2f s wall, %5.2f s CPU)\n", nf / (enc_w / 1e3),
         enc_w / 1e3, enc_c);
  printf("  whole video        %6.1f fps  (%5.2f s wall, %5.2f s CPU, %zu bytes)\n",
         nf / (all_w / 1e3), all_w / 1e3, all_c, len);
  free(out);
  cd_render_free(r);
  return 0;
}

/* A stage's wall, calling-thread CPU and process CPU (llvmpipe's raster
 * threads included), summed over the repeats. */
typedef struct {
  double wall, tcpu, pcpu;
} stage_t;
typedef struct {
  double w, t, p;
} mark_t;
static mark_t mark(void) { return (mark_t){now_ms(), thread_cpu_ms(), cpu_s() * 1e3}; }
static void stage_add(stage_t *s, mark_t a) {
  mark_t b = mark();
  s->wall += b.w - a.w, s->tcpu += b.t - a.t, s->pcpu += b.p - a.p;
}

/* Each picture's cost split into its stages (scene or figure, GL draw,
 * texts, PNG), mean ms over reps: wall, this thread's CPU and the
 * process's CPU; for the 3D pictures also the GL draw without MSAA. */
static int split_table(const cd_model *m, const cd_result *res, int reps) {
  cd_renderer *r = cd_render_new();
  if (!r) return 1;
  int n;
  const char *const *names = cd_render_names(&n);
  cd_run_view v;
  cd_render_run_view(m, res, &v);
  const cd_spec *sp = cd_model_spec(m);
  printf("mean of %d; ms wall / thread CPU / process CPU (llvmpipe threads included)\n", reps);
  printf("%-15s %-18s %-18s %-18s %-18s %-18s\n", "picture", "scene|figure", "GL draw", "texts",
         "PNG", "GL draw no MSAA");
  for (int i = 0; i < n; i++) {
    stage_t st[5];
    memset(st, 0, sizeof st);
    size_t len = 0;
    for (int k = 0; k < reps; k++) {
      unsigned char *png = NULL;
      if (cd_render_is_3d(names[i])) {
        mark_t a = mark();
        if (cd_scene_build_run(&r->scene, &v, names[i], 1280, 960, "iso")) return 1;
        stage_add(&st[0], a);
        const unsigned char *rgba;
        a = mark();
        if (cd_gl_draw(r->gl, &r->scene, &rgba)) return 1;
        stage_add(&st[1], a);
        a = mark();
        r->pic = cd_overlay_scene(&r->scene, rgba, r->pic);
        stage_add(&st[2], a);
        a = mark();
        cd_png_encode_bgrx(&r->png, cairo_image_surface_get_data(r->pic), 1280, 960,
                           cairo_image_surface_get_stride(r->pic), CD_PNG_LEVEL, CD_PNG_FILTER,
                           &png, &len);
        stage_add(&st[3], a);
        r->scene.fast = 1;
        a = mark();
        if (cd_gl_draw(r->gl, &r->scene, &rgba)) return 1;
        stage_add(&st[4], a);
        r->scene.fast = 0;
      } else {
        cd_figure *f = malloc(sizeof *f);
        double *scratch = NULL;
        mark_t a = mark();
        if (!f || cd_figure_build(f, names[i], &sp, &res, NULL, 1, &scratch)) return 1;
        stage_add(&st[0], a);
        a = mark();
        cairo_surface_t *pic = cairo_image_surface_create(CAIRO_FORMAT_RGB24, 1200, 800);
        cairo_t *cr = cairo_create(pic);
        cd_chart_draw(cr, f, 1200, 800, NULL);
        cairo_destroy(cr);
        cairo_surface_flush(pic);
        stage_add(&st[2], a);
        a = mark();
        cd_png_encode_bgrx(&r->png, cairo_image_surface_get_data(pic), 1200, 800,
                           cairo_image_surface_get_stride(pic), CD_PNG_LEVEL, CD_PNG_FILTER, &png,
                           &len);
        stage_add(&st[3], a);
        cairo_surface_destroy(pic);
        free(scratch);
        free(f);
      }
      free(png);
    }
    printf("%-15s", names[i]);
    for (int j = 0; j < 5; j++)
      if (j == 1 || j == 4 ? cd_render_is_3d(names[i]) == 1 : 1)
        printf(" %5.1f/%5.1f/%5.1f  ", st[j].wall / reps, st[j].tcpu / reps, st[j].pcpu / reps);
      else
        printf(" %-18s", "-");
    printf(" %zu B\n", len);
  }
  cd_render_free(r);
  return 0;
}

/* Simulates the reference crane, then times its pictures. */
int main(int argc, char **argv) {
  int png_mode = argc > 1 && !strcmp(argv[1], "--png");
  int reps = argc > 1 ? atoi(argv[1]) : 7;
  int w3 = argc > 3 ? atoi(argv[2]) : 0, h3 = argc > 3 ? atoi(argv[3]) : 0;
  if (reps < 1 || reps > 1000) reps = 7;
  const char *json = cd_reference_spec_json();
  cd_spec s;
  cd_errors err;
  cd_errors_init(&err);
  if (cd_spec_parse(json, strlen(json), NULL, &s, &err) != CD_OK) {
    fprintf(stderr, "render_bench: reference spec does not parse\n");
    return 1;
  }
  cd_errors_free(&err);
  cd_model *m = cd_model_new(&s, NULL);
  cd_spec_free(&s);
  cd_data *d = m ? cd_data_new(m) : NULL;
  cd_result res;
  memset(&res, 0, sizeof res);
  if (!d || cd_simulate(m, d, &res, NULL) != CD_OK) {
    fprintf(stderr, "render_bench: reference run failed\n");
    return 1;
  }
  if (png_mode) return png_table(m, &res);
  if (argc > 1 && !strcmp(argv[1], "--split"))
    return split_table(m, &res, argc > 2 && atoi(argv[2]) > 0 ? atoi(argv[2]) : 7);
  if (argc > 1 && !strncmp(argv[1], "--video", 7))
    return video_bench(m, &res, !strcmp(argv[1], "--video-webm"));
  double t0 = now_ms();
  cd_renderer *r = cd_render_new();
  double t_new = now_ms() - t0;
  if (!r) {
    fprintf(stderr, "render_bench: no GL context\n");
    return 1;
  }
  int n;
  const char *const *names = cd_render_names(&n);
  cd_render_opts o = {w3, h3, NULL};
  unsigned char *png;
  size_t len;
  t0 = now_ms();
  if (cd_render_png(r, m, &res, names[0], w3 ? &o : NULL, &png, &len)) return 1;
  double t_first = now_ms() - t0;
  free(png);
  printf("cd_render_new (context + warm-up)  %7.1f ms\n", t_new);
  printf("first picture of a fresh renderer  %7.1f ms  (%s)\n", t_first, names[0]);
  double *ms = malloc(sizeof(double) * (size_t)reps * (n + 1));
  size_t *bytes = calloc((size_t)n, sizeof *bytes);
  if (!ms || !bytes) return 1;
  for (int k = 0; k < reps; k++) {
    double all = now_ms();
    for (int i = 0; i < n; i++) {
      t0 = now_ms();
      int rc = cd_render_png(r, m, &res, names[i], cd_render_is_3d(names[i]) && w3 ? &o : NULL,
                             &png, &len);
      ms[(size_t)i * reps + k] = now_ms() - t0;
      if (rc) {
        fprintf(stderr, "render_bench: %s failed (%d)\n", names[i], rc);
        return 1;
      }
      bytes[i] = len;
      free(png);
    }
    ms[(size_t)n * reps + k] = now_ms() - all;
  }
  printf("%-16s %9s %9s %10s\n", "picture", "min ms", "median ms", "PNG bytes");
  for (int i = 0; i <= n; i++) {
    double *v = ms + (size_t)i * reps;
    qsort(v, (size_t)reps, sizeof *v, cmp);
    if (i < n)
      printf("%-16s %9.1f %9.1f %10zu\n", names[i], v[0], v[reps / 2], bytes[i]);
    else
      printf("%-16s %9.1f %9.1f\n", "all nine", v[0], v[reps / 2]);
  }
  free(ms);
  free(bytes);
  cd_render_free(r);
  cd_result_free(&res);
  cd_data_free(d);
  cd_model_free(m);
  return 0;
}
