/* Mode pictures and reports: the shape mapped onto the full pose, the mode
 * scene's scaling, the report document (numbering, rounding), the PDF and
 * HTML bytes of a run and of a study (content checks beside the poppler
 * checks of tests/integration/report_test.py). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cdrender.h"
#include "render/fixture.h"
#include "render_int.h"
#include "report_int.h"
#include "test.h"

/* Modes of a model at its initial equilibrium. 0 ok. */
static int modes_of(const cd_model *m, int *n, double *f, double *shapes, int *coord) {
  cd_data *d = cd_data_new(m);
  cd_failure fail = {0};
  cd_status st = d ? cd_modes(m, d, n, f, shapes, coord, &fail) : CD_ENOMEM;
  cd_data_free(d);
  return st == CD_OK ? 0 : -1;
}

static void frames_cb(const void *ctx, const double *q, double (*B)[12]) {
  cd_model_frames(ctx, q, B);
}
static void point_cb(const void *ctx, const double *q, int k, double r[3]) {
  cd_model_point(ctx, q, k, r);
}
static const char *name_cb(const void *ctx, int i) {
  (void)ctx;
  return i < 6 ? "base" : "link";
}

/* Does text hold s? */
static int has(const unsigned char *text, size_t len, const char *s) {
  const size_t n = strlen(s);
  for (size_t i = 0; i + n <= len; i++)
    if (!memcmp(text + i, s, n)) return 1;
  return 0;
}

TEST(mode_shape_maps_onto_the_full_pose) {
  const fx_run *flex = fx_reference_run(), *rigid = fx_rigid_run();
  CHECK(flex && rigid);
  if (!flex || !rigid) return;
  const fx_run *runs[2] = {flex, rigid};
  for (int v = 0; v < 2; v++) {
    const cd_model *m = runs[v]->m;
    int n = 0, coord[T_MAX_COORDS];
    double f[T_MAX_COORDS], sh[T_MAX_COORDS * T_MAX_COORDS], full[6 + T_MAX_LINKS];
    CHECK(modes_of(m, &n, f, sh, coord) == 0);
    const int nfull = cd_model_nfull(m), off = nfull - cd_model_ncoord(m);
    CHECK(off == (v == 0 ? 0 : 6)); /* a rigid base keeps its 6 slots */
    for (int k = 0; k < n; k++) {
      CHECK(cd_render_mode_shape_full(m, n, sh, coord, k, full) == 0);
      int set = 0;
      for (int i = 0; i < n; i++) {
        CHECK(full[coord[i] + off] == sh[n * i + k]);
        set++;
      }
      /* the drives (column, boom, arm, telescope: full 6..9) are locked */
      for (int i = 6; i < 10; i++) CHECK(full[i] == 0);
      if (v == 1)
        for (int i = 0; i < 6; i++) CHECK(full[i] == 0);
      CHECK(set == n);
    }
    CHECK(cd_render_mode_shape_full(m, n, sh, coord, n, full) == -1);
    CHECK(cd_render_mode_shape_full(m, n, sh, coord, -1, full) == -1);
  }
}

