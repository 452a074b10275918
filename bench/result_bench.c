/* Benchmark of the result writer: the number writer alone (ns a number on
 * values of a result's size, against snprintf "%.17g"), the reference
 * crane's result as JSON and CSV and the CSV made from the JSON (bytes and
 * the median time of repeated writes; thread CPU time); and the spec
 * reader (the reference spec, and one object of 100,000 and 200,000 keys:
 * linear). Usage: result_bench [repeats, default 21] */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cranedyn.h"
#include "numfmt.h"

/* CPU time of this thread, ms (robust on a busy machine). */
static double now_ms(void) {
  struct timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static double median(double *v, int n) {
  qsort(v, (size_t)n, sizeof *v, cmp_double);
  return v[n / 2];
}

int main(int argc, char **argv) {
  int reps = argc > 1 ? atoi(argv[1]) : 21;
  if (reps < 1 || reps > 1000) reps = 21;
  /* the number writer: 200,000 values uniform in a few decades */
  enum { N = 200000 };
  double *v = malloc(N * sizeof *v), *ta = malloc((size_t)reps * sizeof *ta),
         *tb = malloc((size_t)reps * sizeof *tb);
  uint64_t s = 777;
  for (int i = 0; i < N; i++) {
    s ^= s << 13, s ^= s >> 7, s ^= s << 17;
    v[i] = ((double)(s >> 11) / 9007199254740992.0 - 0.5) * pow(10, (int)(s % 9) - 4);
  }
  char b[64];
  size_t chars = 0, chars17 = 0;
  for (int r = 0; r < reps; r++) {
    double t0 = now_ms();
    size_t c = 0;
    for (int i = 0; i < N; i++) c += (size_t)cd_fmt_double(b, v[i]);
    double t1 = now_ms();
    size_t c17 = 0;
    for (int i = 0; i < N; i++) c17 += (size_t)snprintf(b, sizeof b, "%.17g", v[i]);
    ta[r] = (t1 - t0) * 1e6 / N;
    tb[r] = (now_ms() - t1) * 1e6 / N;
    chars = c, chars17 = c17;
  }
  printf("number writer: %.0f ns a number (snprintf %%.17g: %.0f ns), %.1f characters a number "
         "(%%.17g: %.1f)\n",
         median(ta, reps), median(tb, reps), (double)chars / N, (double)chars17 / N);
  /* the reference result */
  cd_errors err;
  cd_errors_init(&err);
  cd_spec sp;
  const char *json = cd_reference_spec_json();
  cd_model *m = NULL;
  if (cd_spec_parse(json, strlen(json), NULL, &sp, &err) == CD_OK) {
    m = cd_model_new(&sp, &err);
    cd_spec_free(&sp);
  }
  cd_errors_free(&err);
  if (!m) return 1;
  cd_data *d = cd_data_new(m);
  cd_result res;
  cd_simulate(m, d, &res, NULL);
  size_t lj = 0, lc = 0, lo = 0;
  double *tc = malloc((size_t)reps * sizeof *tc);
  for (int r = 0; r < reps; r++) {
    double t0 = now_ms();
    char *j = cd_result_json(m, &res, NULL, &lj);
    double t1 = now_ms();
    char *c = cd_result_csv(m, &res, &lc);
    double t2 = now_ms();
    char *o = cd_result_csv_of_json(m, j, lj, &lo); /* the service's CSV, made on demand */
    tc[r] = now_ms() - t2;
    tb[r] = t2 - t1;
    ta[r] = t1 - t0;
    if (!o || lo != lc || memcmp(o, c, lc) != 0) {
      fprintf(stderr, "the CSV made from the JSON differs from cd_result_csv's\n");
      return 1;
    }
    free(j);
    free(c);
    free(o);
  }
  printf("reference result (%d samples): JSON %zu bytes in %.2f ms, CSV %zu bytes in %.2f ms, "
         "the same CSV from the JSON in %.2f ms (medians of %d)\n",
         res.n, lj, median(ta, reps), lc, median(tb, reps), median(tc, reps), reps);
  /* the spec reader: the reference spec parsed, validated and hashed; one
   * object of 100,000 and 200,000 keys (the time doubles: linear) */
  for (int r = 0; r < reps; r++) {
    double t0 = now_ms();
    for (int i = 0; i < 100; i++) {
      cd_spec sp2;
      cd_errors e2;
      cd_errors_init(&e2);
      if (cd_spec_parse(json, strlen(json), NULL, &sp2, &e2) == CD_OK) cd_spec_free(&sp2);
      cd_errors_free(&e2);
    }
    ta[r] = (now_ms() - t0) * 10; /* us a parse */
  }
  double keys_ms[2];
  for (int h = 0; h < 2; h++) {
    const int n = 100000 * (h + 1);
    size_t cap = (size_t)n * 16 + 64, len = 0;
    char *txt = malloc(cap);
    len += (size_t)snprintf(txt + len, cap - len, "{");
    for (int i = 0; i < n; i++)
      len += (size_t)snprintf(txt + len, cap - len, "%s\"k%d\":0", i ? "," : "", i % 1000);
    len += (size_t)snprintf(txt + len, cap - len, "}");
    int kr = reps < 5 ? reps : 5;
    for (int r = 0; r < kr; r++) {
      double t0 = now_ms();
      cd_spec sp2;
      cd_errors e2;
      cd_errors_init(&e2);
      if (cd_spec_parse(txt, len, NULL, &sp2, &e2) == CD_OK) cd_spec_free(&sp2);
      cd_errors_free(&e2);
      tb[r] = now_ms() - t0;
    }
    keys_ms[h] = median(tb, kr);
    free(txt);
  }
  printf("spec reader: reference spec (%zu bytes) parsed, validated and hashed in %.1f us; "
         "one object of 100,000 keys in %.1f ms, of 200,000 in %.1f ms (%.2fx)\n",
         strlen(json), median(ta, reps), keys_ms[0], keys_ms[1], keys_ms[1] / keys_ms[0]);
  free(tc);
  cd_result_free(&res);
  cd_data_free(d);
  cd_model_free(m);
  free(v);
  free(ta);
  free(tb);
  return 0;
}
