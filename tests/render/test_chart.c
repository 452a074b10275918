/* Charts: round ticks that cover the data, a known curve drawn where the
 * axis mapping says, the same colours as the 3D paths, SVG and PDF. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cairo.h>

#include "cdrender.h"
#include "render/fixture.h"
#include "test.h"

/* Is step 1, 2 or 5 times a power of ten? (relative 1e-9: the step is
 * computed as m * 10^k in floating point) */
static int round_step(double step) {
  double k = floor(log10(step)), m = step / pow(10, k);
  return fabs(m - 1) < 1e-9 || fabs(m - 2) < 1e-9 || fabs(m - 5) < 1e-9 || fabs(m - 10) < 1e-9;
}

/* Is v a whole multiple of step? (to 1e-6 of a step: ticks are computed
 * as first + i * step, a few ulps off) */
static int on_step(double v, double step) {
  double r = v / step;
  return fabs(r - round(r)) < 1e-6;
}

TEST(ticks_round_and_covering) {
  static const double ranges[][2] = {{0, 12},
                                     {-52833.044, -17259.406},
                                     {0.0012, 0.0047},
                                     {-1, 1},
                                     {3, 3},
                                     {-7350.91, 95379.52},
                                     {1e-9, 2.5e-9},
                                     {-0.700329, 3.887886},
                                     {0, 0},
                                     {-236.05, -8384.69},
                                     {1e5, 1e5 + 1},
                                     {-0.001, 1000},
                                     {179.9, 270.0001},
                                     {0.5, 0.5000001}};
  for (size_t i = 0; i < sizeof ranges / sizeof ranges[0]; i++) {
    double a = ranges[i][0], b = ranges[i][1];
    for (int target = 3; target <= 11; target += 4) {
      cd_ticks t;
      cd_ticks_make(a, b, target, &t);
      double lo = fmin(a, b), hi = fmax(a, b);
      CHECK_MSG(round_step(t.step), "[%g, %g]: step %g", a, b, t.step);
      CHECK_MSG(on_step(t.lo, t.step) && on_step(t.hi, t.step), "[%g, %g]: limits %g %g", a, b,
                t.lo, t.hi);
      CHECK_MSG(t.lo <= lo && t.hi >= hi, "[%g, %g]: ticks %g..%g do not cover", a, b, t.lo, t.hi);
      CHECK_MSG(t.hi > t.lo, "[%g, %g]: empty axis", a, b);
      CHECK_MSG(t.n >= 2 && t.n <= target + 3, "[%g, %g] target %d: %d ticks", a, b, target, t.n);
      CHECK_NEAR(t.lo + (t.n - 1) * t.step, t.hi, 1e-9 * fmax(1, fabs(t.hi)));
      /* tight: the limits stay, the ticks inside are round */
      cd_ticks u;
      cd_ticks_tight(a, b, target, &u);
      if (hi - lo > 1e-6 * fmax(1, fabs(hi))) {
        CHECK(u.lo == lo && u.hi == hi);
        CHECK(round_step(u.step) && on_step(u.first, u.step));
        CHECK(u.first >= lo - 1e-9 * u.step && u.first - u.step < lo);
        CHECK(u.first + (u.n - 1) * u.step <= hi + 1e-9 * u.step && u.first + u.n * u.step > hi);
      }
    }
  }
  cd_ticks t;
  cd_ticks_make(-1, 1, 5, &t);
  char buf[32];
  cd_ticks_label(&t, -1e-17, buf, sizeof buf); /* never "-0.0" */
  CHECK_MSG(buf[0] != '-', "%s", buf);
  cd_ticks_make(0, 0.004, 5, &t);
  cd_ticks_label(&t, 0.003, buf, sizeof buf);
  CHECK_MSG(!strcmp(buf, "0.003"), "%s", buf);
  cd_ticks_make(NAN, 1, 5, &t); /* non-finite data still gives an axis */
  CHECK(isfinite(t.lo) && isfinite(t.hi) && t.hi > t.lo);
}

/* Red share of a pixel (B,G,R,X bytes of cairo RGB24). */
static int reddish(const unsigned char *p) { return p[2] > 150 && p[1] < 120 && p[0] < 120; }