TEST(mode_scene_scales_to_a_visible_amplitude) {
  const fx_run *run = fx_reference_run();
  if (!run) return;
  const cd_model *m = run->m;
  const cd_spec *sp = cd_model_spec(m);
  int n = 0, coord[T_MAX_COORDS];
  double f[T_MAX_COORDS], sh[T_MAX_COORDS * T_MAX_COORDS], full[6 + T_MAX_LINKS];
  CHECK(modes_of(m, &n, f, sh, coord) == 0);
  cd_mode_view v = {sp, cd_model_nfull(m), frames_cb, point_cb, name_cb, m};
  cd_scene s;
  cd_scene_init(&s);
  for (int k = 0; k < 3 && k < n; k++) {
    cd_render_mode_shape_full(m, n, sh, coord, k, full);
    double scale = 0;
    CHECK(cd_scene_build_mode(&s, &v, run->res.q, full, f[k], k, 1280, 960, "iso", &scale) == 0);
    CHECK(scale > 0);
    /* no angle beyond the 0.5 rad cap (rounding of one product: 1e-12) */
    for (int i = 3; i < v.nfull; i++)
      if (i < 6 || sp->link[i - 5].joint == CD_JOINT_REVOLUTE)
        CHECK(fabs(scale * full[i]) <= 0.5 + 1e-12);
    int ghost = 0, solid = 0;
    for (int i = 0; i < s.nsh; i++)
      if (s.sh[i].part != CD_PART_GROUND) s.sh[i].color[3] < 1 ? ghost++ : solid++;
    CHECK(ghost > 0 && solid > 0 && ghost == solid); /* the same crane twice */
    /* the deformed crane moves by a visible share of its size: more than
     * 1% and less than the 12% aimed at plus the non-linear part (x2) */
    double q[6 + T_MAX_LINKS], B0[T_MAX_LINKS][12], B1[T_MAX_LINKS][12], big = 0;
    for (int i = 0; i < v.nfull; i++) q[i] = run->res.q[i] + scale * full[i];
    cd_model_frames(m, run->res.q, B0);
    cd_model_frames(m, q, B1);
    for (int p = 0; p < sp->nlink; p++) {
      double d2 = 0;
      for (int i = 0; i < 3; i++) d2 += pow(B1[p][4 * i + 3] - B0[p][4 * i + 3], 2);
      big = fmax(big, sqrt(d2));
    }
    for (int p = 0; p < sp->npoint; p++) { /* a swinging grab moves its points, not its origin */
      double a[3], b[3];
      cd_model_point(m, run->res.q, p, a);
      cd_model_point(m, q, p, b);
      big = fmax(big, sqrt(pow(a[0] - b[0], 2) + pow(a[1] - b[1], 2) + pow(a[2] - b[2], 2)));
    }
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    cd_scene_bounds(&s, lo, hi);
    const double size = fmax(hi[0] - lo[0], fmax(hi[1] - lo[1], hi[2] - lo[2]));
    CHECK_MSG(big > 0.01 * size && big < 0.24 * size, "mode %d moves %g of %g", k + 1, big, size);
    CHECK(strstr(s.title, "Mode") && strstr(s.title, "Hz"));
  }
  double zero[6 + T_MAX_LINKS] = {0}, bad[6 + T_MAX_LINKS];
  CHECK(cd_scene_build_mode(&s, &v, run->res.q, zero, f[0], 0, 640, 480, "iso", NULL) == -3);
  memcpy(bad, run->res.q, sizeof(double) * (size_t)v.nfull);
  bad[7] = NAN;
  CHECK(cd_scene_build_mode(&s, &v, bad, full, f[0], 0, 640, 480, "iso", NULL) == -3);
  CHECK(cd_scene_build_mode(&s, &v, run->res.q, full, f[0], 0, 640, 480, "sideways", NULL) == -1);
  cd_scene_free(&s);
}

TEST(mode_png_decodes_and_modes_differ) {
  const fx_run *run = fx_reference_run();
  if (!run) return;
  cd_renderer *r = cd_render_new();
  CHECK(r != NULL);
  if (!r) return;
  int n = 0, coord[T_MAX_COORDS];
  double f[T_MAX_COORDS], sh[T_MAX_COORDS * T_MAX_COORDS], full[6 + T_MAX_LINKS];
  CHECK(modes_of(run->m, &n, f, sh, coord) == 0);
  unsigned char *png[2] = {NULL, NULL};
  size_t len[2] = {0, 0};
  for (int k = 0; k < 2; k++) {
    cd_render_mode_shape_full(run->m, n, sh, coord, k, full);
    CHECK(cd_render_mode_png(r, run->m, run->res.q, full, f[k], k, NULL, &png[k], &len[k]) == 0);
    unsigned char *rgb = NULL;
    int w = 0, h = 0;
    CHECK(png[k] && fx_png_decode(png[k], len[k], &rgb, &w, &h) == 0 && w == 1280 && h == 960);
    free(rgb);
  }
  if (png[0]) fx_write("mode1.png", png[0], len[0]);
  CHECK(len[0] != len[1] || memcmp(png[0], png[1], len[0]));
  free(png[0]);
  free(png[1]);
  cd_render_opts small = {32, 32, NULL}, view = {0, 0, "diagonal"};
  unsigned char *p = NULL;
  size_t l;
  CHECK(cd_render_mode_png(r, run->m, run->res.q, full, f[0], 0, &small, &p, &l) ==
        CD_RENDER_ESIZE);
  CHECK(cd_render_mode_png(r, run->m, run->res.q, full, f[0], 0, &view, &p, &l) ==
        CD_RENDER_EUNKNOWN);
  CHECK(cd_render_mode_png(NULL, run->m, run->res.q, full, f[0], 0, NULL, &p, &l) ==
        CD_RENDER_EFAIL);
  CHECK(p == NULL);
  cd_render_free(r);
}

