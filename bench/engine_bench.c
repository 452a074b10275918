/* Benchmark of the engine's time-step loop: the reference crane and its
 * "support": "rigid" and "angles": "small" variants, each run several times;
 * prints the median engine time (summary.engine_ms, wall clock), its
 * minimum, the median CPU time of cd_simulate (this thread only, robust on a
 * busy machine), microseconds per step (from the median engine time) and
 * mean Newmark iterations per step. With --dump DIR it writes each
 * variant's tracked points and drive forces (%.17g) to DIR; with --check DIR
 * it compares them against such a dump: points within 1e-9 m, drive forces
 * within 1e-9 of their value (see check_variant). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cdutil.h"
#include "cranedyn.h"

enum { NVARIANT = 3 };
static const char *const variant_name[NVARIANT] = {"reference", "rigid", "small"};

/* Model of variant v of the spec text: 0 as given, 1 rigid base, 2 small
 * base angles. NULL (with the errors printed) if the spec is invalid. */
static cd_model *variant_model(const char *json, size_t len, int v) {
  cd_spec s;
  cd_errors err;
  cd_errors_init(&err);
  cd_status st = cd_spec_parse(json, len, NULL, &s, &err);
  for (int i = 0; i < err.n; i++) fprintf(stderr, "spec: %s: %s\n", err.e[i].path, err.e[i].rule);
  cd_model *m = NULL;
  if (st == CD_OK) {
    if (v == 1) s.support = CD_SUPPORT_RIGID;
    if (v == 2) s.angles = CD_ANGLES_SMALL;
    m = cd_model_new(&s, &err);
    cd_spec_free(&s);
  }
  cd_errors_free(&err);
  return m;
}

/* CPU time of this thread, ms (not counting time the machine gave to
 * other processes, unlike engine_ms). */
