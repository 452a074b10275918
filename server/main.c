/* crane-server: the HTTP service of cranedyn. Parses the flags, starts the
 * server with SIGINT/SIGTERM blocked in every thread, prints the port on
 * the first line of stdout, and stops gracefully on a signal. */
#include "cdserver.h"

#include <errno.h>
#include <getopt.h>
#ifdef __GLIBC__
#include <malloc.h>
#endif
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* One option: --name ARG stored into the config at dst as kind, numbers
 * within [lo, hi]. --help prints every row with its default. */
enum { F_STR, F_INT, F_DBL, F_SIZE };
typedef struct {
  const char *name, *arg;
  int kind;
  void *dst;
  double lo, hi;
  const char *help;
} flag;

/* The options, in --help's order. */
static int flags(cd_server_config *c, flag *f) {
  const flag all[] = {
      {"bind", "ADDR", F_STR, &c->bind, 0, 0, "address to listen on (loopback unless told)"},
      {"port", "N", F_INT, &c->port, 0, 65535, "TCP port, 0 = ephemeral; printed first on stdout"},
      {"workers", "N", F_INT, &c->workers, 1, 256, "simulation/render threads (one per core)"},
      {"queue", "N", F_INT, &c->queue, 1, 1e6, "jobs that may wait for a worker; beyond: 503"},
      {"max-body", "BYTES", F_SIZE, &c->max_body, 1, 1e10, "request body limit; beyond: 413"},
      {"max-steps", "N", F_DBL, &c->max_steps, 1, 1e12, "integration steps per run; beyond: 422"},
      {"max-links", "N", F_INT, &c->max_links, 1, 1e6,
       "chain links of a crane (memory grows as their square); beyond: 422"},
      {"max-wall", "S", F_DBL, &c->max_wall, 0.001, 1e6,
       "seconds of wall time per job (run, result, pictures, report); beyond: 422"},
      {"store", "N", F_INT, &c->store, 1, 1e6,
       "finished results kept in memory without --data, least recently used out"},
      {"max-variants", "N", F_INT, &c->max_variants, 1, CD_MAX_VARIANTS,
       "variants of one study; beyond: 422"},
      {"static", "DIR", F_STR, &c->static_dir, 0, 0, "directory of the page"},
      {"cors", "ORIGIN", F_STR, &c->cors, 0, 0, "origin allowed to call the API from a browser"},
      {"token", "TOKEN", F_STR, &c->token, 0, 0,
       "bearer token required on every route but health and the page"},
      {"idle-timeout", "S", F_INT, &c->conn_timeout, 1, 86400, "close a connection idle this long"},
      {"body-timeout", "S", F_INT, &c->body_deadline, 1, 86400,
       "close a connection whose body takes longer"},
      {"header-timeout", "S", F_INT, &c->header_timeout, 1, 86400,
       "close a connection whose request header is not all in this long after it opened or "
       "after its last answer"},
      {"max-connections", "N", F_INT, &c->max_conns, 1, 1e6,
       "open connections in all; beyond: the oldest idle one closed, or 503"},
      {"max-per-client", "N", F_INT, &c->max_per_client, 0, 1e6,
       "connections of one IPv4 address or IPv6 /64, 0 = no limit; beyond: 503"},
      {"max-idle", "N", F_INT, &c->max_idle, 0, 1e6,
       "idle keep-alive connections kept; a new client closes the oldest"},
      {"max-result-bytes", "B", F_DBL, &c->max_result_bytes, 1024, 1e13,
       "estimated size of one result (series, JSON, CSV); beyond: 422 before it runs"},
      {"max-study-bytes", "B", F_DBL, &c->max_study_bytes, 1024, 1e13,
       "series of all the runs of one study; runs beyond it are not run (a fleet: bytes the "
       "study keeps in the store; beyond: 422)"},
      {"max-study-wall", "S", F_DBL, &c->max_study_wall, 0, 1e7,
       "seconds of one whole study, 0 = no limit; the runs left are not run"},
      {"data", "DIR", F_STR, &c->data_dir, 0, 0,
       "keep every job and result in DIR/cranedyn.db (SQLite): they survive a restart "
       "(default: memory only)"},
      {"database", "URL", F_STR, &c->database, 0, 0,
       "a fleet's shared store, postgresql://... (also CRANEDYN_DATABASE)"},
      {"lease", "S", F_DBL, &c->lease_s, 0.5, 3600,
       "a fleet's lease on a running job, renewed while it runs"},
      {"cache-bytes", "N", F_SIZE, &c->cache_bytes, 0, 1e15, "bytes of results held in memory"},
      {"max-attempts", "N", F_INT, &c->max_attempts, 1, 1000,
       "starts of a job cut short by a crash before it fails for good"},
      {"keep-days", "D", F_DBL, &c->keep_days, 0, 1e5,
       "remove finished jobs older than D days (0 = keep)"},
      {"keep-bytes", "N", F_SIZE, &c->keep_bytes, 0, 1e15,
       "remove the oldest finished jobs beyond N bytes (0 = no bound)"},
      {"keep-grace", "S", F_DBL, &c->keep_grace, 0, 1e7,
       "never remove a job that ended less than S seconds ago (the database's clock): its "
       "waiting requests and its poster still find it"},
  };
  const int n = (int)(sizeof all / sizeof all[0]);
  if (f) memcpy(f, all, sizeof all);
  return n;
}

