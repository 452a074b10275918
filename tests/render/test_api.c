/* The public API on the reference run: every picture decodes at its size,
 * bad requests get their codes, bytes are deterministic. */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cdrender.h"
#include "render/fixture.h"
#include "test.h"

TEST(render_all_pictures_decode_at_their_size) {
  const fx_run *run = fx_reference_run();
  CHECK(run != NULL);
  if (!run) return;
  cd_renderer *r = cd_render_new();
  CHECK(r != NULL);
  if (!r) return;
  int n;
  const char *const *names = cd_render_names(&n);
  CHECK(n == 9);
  for (int i = 0; i < n; i++) {
    unsigned char *png = NULL, *rgb = NULL;
    size_t len = 0;
    int rc = cd_render_png(r, run->m, &run->res, names[i], NULL, &png, &len);
    CHECK_MSG(rc == 0, "%s: rc %d", names[i], rc);
    if (rc) continue;
    char file[64];
    snprintf(file, sizeof file, "%s.png", names[i]);
    fx_write(file, png, len);
    int w, h;
    CHECK(fx_png_decode(png, len, &rgb, &w, &h) == 0);
    int is3d = cd_render_is_3d(names[i]);
    CHECK_MSG(w == (is3d ? 1280 : 1200) && h == (is3d ? 960 : 800), "%s: %d x %d", names[i], w, h);
    free(rgb);
    free(png);
  }
  cd_render_free(r);
}

TEST(render_views_and_sizes) {
  const fx_run *run = fx_reference_run();
  if (!run) return;
  cd_renderer *r = cd_render_new();
  if (!r) return;
  static const char *views[4] = {"iso", "side", "front", "top"};
  for (int k = 0; k < 8; k++) {
    int v = k % 4;
    const char *pic = k < 4 ? "configurations" : "trajectory";
    cd_render_opts o = {800 + 100 * v, 600 + 37 * v, views[v]};
    unsigned char *png = NULL, *rgb = NULL;
    size_t len;
    int rc = cd_render_png(r, run->m, &run->res, pic, &o, &png, &len);
    CHECK_MSG(rc == 0, "%s %s: rc %d", pic, views[v], rc);
    if (rc) continue;
    char file[64];
    snprintf(file, sizeof file, "%s-%s.png", pic, views[v]);
    fx_write(file, png, len);
    int w, h;
    CHECK(fx_png_decode(png, len, &rgb, &w, &h) == 0);
    CHECK(w == o.width && h == o.height);
    free(rgb);
    free(png);
  }
  cd_render_free(r);
}

/* PNG of picture `name` by renderer r (NULL on failure). */
static unsigned char *shoot(cd_renderer *r, const fx_run *run, const char *name, size_t *len) {
  unsigned char *png = NULL;
  if (cd_render_png(r, run->m, &run->res, name, NULL, &png, len)) return NULL;
  return png;
}

TEST(render_same_input_same_bytes) {
  const fx_run *run = fx_reference_run();
  if (!run) return;
  cd_renderer *a = cd_render_new(), *b = cd_render_new();
  CHECK(a && b);
  if (a && b) {
    static const char *names[3] = {"configurations", "trajectory", "supports"};
    for (int i = 0; i < 3; i++) {
      size_t l1 = 0, l2 = 0, l3 = 0;
      unsigned char *p1 = shoot(a, run, names[i], &l1);
      unsigned char *p2 = shoot(a, run, names[i], &l2); /* same renderer again */
      unsigned char *p3 = shoot(b, run, names[i], &l3); /* a second renderer */
      CHECK_MSG(p1 && p2 && l1 == l2 && !memcmp(p1, p2, l1), "%s: renderer repeats differ",
                names[i]);
      CHECK_MSG(p1 && p3 && l1 == l3 && !memcmp(p1, p3, l1), "%s: renderers differ", names[i]);
      free(p1);
      free(p2);
      free(p3);
    }
    /* a different size in between leaves the next picture unchanged */
    size_t l1 = 0, l2 = 0, l3 = 0;
    unsigned char *p1 = shoot(a, run, "final", &l1), *p2 = NULL, *p3;
    cd_render_opts o = {640, 480, "top"};
    cd_render_png(a, run->m, &run->res, "final", &o, &p2, &l2);
    p3 = shoot(a, run, "final", &l3);
    CHECK(p1 && p3 && l1 == l3 && !memcmp(p1, p3, l1));
    CHECK(p2 && l2 != l1);
    free(p1);
    free(p2);
    free(p3);
  }
  cd_render_free(a);
  cd_render_free(b);
}

