/* crane-server: the HTTP service of cranedyn. Parses the flags, starts the
 * server with SIGINT/SIGTERM blocked in every thread, prints the port on
 * the first line of stdout, and stops gracefully on a signal. */
#include "cdserver.h"

#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void usage(FILE *f) {
  fputs("usage: crane-server [--bind ADDR] [--port N] [--workers N] [--queue N]\n"
        "                    [--max-body BYTES] [--max-steps N] [--max-wall S]\n"
        "                    [--store N] [--static DIR] [--cors ORIGIN] [--token TOKEN]\n"
        "                    [--max-variants N] [--data DIR | --database URL] [--lease S]\n"
        "                    [--cache-bytes N]\n"
        "                    [--max-attempts N] [--keep-days D] [--keep-bytes N]\n"
        "  --bind      address to listen on (default 127.0.0.1: loopback only)\n"
        "  --port      TCP port, 0 = ephemeral (default 8080); printed first on stdout\n"
        "  --workers   simulation/render threads (default: number of cores)\n"
        "  --queue     jobs that may wait for a worker (default 64); beyond: 503\n"
        "  --max-body  request body limit in bytes (default 1048576); beyond: 413\n"
        "  --max-steps integration steps per run (default 1e6); beyond: 422\n"
        "  --max-wall  seconds of wall time per run (default 60); beyond: 422\n"
        "  --store     finished results kept in memory without --data (default 64)\n"
        "  --data DIR  keep every job and result in DIR/cranedyn.db (SQLite, WAL): they\n"
        "              survive a restart; without it results live in memory only\n"
        "  --database URL    a fleet's shared store: postgresql://... (also the environment's\n"
        "              CRANEDYN_DATABASE); any number of instances share its queue\n"
        "  --lease S   a fleet's lease on a running job, renewed while it runs (default 10)\n"
        "  --cache-bytes N   bytes of results held in memory (default 268435456)\n"
        "  --max-attempts N  starts of a job cut short by a crash before it fails (default 3)\n"
        "  --keep-days D     remove finished jobs older than D days (default: keep)\n"
        "  --keep-bytes N    remove the oldest finished jobs beyond N bytes (default: keep)\n"
        "  --max-variants N  variants of one study (default 1000); beyond: 422\n"
        "  --static    directory of the page (default static)\n"
        "  --cors      origin allowed to call the API from a browser (default: none)\n"
        "  --token     bearer token required on every route but health and the page\n"
        "  --idle-timeout S  close a connection idle this long (default 30)\n"
        "  --body-timeout S  close a connection whose body takes longer (default 30)\n",
        f);
}

/* Parses a number flag within [lo, hi]; exits with 2 on a bad value. */
static double num(const char *flag, const char *v, double lo, double hi) {
  char *end;
  errno = 0;
  double x = v ? strtod(v, &end) : 0;
  if (!v || errno || end == v || *end || !(x >= lo && x <= hi)) {
    fprintf(stderr, "crane-server: %s needs a number in [%g, %g]\n", flag, lo, hi);
    exit(2);
  }
  return x;
}

int main(int argc, char **argv) {
  cd_server_config c;
  cd_server_config_defaults(&c);
  for (int i = 1; i < argc; i++) {
    const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
    if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
      usage(stdout);
      return 0;
    }
    int used = 1;
    if (!strcmp(a, "--bind") && v)
      c.bind = v;
    else if (!strcmp(a, "--port"))
      c.port = (int)num(a, v, 0, 65535);
    else if (!strcmp(a, "--workers"))
      c.workers = (int)num(a, v, 1, 256);
    else if (!strcmp(a, "--queue"))
      c.queue = (int)num(a, v, 1, 1e6);
    else if (!strcmp(a, "--max-body"))
      c.max_body = (size_t)num(a, v, 1, 1e10);
    else if (!strcmp(a, "--max-steps"))
      c.max_steps = num(a, v, 1, 1e12);
    else if (!strcmp(a, "--max-wall"))
      c.max_wall = num(a, v, 0.001, 1e6);
    else if (!strcmp(a, "--store"))
      c.store = (int)num(a, v, 1, 1e6);
    else if (!strcmp(a, "--max-variants"))
      c.max_variants = (int)num(a, v, 1, CD_MAX_VARIANTS);
    else if (!strcmp(a, "--data") && v)
      c.data_dir = v;
    else if (!strcmp(a, "--database") && v)
      c.database = v;
    else if (!strcmp(a, "--lease"))
      c.lease_s = num(a, v, 0.5, 3600);
    else if (!strcmp(a, "--cache-bytes"))
      c.cache_bytes = (size_t)num(a, v, 0, 1e15);
    else if (!strcmp(a, "--max-attempts"))
      c.max_attempts = (int)num(a, v, 1, 1000);
    else if (!strcmp(a, "--keep-days"))
      c.keep_days = num(a, v, 0, 1e5);
    else if (!strcmp(a, "--keep-bytes"))
      c.keep_bytes = (long long)num(a, v, 0, 1e15);
    else if (!strcmp(a, "--static") && v)
      c.static_dir = v;
    else if (!strcmp(a, "--cors") && v)
      c.cors = v;
    else if (!strcmp(a, "--token") && v)
      c.token = v;
    else if (!strcmp(a, "--idle-timeout"))
      c.conn_timeout = (int)num(a, v, 1, 86400);
    else if (!strcmp(a, "--body-timeout"))
      c.body_deadline = (int)num(a, v, 1, 86400);
    else
      used = 0;
    if (!used) {
      fprintf(stderr, "crane-server: unknown or incomplete option %s\n", a);
      usage(stderr);
      return 2;
    }
    i++;
  }
  /* every thread MHD and the pool start inherits this mask, so the
   * signals reach only sigwait below */
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGINT);
  sigaddset(&sigs, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &sigs, NULL);
  signal(SIGPIPE, SIG_IGN);
  signal(SIGXFSZ, SIG_IGN); /* a file size limit is a full disk to the store, not a crash */

  if (!c.database) c.database = getenv("CRANEDYN_DATABASE");
  if (c.database && !*c.database) c.database = NULL;
  if (c.data_dir && c.database) {
    fprintf(stderr, "crane-server: --data and --database (or CRANEDYN_DATABASE) name two "
                    "stores: choose one\n");
    return 2;
  }
  char err[512];
  cd_server *s = cd_server_start(&c, err, sizeof err);
  if (!s) {
    fprintf(stderr, "crane-server: %s\n", err);
    return 1;
  }
  printf("%d\n", cd_server_port(s));
  fflush(stdout);
  fprintf(stderr, "crane-server %s listening on %s:%d (%d workers, queue %d)\n", CD_VERSION, c.bind,
          cd_server_port(s), c.workers, c.queue);
  if (c.database)
    fprintf(stderr, "crane-server: jobs and results kept in the shared PostgreSQL store\n");
  else if (c.data_dir)
    fprintf(stderr, "crane-server: jobs and results kept in %s/cranedyn.db\n", c.data_dir);
  else
    fprintf(stderr, "crane-server: no --data: jobs and results are kept in memory only and "
                    "lost on a restart\n");
  int sig = 0;
  sigwait(&sigs, &sig);
  fprintf(stderr, "crane-server: signal %d, finishing accepted jobs\n", sig);
  long finished = 0;
  long accepted = cd_server_stop(s, 30.0, &finished);
  fprintf(stderr, "crane-server: stopped; jobs accepted %ld, finished %ld\n", accepted, finished);
  return 0;
}