TEST(chart_known_curve_at_mapped_pixels) {
  enum { N = 501 };
  double x[N], y[N];
  for (int i = 0; i < N; i++) x[i] = 10.0 * i / (N - 1), y[i] = 3 * sin(x[i]) + 0.5 * x[i];
  cd_figure f;
  memset(&f, 0, sizeof f);
  snprintf(f.title, sizeof f.title, "known curve");
  f.rows = f.cols = 1;
  f.npanel = 1;
  snprintf(f.p[0].xlabel, sizeof f.p[0].xlabel, "x [m]");
  snprintf(f.p[0].ylabel, sizeof f.p[0].ylabel, "y [m]");
  f.p[0].count = 1;
  /* no label: no legend, whose red sample line would share columns */
  cd_series one = {x, y, N, 1, 1, 1.0, {0.9, 0.0, 0.0}, 0, ""};
  f.s = &one;
  f.ns = 1;
  int W = 900, H = 600;
  cairo_surface_t *s = cairo_image_surface_create(CAIRO_FORMAT_RGB24, W, H);
  cairo_t *cr = cairo_create(s);
  cd_panel_map map;
  CHECK(cd_chart_draw(cr, &f, W, H, &map) == 0);
  cairo_destroy(cr);
  cairo_surface_flush(s);
  const unsigned char *d = cairo_image_surface_get_data(s);
  int stride = cairo_image_surface_get_stride(s);
  CHECK(map.xt.lo == 0 && map.xt.hi == 10); /* time-like x axis ends at the data */
  double ymin = INFINITY, ymax = -INFINITY;
  for (int i = 0; i < N; i++) ymin = fmin(ymin, y[i]), ymax = fmax(ymax, y[i]);
  CHECK(map.yt.lo <= ymin && map.yt.hi >= ymax);
  /* at x values along the curve, the red pixels of the column lie around
   * the mapped y (the 1.7 px line is drawn centred on the path) */
  static const double xs[] = {0.7, 2.2, 3.9, 5.0, 6.3, 8.8, 9.6};
  for (size_t k = 0; k < sizeof xs / sizeof xs[0]; k++) {
    double xv = xs[k], yv = 3 * sin(xv) + 0.5 * xv;
    double px = map.x0 + (xv - map.xt.lo) / (map.xt.hi - map.xt.lo) * map.w;
    double py = map.y0 + map.h - (yv - map.yt.lo) / (map.yt.hi - map.yt.lo) * map.h;
    int col = (int)floor(px);
    double slope = fabs(3 * cos(xv) + 0.5) * (map.h / (map.yt.hi - map.yt.lo)) / (map.w / 10);
    double sum = 0, n = 0;
    for (int row = (int)map.y0; row < (int)(map.y0 + map.h); row++)
      if (reddish(d + (size_t)row * stride + 4 * col)) sum += row + 0.5, n++;
    /* a 1.7 px line crossing a column at slope s covers about
     * 1.7 sqrt(1 + s^2) + s px of it: at most ~6 px here (s < 2.5) */
    CHECK_MSG(n >= 1 && n <= 1.7 * sqrt(1 + slope * slope) + slope + 2, "x %g: %g red pixels", xv,
              n);
    /* 1 px for the line's own rasterisation, plus half the slope in px per
     * px: the column is sampled at its centre, up to 0.5 px from px */
    if (n > 0) CHECK_NEAR(sum / n, py, 1.0 + 0.5 * slope);
    /* and nothing red a few pixels away from the line */
    int far_up = (int)floor(py) - 10, far_down = (int)floor(py) + 10;
    if (far_up > map.y0) CHECK(!reddish(d + (size_t)far_up * stride + 4 * col));
    if (far_down < map.y0 + map.h) CHECK(!reddish(d + (size_t)far_down * stride + 4 * col));
  }
  cairo_surface_destroy(s);
}

TEST(chart_colours_match_the_3d_paths) {
  const fx_run *run = fx_reference_run();
  if (!run) return;
  const cd_spec *sp = cd_model_spec(run->m);
  const cd_result *res = &run->res;
  cd_figure f;
  double *scratch;
  CHECK(cd_figure_build(&f, "z", &sp, &res, NULL, 1, &scratch) == 0);
  free(scratch);
  cd_scene s;
  cd_scene_init(&s);
  cd_run_view v = {sp, res, fx_frames, sp, NULL, 0};
  CHECK(cd_scene_build_run(&s, &v, "trajectory", 640, 480, "iso") == 0);
  int k = 0;
  for (int i = 0; i < s.nsh; i++) {
    if (s.sh[i].kind != CD_SH_POLYLINE) continue;
    CHECK(k < f.ns);
    if (k >= f.ns) break;
    CHECK(!strcmp(f.s[k].label, sp->point[k].name));
    for (int c = 0; c < 3; c++)
      CHECK_NEAR(s.sh[i].color[c], f.s[k].color[c], 1e-6); /* float vs double */
    k++;
  }
  CHECK(k == sp->npoint);
  cd_scene_free(&s);
  cd_figure_free(&f);
}