/* A renderer draws its charts on the picture of the one before (kept from
 * chart to chart): each chart is byte for byte the one drawn without a
 * renderer on a fresh picture, after other charts, after a chart of
 * another size and after a 3D picture. */
TEST(render_kept_chart_picture_same_bytes) {
  const fx_run *run = fx_reference_run();
  if (!run) return;
  static const char *const charts[5] = {"z", "drives", "supports", "base", "profiles"};
  unsigned char *fresh[5];
  size_t flen[5];
  for (int i = 0; i < 5; i++) fresh[i] = shoot(NULL, run, charts[i], &flen[i]);
  cd_renderer *a = cd_render_new();
  CHECK(a != NULL);
  for (int pass = 0; a && pass < 3; pass++)
    for (int j = 0; j < 5; j++) {
      const int i = pass == 1 ? 4 - j : j; /* the second pass in reverse order */
      if (pass == 2 && j == 2) {           /* another size, then a 3D picture, in between */
        cd_render_opts o = {640, 480, NULL};
        unsigned char *p = NULL;
        size_t l = 0;
        CHECK(cd_render_png(a, run->m, &run->res, "base", &o, &p, &l) == 0);
        free(p);
        free(shoot(a, run, "initial", &l));
      }
      size_t l = 0;
      unsigned char *p = shoot(a, run, charts[i], &l);
      CHECK_MSG(p && fresh[i] && l == flen[i] && !memcmp(p, fresh[i], l),
                "%s (pass %d) differs from a fresh picture's", charts[i], pass);
      free(p);
    }
  cd_render_free(a);
  for (int i = 0; i < 5; i++) free(fresh[i]);
}

typedef struct {
  const fx_run *run;
  unsigned char *png[3];
  size_t len[3];
} job;

static const char *const THREAD_PICS[3] = {"final", "configurations", "drives"};

/* A worker with its own renderer renders three pictures. */
static void *worker(void *arg) {
  job *j = arg;
  cd_renderer *r = cd_render_new();
  for (int i = 0; i < 3 && r; i++) j->png[i] = shoot(r, j->run, THREAD_PICS[i], &j->len[i]);
  cd_render_free(r);
  return NULL;
}

TEST(render_threads_equal_single) {
  const fx_run *run = fx_reference_run();
  if (!run) return;
  job alone = {run, {NULL}, {0}};
  worker(&alone);
  enum { NT = 4 };
  job jobs[NT];
  pthread_t th[NT];
  for (int t = 0; t < NT; t++) {
    jobs[t] = (job){run, {NULL}, {0}};
    CHECK(pthread_create(&th[t], NULL, worker, &jobs[t]) == 0);
  }
  for (int t = 0; t < NT; t++) pthread_join(th[t], NULL);
  for (int t = 0; t < NT; t++)
    for (int i = 0; i < 3; i++) {
      CHECK_MSG(jobs[t].png[i] && alone.png[i] && jobs[t].len[i] == alone.len[i] &&
                    !memcmp(jobs[t].png[i], alone.png[i], alone.len[i]),
                "thread %d, %s differs from the single-thread picture", t, THREAD_PICS[i]);
      free(jobs[t].png[i]);
    }
  for (int i = 0; i < 3; i++) free(alone.png[i]);
}

