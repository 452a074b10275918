/* A pure worker of a fleet (cranesim worker): the durable store's
 * dispatcher and a worker pool, without HTTP. It claims jobs from the
 * shared queue like any instance, and stops on SIGINT/SIGTERM (finishing
 * what it claimed) or, with exit_when_idle, once the queue has been empty
 * and its workers idle for a second. */
#include "http_internal.h"

#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

int cd_worker_main(const cd_server_config *c, int exit_when_idle, long *ran, char *err,
                   size_t errlen) {
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGINT);
  sigaddset(&sigs, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &sigs, NULL);
  cd_persist *p = cd_persist_open(c, err, errlen);
  if (!p) {
    if (!err[0]) snprintf(err, errlen, "a worker needs --database URL (or CRANEDYN_DATABASE)");
    return -1;
  }
  cd_metrics *m = cd_metrics_new();
  cd_store *cache = cd_store_new(1 << 30, c->cache_bytes),
           *studies = cd_store_new(8, c->cache_bytes);
  cd_pool_opts po = {c->max_wall, 960, 720, p};
  cd_pool *pool = m && cache && studies ? cd_pool_new(c->workers, c->queue, &po, m) : NULL;
  int rc = -1;
  if (!pool)
    snprintf(err, errlen, "cannot start the worker pool");
  else if (cd_persist_attach(p, pool, cache, studies, m, err, errlen) == 0)
    rc = 0;
  double idle_since = -1;
  while (rc == 0) {
    struct timespec t = {0, 200 * 1000000L};
    if (sigtimedwait(&sigs, NULL, &t) > 0) break;
    if (!exit_when_idle) continue;
    long long bytes = 0;
    long unfinished = 0;
    int busy = cd_pool_running(pool) + cd_pool_queued(pool) > 0 ||
               cd_persist_stats(p, &bytes, &unfinished) != 0 || unfinished > 0;
    double now = cd_clock_s();
    if (busy)
      idle_since = -1;
    else if (idle_since < 0)
      idle_since = now;
    else if (now - idle_since >= 1.0)
      break;
  }
  cd_persist_quiesce(p);
  if (pool) {
    cd_pool_drain(pool); /* finishes what was claimed */
    if (ran) *ran = cd_pool_accepted(pool, NULL) + cd_persist_runs(p); /* and study runs */
  }
  cd_pool_free(pool);
  cd_persist_close(p);
  cd_store_free(cache);
  cd_store_free(studies);
  cd_metrics_free(m);
  return rc;
}
