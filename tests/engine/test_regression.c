/* The engine against its own earlier results: every crane under
 * tests/engine/regression/ (the reference crane, rigid, small angles, the
 * load at P1, HHT, unilateral supports that lift off, and random chains of
 * tests/integration/random_cranes.py with prismatic joints, table drives,
 * joint springs, "given" starts) was run once by the engine before the
 * speed work of issue 14 and its tracked points, drive and support forces,
 * energies and step peaks written to NAME.expected with %.17g. A faster
 * engine must give the same trajectory:
 *   - every tracked point within 1e-9 m (1e-6 mm);
 *   - every drive and support force within 1e-9 relative of its recorded
 *     value, or of 1e-3 of the series' peak where it is smaller (a force
 *     crossing zero cannot keep 1e-9 of its own value: the Newmark
 *     iteration stops at tol, so two correct engines differ by round-off
 *     of the order of 1e-13 of the peak);
 *   - the energies within 1e-9 of the run's energy scale, the step peaks
 *     of the drives and supports within 1e-9 relative, the tipping figures
 *     within 1e-9, the lift-off events at the same step times.
 * CD_REGRESSION_WRITE=1 build/tests/test_engine regression rewrites the
 * data from the engine as it is (only for a deliberate change of the
 * physics, never to make this test pass). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "util.h"

#define DIR "tests/engine/regression/"

static const char *const cranes[] = {"reference", "rigid",     "small",     "load-p1",
                                     "hht",       "tipping",   "random-00", "random-02",
                                     "random-03", "random-05", "random-06", "random-12",
                                     "random-13", "random-19", "random-23"};

/* About 50 rows per crane, always the first and the last sample. */
static int row_stride(int n) { return (n + 49) / 50; }

static int rows_of(int n) { return (n - 1 + row_stride(n) - 1) / row_stride(n) + 1; }

static int row_sample(int n, int i) {
  const int j = i * row_stride(n);
  return j < n ? j : n - 1;
}

/* The values of sample j: t, points, drive forces, SDE forces, energies. */
static int sample_values(const cd_result *r, int j, double *v) {
  int w = 0;
  v[w++] = r->t[j];
  for (int k = 0; k < 3 * r->npoint; k++) v[w++] = r->points[(size_t)j * 3 * r->npoint + k];
  for (int k = 0; k < r->ndrive; k++) v[w++] = r->P[(size_t)j * r->ndrive + k];
  for (int k = 0; k < 3 * r->nsde; k++) v[w++] = r->sde[(size_t)j * 3 * r->nsde + k];
  for (int k = 0; k < CD_NENERGY; k++) v[w++] = r->energy[(size_t)j * CD_NENERGY + k];
  return w;
}

/* The summary values: step peaks of the drives, step ranges of the SDE
 * slots (min, max; +-inf for an absent element), tipping figures, events. */
static int summary_values(const cd_result *r, double *v) {
  const cd_summary *s = &r->summary;
  int w = 0;
  for (int k = 0; k < r->ndrive; k++) v[w++] = s->drive_step[k].peak;
  for (int k = 0; k < r->nsde; k++)
    for (int a = 0; a < 3; a++) v[w++] = s->sde_step[k][a].min, v[w++] = s->sde_step[k][a].max;
  v[w++] = s->min_load_share;
  v[w++] = s->tipping_ratio;
  v[w++] = r->nevent;
  for (int e = 0; e < r->nevent; e++) v[w++] = r->event[e].t;
  return w;
}

static int run(const char *name, cd_model **m, cd_result *r) {
  char path[256];
  snprintf(path, sizeof path, DIR "%s.json", name);
  char *json = tu_read_file(path, NULL);
  CHECK_MSG(json != NULL, "cannot read %s", path);
  if (!json) return -1;
  *m = tu_model_from_json(json);
  free(json);
  if (!*m) return -1;
  cd_data *d = cd_data_new(*m);
  const cd_status st = cd_simulate(*m, d, r, NULL);
  cd_data_free(d);
  CHECK_MSG(st == CD_OK, "%s: %s", name, r->failure.message);
  return st == CD_OK ? 0 : -1;
}

static void write_expected(const char *name, const cd_result *r) {
  char path[256];
  snprintf(path, sizeof path, DIR "%s.expected", name);
  FILE *f = fopen(path, "w");
  CHECK(f != NULL);
  if (!f) return;
  double *v = malloc(sizeof(double) * (1 + 3 * r->npoint + r->ndrive + 3 * r->nsde + CD_NENERGY +
                                       r->ndrive + 6 * r->nsde + 3 + r->nevent));
  fprintf(f, "%d %d %d %d %d\n", r->n, r->npoint, r->ndrive, r->nsde, rows_of(r->n));
  for (int i = 0; i < rows_of(r->n); i++) {
    const int j = row_sample(r->n, i), w = sample_values(r, j, v);
    fprintf(f, "%d", j);
    for (int k = 0; k < w; k++) fprintf(f, " %.17g", v[k]);
    fputc('\n', f);
  }
  const int w = summary_values(r, v);
  fprintf(f, "%d", w);
  for (int k = 0; k < w; k++) fprintf(f, " %.17g", v[k]);
  fputc('\n', f);
  free(v);
  CHECK(fclose(f) == 0);
}

/* Largest deviations of one crane, for the report line. */
typedef struct {
  double point, force, energy, summary;
  int bad;
} deviation;