TEST(render_bad_results_fail_cleanly) {
  const fx_run *run = fx_reference_run();
  if (!run) return;
  cd_renderer *r = cd_render_new();
  if (!r) return;
  const cd_result *ref = &run->res;
  cd_result bad = *ref; /* shallow copy with our own series */
  size_t nq = (size_t)ref->n * ref->nfull, np = (size_t)ref->n * ref->npoint * 3;
  size_t nP = (size_t)ref->n * ref->ndrive, ns = (size_t)ref->n * ref->nsde * 3;
  bad.q = malloc(sizeof(double) * nq);
  bad.points = malloc(sizeof(double) * np);
  bad.P = malloc(sizeof(double) * nP);
  bad.sde = malloc(sizeof(double) * ns);
  CHECK(bad.q && bad.points && bad.P && bad.sde);
  if (bad.q && bad.points && bad.P && bad.sde) {
    memcpy(bad.q, ref->q, sizeof(double) * nq);
    memcpy(bad.points, ref->points, sizeof(double) * np);
    memcpy(bad.P, ref->P, sizeof(double) * nP);
    memcpy(bad.sde, ref->sde, sizeof(double) * ns);
    /* the last third went NaN */
    for (int i = 2 * ref->n / 3; i < ref->n; i++) {
      for (int k = 0; k < ref->nfull; k++) bad.q[(size_t)i * ref->nfull + k] = NAN;
      for (int k = 0; k < ref->npoint * 3; k++) bad.points[(size_t)i * ref->npoint * 3 + k] = NAN;
      for (int k = 0; k < ref->ndrive; k++) bad.P[(size_t)i * ref->ndrive + k] = INFINITY;
      for (int k = 0; k < ref->nsde * 3; k++) bad.sde[(size_t)i * ref->nsde * 3 + k] = NAN;
    }
    int n;
    const char *const *names = cd_render_names(&n);
    for (int i = 0; i < n; i++) {
      unsigned char *png = NULL;
      size_t len;
      int rc = cd_render_png(r, run->m, &bad, names[i], NULL, &png, &len);
      /* the final pose is NaN: the pictures showing it fail, the others
       * show the good part */
      int shows_final = !strcmp(names[i], "final") || !strcmp(names[i], "configurations");
      CHECK_MSG(shows_final ? rc == CD_RENDER_EFAIL : rc == 0, "%s: %d", names[i], rc);
      CHECK((rc == 0) == (png != NULL));
      if (rc == 0 && i == 3) fx_write("nan-trajectory.png", png, len);
      free(png);
    }
    /* all of it NaN: no picture, no crash */
    for (size_t k = 0; k < nq; k++) bad.q[k] = NAN;
    for (size_t k = 0; k < np; k++) bad.points[k] = NAN;
    unsigned char *png = NULL;
    size_t len;
    int rc0 = cd_render_png(r, run->m, &bad, "initial", NULL, &png, &len);
    CHECK_MSG(rc0 == CD_RENDER_EFAIL && !png, "rc %d", rc0);
    free(png);
    CHECK(cd_render_png(r, run->m, &bad, "z", NULL, &png, &len) == 0);
    free(png);
    /* sizes that do not fit the model */
    cd_result wrong = *ref;
    wrong.nfull = ref->nfull - 1;
    CHECK(cd_render_png(r, run->m, &wrong, "initial", NULL, &png, &len) == CD_RENDER_EFAIL);
    wrong = *ref;
    wrong.n = 0;
    CHECK(cd_render_png(r, run->m, &wrong, "z", NULL, &png, &len) == CD_RENDER_EFAIL);
    CHECK(cd_render_png(r, NULL, ref, "z", NULL, &png, &len) == CD_RENDER_EFAIL);
  }
  free(bad.q);
  free(bad.points);
  free(bad.P);
  free(bad.sde);
  cd_render_free(r);
}