TEST(report_numbers_round_as_stated) {
  char b[RD_NUM];
  CHECK(!strcmp(rdoc_kn(b, 95379.51940378091), "95.380"));
  CHECK(!strcmp(rdoc_kn(b, -7350.905311629161), "-7.351"));
  CHECK(!strcmp(rdoc_kn(b, -0.4), "0.000")); /* no "-0.000" */
  CHECK(!strcmp(rdoc_kn(b, NAN), "-"));
  CHECK(!strcmp(rdoc_f3(b, 0.41000000000000003), "0.410"));
  CHECK(!strcmp(rdoc_g4(b, 500000.0), "5.000e+05"));
  CHECK(!strcmp(rdoc_g4(b, 0.25), "0.25"));
  CHECK(!strcmp(rdoc_g4(b, 0), "0"));
}

TEST(report_document_numbers_headings_tables_figures) {
  rdoc d;
  rdoc_init(&d);
  rdoc_heading(&d, 1, "Model");
  rdoc_heading(&d, 2, "Links");
  rdoc_heading(&d, 2, "Loads");
  rdoc_heading(&d, 1, "Forces");
  rdoc_heading(&d, 2, "Drives");
  rdoc_table(&d, "lr", "First");
  rdoc_cell(&d, "a");
  rdoc_cell(&d, "%d", 1);
  rdoc_table(&d, "lrr", "Second");
  unsigned char *junk = malloc(8);
  memcpy(junk, "notapng", 8);
  rdoc_figure(&d, junk, 8, 0.5, "refused"); /* not a PNG: dropped, freed */
  CHECK(!d.oom);
  CHECK(d.n == 7);
  CHECK(!strcmp(d.b[0].text, "1  Model") && !strcmp(d.b[2].text, "1.2  Loads"));
  CHECK(!strcmp(d.b[4].text, "2.1  Drives"));
  CHECK(!strcmp(d.b[5].text, "Table 1: First") && d.b[5].ncell == 2 && d.b[5].align[1] == 'r');
  CHECK(!strcmp(d.b[6].text, "Table 2: Second") && d.b[6].ncol == 3);
  CHECK(d.nfig == 0);
  rdoc_free(&d);
}

TEST(report_pdf_and_html_of_a_run_without_renderer) {
  const fx_run *run = fx_reference_run();
  if (!run) return;
  unsigned char *pdf = NULL, *html = NULL;
  size_t plen = 0, hlen = 0;
  CHECK(cd_report_pdf(NULL, run->m, &run->res, NULL, NULL, &pdf, &plen) == 0);
  CHECK(pdf && plen > 1000 && !memcmp(pdf, "%PDF-", 5) && has(pdf + plen - 16, 16, "%%EOF"));
  CHECK(cd_report_html(NULL, run->m, &run->res, NULL, NULL, &html, &hlen) == 0);
  CHECK(html && !memcmp(html, "<!DOCTYPE html>", 15) && has(html, hlen, "</html>"));
  const cd_spec *s = cd_model_spec(run->m);
  CHECK(has(html, hlen, s->hash_hex));
  CHECK(has(html, hlen, "left out: no 3D renderer"));
  CHECK(!has(html, hlen, "<script") && !has(html, hlen, "http://") && !has(html, hlen, "https://"));
  CHECK(!has(html, hlen, "Natural frequencies")); /* modes not given */
  /* the boom's peak as the summary has it, rounded to 1 N m */
  char b[RD_NUM];
  rdoc_kn(b, run->res.summary.drive[1].peak);
  CHECK(has(html, hlen, b));
  free(pdf);
  free(html);
  /* a result that is not of this model */
  cd_result bad = run->res;
  bad.nfull = 3;
  CHECK(cd_report_pdf(NULL, run->m, &bad, NULL, NULL, &pdf, &plen) == CD_RENDER_EFAIL && !pdf);
}