TEST(chart_names_codes_and_vector_formats) {
  const fx_run *run = fx_reference_run();
  if (!run) return;
  unsigned char *out = NULL;
  size_t len = 0;
  cd_render_opts small = {63, 400, NULL}, big = {1200, 4097, NULL}, ok = {800, 500, NULL};
  CHECK(cd_render_png(NULL, run->m, &run->res, "nothing", NULL, &out, &len) == CD_RENDER_EUNKNOWN);
  CHECK(cd_render_png(NULL, run->m, &run->res, "z", &small, &out, &len) == CD_RENDER_ESIZE);
  CHECK(cd_render_png(NULL, run->m, &run->res, "z", &big, &out, &len) == CD_RENDER_ESIZE);
  CHECK(cd_render_png(NULL, run->m, &run->res, "initial", NULL, &out, &len) == CD_RENDER_EFAIL);
  cd_render_opts badview = {0, 0, "oblique"};
  CHECK(cd_render_png(NULL, run->m, &run->res, "final", &badview, &out, &len) ==
        CD_RENDER_EUNKNOWN);
  CHECK(cd_render_chart_vector(run->m, &run->res, "initial", "svg", NULL, &out, &len) ==
        CD_RENDER_EUNKNOWN);
  CHECK(cd_render_chart_vector(run->m, &run->res, "z", "eps", NULL, &out, &len) ==
        CD_RENDER_EUNKNOWN);
  CHECK(out == NULL && len == 0);
  /* SVG and PDF: the right magic, and the same bytes twice */
  static const char *fmt[2] = {"svg", "pdf"};
  for (int i = 0; i < 2; i++) {
    unsigned char *a = NULL, *b = NULL;
    size_t la = 0, lb = 0;
    CHECK(cd_render_chart_vector(run->m, &run->res, "supports", fmt[i], &ok, &a, &la) == 0);
    CHECK(cd_render_chart_vector(run->m, &run->res, "supports", fmt[i], &ok, &b, &lb) == 0);
    CHECK(a && b && la == lb && !memcmp(a, b, la));
    if (a) {
      CHECK(i == 0 ? (strstr((const char *)a, "<svg") != NULL || la < 5) : !memcmp(a, "%PDF", 4));
      char file[32];
      snprintf(file, sizeof file, "supports.%s", fmt[i]);
      fx_write(file, a, la);
    }
    free(a);
    free(b);
  }
}

TEST(chart_compare_runs) {
  const fx_run *flex = fx_reference_run(), *rigid = fx_rigid_run();
  CHECK(flex && rigid);
  if (!flex || !rigid) return;
  const cd_model *models[2] = {flex->m, rigid->m};
  const cd_result *results[2] = {&flex->res, &rigid->res};
  const char *labels[2] = {"flexible supports", "rigid supports"};
  static const char *names[3] = {"z", "drives", "base"};
  for (int i = 0; i < 3; i++) {
    unsigned char *png = NULL, *rgb = NULL;
    size_t len;
    int rc = cd_render_compare_png(NULL, models, results, labels, 2, names[i], NULL, &png, &len);
    CHECK_MSG(rc == 0, "%s: %d", names[i], rc);
    if (rc) continue;
    char file[48];
    snprintf(file, sizeof file, "compare-%s.png", names[i]);
    fx_write(file, png, len);
    int w, h;
    CHECK(fx_png_decode(png, len, &rgb, &w, &h) == 0 && w == 1200 && h == 800);
    free(rgb);
    free(png);
  }
  /* the overlay draws both runs: one series per run and point, dashed for
   * the second run */
  const cd_spec *specs[2] = {cd_model_spec(flex->m), cd_model_spec(rigid->m)};
  cd_figure f;
  double *scratch;
  CHECK(cd_figure_build(&f, "z", specs, results, labels, 2, &scratch) == 0);
  free(scratch);
  CHECK(f.ns == 2 * flex->res.npoint && f.nruns == 2);
  CHECK(f.s[0].dash == 0 && f.s[f.ns - 1].dash == 1);
  unsigned char *png = NULL;
  size_t len;
  CHECK(cd_render_compare_png(NULL, models, results, labels, 2, "trajectory", NULL, &png, &len) ==
        CD_RENDER_EUNKNOWN);
  CHECK(cd_render_compare_png(NULL, models, results, labels, 9, "z", NULL, &png, &len) ==
        CD_RENDER_EUNKNOWN);
  cd_figure_free(&f);
}