enum { MAX_FLAGS = 64 };

/* The value of f as text (its default when called before parsing). */
static const char *shown(const flag *f, char *b, size_t n) {
  switch (f->kind) {
  case F_STR: {
    const char *v = *(const char **)f->dst;
    return v ? v : "none";
  }
  case F_INT: snprintf(b, n, "%d", *(int *)f->dst); break;
  case F_SIZE: snprintf(b, n, "%zu", *(size_t *)f->dst); break;
  default: snprintf(b, n, "%g", *(double *)f->dst); break;
  }
  return b;
}

/* Every option with its default. */
static void usage(FILE *out) {
  cd_server_config d;
  cd_server_config_defaults(&d);
  flag f[MAX_FLAGS];
  const int n = flags(&d, f);
  fputs("usage: crane-server [--OPTION VALUE | --OPTION=VALUE]...\n", out);
  for (int i = 0; i < n; i++) {
    char opt[48], def[64];
    snprintf(opt, sizeof opt, "--%s %s", f[i].name, f[i].arg);
    fprintf(out, "  %-22s %s (default %s)\n", opt, f[i].help, shown(&f[i], def, sizeof def));
  }
  fputs("  --help                 this text\n", out);
}

/* Stores a flag's value; exits with 2 on a bad number. */
static void set(const flag *f, const char *v) {
  if (f->kind == F_STR) {
    *(const char **)f->dst = v;
    return;
  }
  char *end;
  errno = 0;
  const double x = strtod(v, &end);
  if (errno || end == v || *end || !(x >= f->lo && x <= f->hi)) {
    fprintf(stderr, "crane-server: --%s needs a number in [%g, %g]\n", f->name, f->lo, f->hi);
    exit(2);
  }
  if (f->kind == F_INT)
    *(int *)f->dst = (int)x;
  else if (f->kind == F_SIZE)
    *(size_t *)f->dst = (size_t)x;
  else
    *(double *)f->dst = x;
}

/* getopt_long over the table: --name VALUE and --name=VALUE. 0 ok, 1 for
 * --help (printed), 2 for a bad command line (printed). */
static int parse(int argc, char **argv, cd_server_config *c) {
  flag f[MAX_FLAGS];
  const int n = flags(c, f);
  struct option o[MAX_FLAGS + 1];
  for (int i = 0; i < n; i++) o[i] = (struct option){f[i].name, required_argument, NULL, 256 + i};
  o[n] = (struct option){"help", no_argument, NULL, 'h'};
  o[n + 1] = (struct option){0, 0, 0, 0};
  opterr = 1;
  for (int k; (k = getopt_long(argc, argv, "h", o, NULL)) != -1;) {
    if (k == 'h') {
      usage(stdout);
      return 1;
    }
    if (k < 256 || k >= 256 + n) {
      usage(stderr);
      return 2;
    }
    set(&f[k - 256], optarg);
  }
  if (optind < argc) {
    fprintf(stderr, "crane-server: unexpected argument %s\n", argv[optind]);
    usage(stderr);
    return 2;
  }
  return 0;
}

int main(int argc, char **argv) {
#ifdef __GLIBC__
  /* freed memory above 2 MiB at the top of a heap goes back to the system.
   * glibc's default threshold grows with the largest block freed (to twice
   * a 1.2 MB result here), per thread arena, and the service then keeps
   * that much in each: 31 MB of growth against 16 MB of cache in
   * server_guard's read loop, 15 MB with 1 MiB; no change in the CPU of a
   * light request (14 ms either way). 2 MiB, not 1: a picture's small
   * blocks (llvmpipe's vertices and bins, cairo's spans) free a little
   * over 1 MiB at the top of the worker's arena, which 1 MiB gave back and
   * the next picture faulted in again: 5,200 page faults and ~190 ms of
   * CPU for a nine-image POST, 1,040 and ~141 ms with 2 MiB (the same 1,040
   * with 4 or 8 MiB) */
  mallopt(M_TRIM_THRESHOLD, 2 << 20);
#endif
  cd_server_config c;
  cd_server_config_defaults(&c);
  const int prc = parse(argc, argv, &c);
  if (prc) return prc == 1 ? 0 : 2;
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
