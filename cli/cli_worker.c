/* cranesim worker --database URL [-j threads] [--lease S] [--exit-when-idle]:
 * joins a fleet's shared PostgreSQL store as a pure worker (no HTTP), so
 * that a batch cluster can add cores to the running jobs and stop when the
 * queue is empty. In cranesim-full: it links the server layer. */
#include <stdio.h>
#include <stdlib.h>

#include "cdserver.h"
#include "cli.h"

int cli_worker(int argc, char **argv) {
  cli_opts o;
  if (cli_parse(argc, argv, "jdlx", 0, 0, &o) != 0) return 1;
  cd_server_config c;
  cd_server_config_defaults(&c);
  c.database = o.database ? o.database : getenv("CRANEDYN_DATABASE");
  if (o.threads < 1 || o.threads > 256) {
    fprintf(stderr, "cranesim worker: -j needs a number in [1, 256]\n");
    return 1;
  }
  c.workers = o.threads;
  if (o.lease > 0) c.lease_s = o.lease;
  if (!c.database || !*c.database) {
    fprintf(stderr, "cranesim worker: --database URL (or CRANEDYN_DATABASE) is needed\n");
    return 1;
  }
  char err[512] = "";
  long ran = 0;
  if (cd_worker_main(&c, o.exit_idle, &ran, err, sizeof err) != 0) {
    fprintf(stderr, "cranesim worker: %s\n", err);
    return 1;
  }
  fprintf(stderr, "cranesim worker: ran %ld simulations and study runs\n", ran);
  printf("%ld\n", ran);
  return 0;
}
