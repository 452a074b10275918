/* cranesim study: runs every variant of a study (and the rigid twins) on a
 * pool of threads, one cd_data each, and prints the comparison. */
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "cranedyn.h"

/* Overlaid charts of a report draw the first 8 variants that ran: those
 * keep their series (render/report_study.c). */
enum { KEEP_SERIES = 8 };

struct cli_runs {
  cd_study_runs *rs;
  int n;
  atomic_int next, done;
};

static void *worker(void *arg) {
  cli_runs *q = arg;
  for (int k; (k = atomic_fetch_add(&q->next, 1)) < q->n;) {
    cd_study_runs_run(q->rs, cd_study_runs_order(q->rs, k));
    const int done = atomic_fetch_add(&q->done, 1) + 1;
    fprintf(stderr, "\rcranesim study: %d/%d runs", done, q->n);
  }
  return NULL;
}

/* Runs every variant and twin of st on a pool of threads, in bounded
 * memory (cd_study_runs). */
cli_runs *cli_study_run(const cd_study *st, int threads) {
  cli_runs *q = calloc(1, sizeof *q);
  if (!q) return NULL;
  q->rs = cd_study_runs_new(st, KEEP_SERIES, NULL);
  if (!q->rs) {
    free(q);
    return NULL;
  }
  q->n = cd_study_runs_count(q->rs);
  if (threads < 1) threads = 1;
  if (threads > 64) threads = 64;
  pthread_t tid[64];
  int started = 0;
  for (; started < threads && started < q->n; started++)
    if (pthread_create(&tid[started], NULL, worker, q) != 0) break;
  if (started == 0) worker(q);
  for (int i = 0; i < started; i++) pthread_join(tid[i], NULL);
  fputc('\n', stderr);
  return q;
}

/* The runs' items: the variants', then the twins'. */
const cd_study_item *cli_runs_items(const cli_runs *rs) { return cd_study_runs_items(rs->rs); }

/* Frees the runs (models and results). */
void cli_runs_free(cli_runs *rs) {
  if (!rs) return;
  cd_study_runs_free(rs->rs);
  free(rs);
}

/* Reads and expands a study (a file, '-' or a built-in name); prints the
 * errors; 0 or the exit code. */
int cli_study_load(const char *path, cd_study *st_out) {
  size_t len = 0;
  char *text = NULL;
  const char *json = cd_study_builtin_json(path);
  if (!json) {
    text = cd_read_file(path, &len);
    if (!text) {
      fprintf(stderr, "cranesim: cannot read %s\n", path);
      return 1;
    }
    json = text;
  }
  len = strlen(json);
  cd_errors err;
  cd_errors_init(&err);
  cd_status status = cd_study_parse(json, len, NULL, st_out, &err);
  free(text);
  if (status != CD_OK) {
    if (status == CD_EJSON)
      fprintf(stderr, "%s:%d:%d: malformed JSON\n", path, err.line, err.column);
    for (int i = 0; i < err.n; i++) fprintf(stderr, "%s: %s\n", err.e[i].path, err.e[i].rule);
    cd_errors_free(&err);
    return 2;
  }
  cd_errors_free(&err);
  return 0;
}

/* cd_study_write's output to a FILE. */
static int write_file(void *ctx, const char *p, size_t n) {
  return fwrite(p, 1, n, ctx) == n ? 0 : -1;
}

/* cranesim study: runs a study and prints the comparison. */
int cli_study(int argc, char **argv) {
  cli_opts op;
  if (cli_parse(argc, argv, "oj", 1, 1, &op)) return 1;
  const char *path = op.arg[0], *out = op.out;
  const int threads = op.threads;
  cd_study st;
  const int lrc = cli_study_load(path, &st);
  if (lrc) return lrc;
  cli_runs *runs = cli_study_run(&st, threads);
  if (!runs) {
    cd_study_free(&st);
    return 1;
  }
  const int n = st.nvariant + st.ntwin;
  const cd_study_item *items = cli_runs_items(runs);
  int rc = 0, failed = 0;
  for (int i = 0; i < n; i++) failed += items[i].status != CD_OK;
  /* the comparison goes out piece by piece: never whole in memory */
  FILE *f = out && strcmp(out, "-") != 0 ? fopen(out, "wb") : stdout;
  if (!f || cd_study_write(&st, items, items + st.nvariant, write_file, f) != 0) rc = 1;
  if (f == stdout)
    fflush(f);
  else if (f && fclose(f) != 0)
    rc = 1;
  if (rc)
    fprintf(stderr, "cranesim: cannot write the comparison%s%s\n", out ? " to " : "",
            out ? out : "");
  cli_runs_free(runs);
  cd_study_free(&st);
  if (!rc && failed) {
    fprintf(stderr, "cranesim study: %d of %d runs failed\n", failed, n);
    rc = 3;
  }
  return rc;
}