static void check_expected(const char *name, const cd_result *r, deviation *dv) {
  char path[256];
  snprintf(path, sizeof path, DIR "%s.expected", name);
  char *text = tu_read_file(path, NULL);
  CHECK_MSG(text != NULL, "cannot read %s", path);
  if (!text) return;
  char *p = text;
  const int n = (int)strtol(p, &p, 10), np = (int)strtol(p, &p, 10);
  const int nd = (int)strtol(p, &p, 10), ns = (int)strtol(p, &p, 10);
  const int rows = (int)strtol(p, &p, 10);
  CHECK_MSG(n == r->n && np == r->npoint && nd == r->ndrive && ns == r->nsde, "%s: shape", name);
  if (!(n == r->n && np == r->npoint && nd == r->ndrive && ns == r->nsde)) {
    free(text);
    return;
  }
  const int w = 1 + 3 * np + nd + 3 * ns + CD_NENERGY;
  double *ref = calloc((size_t)rows * w, sizeof(double)), *v = calloc(w, sizeof(double));
  int *js = malloc(sizeof(int) * rows);
  for (int i = 0; i < rows; i++) {
    js[i] = (int)strtol(p, &p, 10);
    for (int k = 0; k < w; k++) ref[(size_t)i * w + k] = strtod(p, &p);
  }
  /* peaks of each force series over the recorded rows (the floor of its
   * relative tolerance) */
  const int f0 = 1 + 3 * np, f1 = f0 + nd + 3 * ns;
  double *peak = calloc(w, sizeof(double));
  for (int i = 0; i < rows; i++)
    for (int k = f0; k < f1; k++) peak[k] = fmax(peak[k], fabs(ref[(size_t)i * w + k]));
  const double escale = r->summary.energy_scale;
  for (int i = 0; i < rows; i++) {
    const double *x0 = ref + (size_t)i * w;
    CHECK_MSG(js[i] < r->n, "%s: sample %d", name, js[i]);
    if (js[i] >= r->n) break;
    sample_values(r, js[i], v);
    /* the sample's time: the same multiple of output_dt; it may sit one
     * ulp away since times are the doubles nearest their decimals
     * (simulate.c's step_time), which 4e-15 s (4 ulp at 12 s) covers */
    CHECK_MSG(fabs(v[0] - x0[0]) <= 4e-15, "%s: sample %d at t = %.17g, recorded %.17g", name,
              js[i], v[0], x0[0]);
    for (int k = 1; k < f0; k++) {
      const double e = fabs(v[k] - x0[k]);
      dv->point = fmax(dv->point, e);
      if (!(e <= 1e-9)) {
        dv->bad++;
        CHECK_MSG(0, "%s: t = %g, point value %d: %.17g, recorded %.17g", name, v[0], k - 1, v[k],
                  x0[k]);
      }
    }
    for (int k = f0; k < f1; k++) {
      const double e = fabs(v[k] - x0[k]) / fmax(fabs(x0[k]), 1e-3 * peak[k]);
      if (peak[k] == 0 && v[k] == 0) continue;
      dv->force = fmax(dv->force, e);
      if (!(e <= 1e-9)) {
        dv->bad++;
        CHECK_MSG(0, "%s: t = %g, force %d: %.17g, recorded %.17g", name, v[0], k - f0, v[k],
                  x0[k]);
      }
    }
    for (int k = f1; k < w; k++) {
      const double e = fabs(v[k] - x0[k]) / fmax(escale, 1e-300);
      dv->energy = fmax(dv->energy, e);
      if (!(e <= 1e-9)) {
        dv->bad++;
        CHECK_MSG(0, "%s: t = %g, energy %d: %.17g, recorded %.17g", name, v[0], k - f1, v[k],
                  x0[k]);
      }
    }
  }
  /* the summary */
  const int ws = (int)strtol(p, &p, 10);
  double *s0 = malloc(sizeof(double) * (ws > 0 ? ws : 1));
  for (int k = 0; k < ws; k++) s0[k] = strtod(p, &p);
  double *s = malloc(sizeof(double) * (nd + 6 * ns + 3 + r->nevent));
  const int wn = summary_values(r, s);
  CHECK_MSG(wn == ws, "%s: %d summary values (events %d), recorded %d", name, wn, r->nevent, ws);
  for (int k = 0; k < wn && k < ws; k++) {
    const int tipping = k >= nd + 6 * ns;
    double e;
    if (isinf(s0[k]) || s[k] == s0[k])
      e = s[k] == s0[k] ? 0 : INFINITY;
    else
      e = fabs(s[k] - s0[k]) / (tipping ? 1 : fabs(s0[k]));
    /* events: the same step end, to the rounding of the time grid */
    const double tolk = k >= nd + 6 * ns + 3 ? 1e-12 : 1e-9;
    dv->summary = fmax(dv->summary, e);
    if (!(e <= tolk)) {
      dv->bad++;
      CHECK_MSG(0, "%s: summary value %d: %.17g, recorded %.17g", name, k, s[k], s0[k]);
    }
  }
  free(s);
  free(s0);
  free(peak);
  free(js);
  free(v);
  free(ref);
  free(text);
}

TEST(regression_trajectories_as_recorded) {
  const int write = getenv("CD_REGRESSION_WRITE") != NULL;
  for (size_t c = 0; c < sizeof cranes / sizeof *cranes; c++) {
    cd_model *m = NULL;
    cd_result r;
    memset(&r, 0, sizeof r);
    if (run(cranes[c], &m, &r) == 0) {
      if (write) {
        write_expected(cranes[c], &r);
        printf("    %-10s written (%d samples, %ld steps)\n", cranes[c], r.n, r.summary.steps);
      } else {
        deviation dv = {0};
        check_expected(cranes[c], &r, &dv);
        printf("    %-10s points %.1e m, forces %.1e, energies %.1e, summary %.1e%s\n", cranes[c],
               dv.point, dv.force, dv.energy, dv.summary, dv.bad ? "  DIFFERENT" : "");
      }
    }
    cd_result_free(&r);
    cd_model_free(m);
  }
}
