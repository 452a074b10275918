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

typedef struct {
  const cd_study *st;
  cd_study_run *runs;
  int n;
  atomic_int next, done;
} queue;

static void *worker(void *arg) {
  queue *q = arg;
  for (int i; (i = atomic_fetch_add(&q->next, 1)) < q->n;) {
    cd_study_run_item(q->st, i, NULL, &q->runs[i]);
    const int done = atomic_fetch_add(&q->done, 1) + 1;
    fprintf(stderr, "\rcranesim study: %d/%d runs", done, q->n);
  }
  return NULL;
}

struct cli_runs {
  queue q;
  cd_study_item *items;
};

/* Runs every variant and twin of st on a pool of threads. */
cli_runs *cli_study_run(const cd_study *st, int threads) {
  const int n = st->nvariant + st->ntwin;
  cli_runs *rs = calloc(1, sizeof *rs);
  if (!rs) return NULL;
  rs->q.runs = calloc((size_t)(n ? n : 1), sizeof *rs->q.runs);
  rs->items = calloc((size_t)(n ? n : 1), sizeof *rs->items);
  rs->q.n = n;
  rs->q.st = st;
  if (!rs->q.runs || !rs->items) {
    cli_runs_free(rs);
    return NULL;
  }
  queue *q = &rs->q;
  if (threads < 1) threads = 1;
  if (threads > 64) threads = 64;
  pthread_t tid[64];
  int started = 0;
  for (; started < threads && started < n; started++)
    if (pthread_create(&tid[started], NULL, worker, q) != 0) break;
  if (started == 0) worker(q);
  for (int i = 0; i < started; i++) pthread_join(tid[i], NULL);
  fputc('\n', stderr);
  for (int i = 0; i < n; i++) rs->items[i] = q->runs[i].item;
  return rs;
}

/* The runs' items: the variants', then the twins'. */
const cd_study_item *cli_runs_items(const cli_runs *rs) { return rs->items; }

/* Frees the runs (models and results). */
void cli_runs_free(cli_runs *rs) {
  if (!rs) return;
  for (int i = 0; rs->q.runs && i < rs->q.n; i++) cd_study_run_free(&rs->q.runs[i]);
  free(rs->q.runs);
  free(rs->items);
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
  size_t olen = 0;
  char *res = cd_study_json(&st, items, items + st.nvariant, &olen);
  if (!res || cli_write_all(out, res, olen) != 0) rc = 1;
  free(res);
  cli_runs_free(runs);
  cd_study_free(&st);
  if (!rc && failed) {
    fprintf(stderr, "cranesim study: %d of %d runs failed\n", failed, n);
    rc = 3;
  }
  return rc;
}