TEST(render_extreme_sizes) {
  const fx_run *run = fx_reference_run();
  if (!run) return;
  cd_renderer *r = cd_render_new();
  if (!r) return;
  static const int sz[4][2] = {{64, 64}, {4096, 64}, {64, 4096}, {333, 4096}};
  static const char *pics[2] = {"trajectory", "profiles"};
  for (int i = 0; i < 4; i++)
    for (int k = 0; k < 2; k++) {
      cd_render_opts o = {sz[i][0], sz[i][1], "front"};
      unsigned char *png = NULL, *rgb = NULL;
      size_t len;
      int rc = cd_render_png(r, run->m, &run->res, pics[k], &o, &png, &len);
      CHECK_MSG(rc == 0, "%s %dx%d: %d", pics[k], sz[i][0], sz[i][1], rc);
      int w = 0, h = 0;
      if (rc == 0)
        CHECK(fx_png_decode(png, len, &rgb, &w, &h) == 0 && w == sz[i][0] && h == sz[i][1]);
      free(rgb);
      free(png);
    }
  cd_render_free(r);
}

TEST(render_png_encoder_round_trips_every_filter_and_level) {
  /* a picture with flat parts, gradients and noise, odd sizes; one encoder
   * kept across calls (its level changes) and a one-off one */
  enum { W = 37, H = 23, STRIDE = 4 * W + 12 };
  unsigned char *bgrx = calloc(STRIDE * H, 1);
  CHECK(bgrx != NULL);
  if (!bgrx) return;
  unsigned seed = 12345;
  for (int y = 0; y < H; y++)
    for (int x = 0; x < W; x++) {
      unsigned char *p = bgrx + (size_t)y * STRIDE + 4 * x;
      seed = seed * 1103515245u + 12345u;
      p[0] = (unsigned char)(x < 10 ? 255 : 7 * x);
      p[1] = (unsigned char)(y * 11);
      p[2] = (unsigned char)(x > 25 ? seed >> 16 : 200);
      p[3] = 0xee; /* cairo's unused byte: not written */
    }
  cd_png_enc e = {0};
  static const int levels[3] = {1, CD_PNG_LEVEL, 9};
  for (int f = 0; f < 3; f++)
    for (int l = 0; l < 3; l++)
      for (int kept = 0; kept < 2; kept++) {
        unsigned char *png = NULL, *rgb = NULL;
        size_t len = 0;
        int w = 0, h = 0;
        CHECK(cd_png_encode_bgrx(kept ? &e : NULL, bgrx, W, H, STRIDE, levels[l], f, &png, &len) ==
              0);
        CHECK(png && fx_png_decode(png, len, &rgb, &w, &h) == 0);
        CHECK(w == W && h == H);
        int bad = 0;
        for (int y = 0; rgb && y < H; y++)
          for (int x = 0; x < W; x++) {
            const unsigned char *p = bgrx + (size_t)y * STRIDE + 4 * x,
                                *q = rgb + 3 * ((size_t)y * W + x);
            bad += q[0] != p[2] || q[1] != p[1] || q[2] != p[0];
          }
        CHECK_MSG(bad == 0, "filter %d level %d: %d pixels differ", f, levels[l], bad);
        free(png);
        free(rgb);
      }
  /* bad arguments fail cleanly */
  unsigned char *png = (unsigned char *)bgrx;
  size_t len = 1;
  CHECK(cd_png_encode_bgrx(&e, bgrx, W, H, STRIDE, 13, 0, &png, &len) == CD_RENDER_EFAIL);
  CHECK(png == NULL && len == 0);
  CHECK(cd_png_encode_bgrx(&e, bgrx, W, H, STRIDE, 2, 3, &png, &len) == CD_RENDER_EFAIL);
  cd_png_enc_free(&e);
  free(bgrx);
}
