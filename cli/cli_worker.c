/* cranesim worker --database URL [--workers N] [--exit-when-idle]: joins a
 * fleet's shared PostgreSQL store as a pure worker (no HTTP), so that a
 * batch cluster can add cores to the running jobs and stop when the queue
 * is empty. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cdserver.h"
#include "cli.h"

int cli_worker(int argc, char **argv) {
  cd_server_config c;
  cd_server_config_defaults(&c);
  c.database = getenv("CRANEDYN_DATABASE");
  int idle = 0;
  for (int i = 0; i < argc; i++) {
    if (!strcmp(argv[i], "--database") && i + 1 < argc) {
      c.database = argv[++i];
    } else if (!strcmp(argv[i], "--workers") && i + 1 < argc) {
      c.workers = atoi(argv[++i]);
      if (c.workers < 1 || c.workers > 256) {
        fprintf(stderr, "cranesim worker: --workers needs a number in [1, 256]\n");
        return 1;
      }
    } else if (!strcmp(argv[i], "--lease") && i + 1 < argc) {
      c.lease_s = atof(argv[++i]);
    } else if (!strcmp(argv[i], "--exit-when-idle")) {
      idle = 1;
    } else {
      fprintf(stderr, "usage: cranesim worker --database URL [--workers N] [--lease S] "
                      "[--exit-when-idle]\n");
      return 1;
    }
  }
  if (!c.database || !*c.database) {
    fprintf(stderr, "cranesim worker: --database URL (or CRANEDYN_DATABASE) is needed\n");
    return 1;
  }
  char err[512] = "";
  long ran = 0;
  if (cd_worker_main(&c, idle, &ran, err, sizeof err) != 0) {
    fprintf(stderr, "cranesim worker: %s\n", err);
    return 1;
  }
  fprintf(stderr, "cranesim worker: ran %ld simulations\n", ran);
  printf("%ld\n", ran);
  return 0;
}