TEST(report_lists_tipping_warning_events_and_modes_failure) {
  const fx_run *run = fx_reference_run();
  if (!run) return;
  cd_result r = run->res; /* shares the series; not freed here */
  r.summary.tipping_flag = 1;
  cd_event ev[2] = {{1.2345, 2, 2, 1}, {1.5, 2, 2, 0}}; /* its own, not the run's */
  r.nevent = r.max_events = 2;
  r.event = ev;
  r.nevent_dropped = 7;
  cd_report_modes md = {.status = CD_EEQUIL, .message = "no stable equilibrium"};
  unsigned char *html = NULL;
  size_t n = 0;
  CHECK(cd_report_html(NULL, run->m, &r, &md, NULL, &html, &n) == 0);
  CHECK(has(html, n, "class=\"warn\">WARNING"));
  /* 1.2345 is not exact in binary: printf rounds the double it is */
  char t[RD_NUM], row[160];
  snprintf(row, sizeof row, "<td class=\"r\">%s</td><td>E3</td><td>z</td><td>lift-off</td>",
           rdoc_f3(t, 1.2345));
  CHECK_MSG(has(html, n, row), "%s", row);
  CHECK(has(html, n, "touch-down"));
  CHECK(has(html, n, "7 further events are not listed."));
  snprintf(row, sizeof row, "could not be computed (%s)", cd_status_name(CD_EEQUIL));
  CHECK_MSG(has(html, n, row), "%s", row);
  CHECK(has(html, n, "no stable equilibrium"));
  free(html);
}

TEST(report_of_a_study_has_every_variant) {
  const fx_run *run = fx_reference_run(), *rigid = fx_rigid_run();
  if (!run || !rigid) return;
  const char *json = "{\"name\": \"unit study\", \"base\": \"reference\", \"vary\": ["
                     "{\"path\": \"loads[0].mass\", \"values\": [100, 300, 500]}]}";
  cd_study st;
  cd_errors err;
  cd_errors_init(&err);
  CHECK(cd_study_parse(json, strlen(json), NULL, &st, &err) == CD_OK);
  cd_errors_free(&err);
  if (st.nvariant != 3) return;
  /* the reference run stands in for variants 1 and 3, variant 2 failed */
  cd_study_item items[3] = {
      {.m = run->m, .r = &run->res, .status = CD_OK, .message = ""},
      {.m = NULL, .r = NULL, .status = CD_ENAN, .message = "went non-finite at t = 1"},
      {.m = run->m, .r = &run->res, .status = CD_OK, .message = ""}};
  cd_study_item twins[8];
  for (int t = 0; t < 8; t++)
    twins[t] = (cd_study_item){.m = rigid->m, .r = &rigid->res, .status = CD_OK, .message = ""};
  unsigned char *html = NULL, *pdf = NULL;
  size_t n = 0, pn = 0;
  CHECK(st.ntwin <= 8);
  CHECK(cd_report_study_html(NULL, &st, items, twins, NULL, &html, &n) == 0);
  for (int i = 0; i < 3; i++) CHECK_MSG(has(html, n, st.v[i].label), "label %s", st.v[i].label);
  char failed[96];
  snprintf(failed, sizeof failed, "%s: went non-finite at t = 1", cd_status_name(CD_ENAN));
  CHECK_MSG(has(html, n, failed), "%s", failed);
  char b[RD_NUM], want[64];
  rdoc_kn(b, run->res.summary.drive[1].peak);
  CHECK(has(html, n, b));
  const double dev = cd_result_deviation(&run->res, &rigid->res, NULL);
  snprintf(want, sizeof want, "%.2f", dev * 1000);
  CHECK_MSG(dev > 0 && has(html, n, want), "deviation %s", want);
  CHECK(has(html, n, "data:image/png;base64,")); /* overlays need no renderer */
  CHECK(cd_report_study_pdf(NULL, &st, items, twins, NULL, &pdf, &pn) == 0);
  CHECK(pdf && !memcmp(pdf, "%PDF-", 5));
  free(html);
  free(pdf);
  cd_study_free(&st);
}