static double cpu_ms(void) {
  struct timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

static int cmp_double(const void *a, const void *b) {
  const double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Values per sample in a dump: t, points, drive forces, SDE forces,
 * energies. */
static int row_width(const cd_result *r) {
  return 1 + 3 * r->npoint + r->ndrive + 3 * r->nsde + CD_NENERGY;
}

/* Writes the sample times, points, drive forces, SDE forces and energies of
 * r to path (%.17g). */
static int dump_result(const cd_result *r, const char *path) {
  FILE *f = fopen(path, "w");
  if (!f) return -1;
  fprintf(f, "%d %d %d %d\n", r->n, r->npoint, r->ndrive, r->nsde);
  for (int j = 0; j < r->n; j++) {
    fprintf(f, "%.17g", r->t[j]);
    for (int k = 0; k < r->npoint * 3; k++)
      fprintf(f, " %.17g", r->points[(size_t)j * r->npoint * 3 + k]);
    for (int k = 0; k < r->ndrive; k++) fprintf(f, " %.17g", r->P[(size_t)j * r->ndrive + k]);
    for (int k = 0; k < r->nsde * 3; k++) fprintf(f, " %.17g", r->sde[(size_t)j * r->nsde * 3 + k]);
    for (int k = 0; k < CD_NENERGY; k++)
      fprintf(f, " %.17g", r->energy[(size_t)j * CD_NENERGY + k]);
    fputc('\n', f);
  }
  return fclose(f);
}

/* Largest |x - x0| over a series of n samples of width w (x0 the dump's
 * rows, column c0 on) with stride sx in x, divided by max(|x0|, floor). */
static double max_dev(const double *x, int sx, const double *ref, int w, int c0, int n,
                      double floor) {
  double e = 0;
  for (int j = 0; j < n; j++) {
    const double x0 = ref[(size_t)j * w + c0];
    e = fmax(e, fabs(x[(size_t)j * sx] - x0) / fmax(fabs(x0), floor));
  }
  return e;
}

/* Largest |.| of column c0 of the dump. */
static double col_peak(const double *ref, int w, int c0, int n) {
  double p = 0;
  for (int j = 0; j < n; j++) p = fmax(p, fabs(ref[(size_t)j * w + c0]));
  return p;
}

/* Compares r against the dump at path. Required: every point coordinate
 * within 1e-9 m, every drive force within 1e-9 relative (of max(|P|, 1e-3
 * of the drive's peak), so that a zero crossing does not demand 1e-18 N).
 * Also printed: drive and SDE forces relative to their peak, energies
 * relative to summary.energy_scale. Returns 0 when within. */
static int check_variant(const cd_result *r, const char *path, const char *name) {
  size_t len;
  char *text = cd_read_file(path, &len);
  if (!text) {
    fprintf(stderr, "check: cannot read %s\n", path);
    return -1;
  }
  char *end;
  const int n = (int)strtol(text, &end, 10), np = (int)strtol(end, &end, 10);
  const int nd = (int)strtol(end, &end, 10), ns = (int)strtol(end, &end, 10);
  if (n != r->n || np != r->npoint || nd != r->ndrive || ns != r->nsde) {
    fprintf(stderr, "check %s: shape %d %d %d %d, dump has %d %d %d %d\n", name, r->n, r->npoint,
            r->ndrive, r->nsde, n, np, nd, ns);
    free(text);
    return -1;
  }
  const int w = row_width(r);
  double *ref = calloc((size_t)n * w, sizeof(double));
  for (long i = 0; i < (long)n * w; i++) ref[i] = strtod(end, &end);
  free(text);
  double dx = 0, dp = 0, dpk = 0, dsk = 0, de = 0;
  for (int k = 0; k < 3 * np; k++) {
    for (int j = 0; j < n; j++)
      dx = fmax(dx, fabs(r->points[(size_t)j * 3 * np + k] - ref[(size_t)j * w + 1 + k]));
  }
  for (int k = 0; k < nd; k++) {
    const int c = 1 + 3 * np + k;
    const double pk = col_peak(ref, w, c, n);
    dp = fmax(dp, max_dev(r->P + k, nd, ref, w, c, n, 1e-3 * pk));
    dpk = fmax(dpk, max_dev(r->P + k, nd, ref, w, c, n, pk));
  }
  for (int k = 0; k < 3 * ns; k++) {
    const int c = 1 + 3 * np + nd + k;
    const double pk = col_peak(ref, w, c, n);
    if (pk > 0) dsk = fmax(dsk, max_dev(r->sde + k, 3 * ns, ref, w, c, n, pk));
  }
  for (int k = 0; k < CD_NENERGY; k++)
    de = fmax(de, max_dev(r->energy + k, CD_NENERGY, ref, w, 1 + 3 * np + nd + 3 * ns + k, n,
                          r->summary.energy_scale));
  free(ref);
  const int ok = dx <= 1e-9 && dp <= 1e-9;
  printf("check %-9s points %.1e m, drives %.1e (%.1e of peak), sdes %.1e of peak, "
         "energies %.1e of scale: %s\n",
         name, dx, dp, dpk, dsk, de, ok ? "ok" : "DIFFERENT");
  return ok ? 0 : 1;
}

int main(int argc, char **argv) {
  const char *spec_path = "data/paper-crane.json", *dump = NULL, *check = NULL, *only = NULL;
  int runs = 15;
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--spec") && i + 1 < argc)
      spec_path = argv[++i];
    else if (!strcmp(argv[i], "--runs") && i + 1 < argc)
      runs = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--dump") && i + 1 < argc)
      dump = argv[++i];
    else if (!strcmp(argv[i], "--check") && i + 1 < argc)
      check = argv[++i];
    else if (!strcmp(argv[i], "--only") && i + 1 < argc)
      only = argv[++i];
    else {
      fprintf(stderr, "usage: engine_bench [--spec FILE] [--runs N] [--only VARIANT] [--dump DIR] "
                      "[--check DIR]\n");
      return 2;
    }
  }
  if (runs < 1) runs = 1;
  size_t len;
  char *json = cd_read_file(spec_path, &len);
  if (!json) {
    fprintf(stderr, "engine_bench: cannot read %s\n", spec_path);
    return 2;
  }
  int bad = 0;
  printf("%-10s %10s %8s %8s %8s %8s %6s\n", "variant", "engine_ms", "min_ms", "cpu_ms", "us/step",
         "iter", "steps");
  for (int v = 0; v < NVARIANT; v++) {
    if (only && strcmp(only, variant_name[v]) != 0) continue;
    cd_model *m = variant_model(json, len, v);
    if (!m) {
      bad = 1;
      continue;
    }
    double *ms = malloc(sizeof(double) * runs), *cpu = malloc(sizeof(double) * runs);
    cd_result r = {0};
    for (int k = 0; k < runs; k++) {
      cd_data *d = cd_data_new(m);
      const double c0 = cpu_ms();
      cd_status st = cd_simulate(m, d, &r, NULL);
      cpu[k] = cpu_ms() - c0;
      cd_data_free(d);
      if (st != CD_OK) {
        fprintf(stderr, "%s: %s\n", variant_name[v], r.failure.message);
        bad = 1;
      }
      ms[k] = r.summary.engine_ms;
      if (k + 1 < runs) cd_result_free(&r);
    }
    qsort(ms, runs, sizeof *ms, cmp_double);
    qsort(cpu, runs, sizeof *cpu, cmp_double);
    const double med = ms[runs / 2];
    printf("%-10s %10.2f %8.2f %8.2f %8.3f %8.3f %6ld\n", variant_name[v], med, ms[0],
           cpu[runs / 2], 1e3 * med / (r.summary.steps ? r.summary.steps : 1), r.summary.iter_mean,
           r.summary.steps);
    if (v == 0 && !only) {
      /* the result writer: a result holds tens of thousands of numbers */
      double wms[9];
      size_t wlen = 0;
      for (int k = 0; k < 9; k++) {
        const double c0 = cpu_ms();
        cd_json_opts jo = {.indent = 0, .with_series = 1};
        char *text = cd_result_json(m, &r, &jo, &wlen);
        wms[k] = cpu_ms() - c0;
        free(text);
      }
      qsort(wms, 9, sizeof *wms, cmp_double);
      printf("%-10s %10.2f %8.2f ms cpu to write the result JSON (%zu bytes)\n", "json", wms[4],
             wms[0], wlen);
    }
    char path[4096];
    if (dump) {
      snprintf(path, sizeof path, "%s/%s.txt", dump, variant_name[v]);
      if (dump_result(&r, path) != 0) fprintf(stderr, "cannot write %s\n", path), bad = 1;
    }
    if (check) {
      snprintf(path, sizeof path, "%s/%s.txt", check, variant_name[v]);
      if (check_variant(&r, path, variant_name[v]) != 0) bad = 1;
    }
    cd_result_free(&r);
    free(ms);
    free(cpu);
    cd_model_free(m);
  }
  free(json);
  return bad;
}
