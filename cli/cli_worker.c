/* cranesim worker --database URL [-j N] [--lease S] [--exit-when-idle]
 * [--max-wall S] [--max-result-bytes B] [--max-attempts N]: joins a fleet's
 * shared PostgreSQL store as a pure worker (no HTTP), so that a batch
 * cluster can add cores to the running jobs and stop when the queue is
 * empty. The limits are those of crane-server for the work a worker takes
 * (simulations and runs of spread studies), with the same defaults and
 * ranges: give a fleet's workers the instances' values, so that a job's
 * outcome does not depend on where it runs. In cranesim-full: it links the
 * server layer. */
#include <errno.h>
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include "cdserver.h"
#include "cli.h"

/* The usage, with the defaults of d. */
static void usage(FILE *f, const cd_server_config *d) {
  fprintf(
      f,
      "usage: cranesim worker --database URL [options]\n"
      "Joins a fleet's shared PostgreSQL store as a worker without HTTP: it claims\n"
      "simulations and runs of spread studies like an instance's workers, and stops on\n"
      "SIGINT/SIGTERM (finishing what it claimed) or, with --exit-when-idle, once the\n"
      "queue is empty. Options (--name=VALUE or --name VALUE), as crane-server's:\n"
      "  --database URL         the fleet's store, postgresql://... (default: CRANEDYN_DATABASE)\n"
      "  -j, --jobs N           worker threads, 1..256 (default: one per core)\n"
      "  --lease S              its lease on a running job, renewed while it runs (default %g)\n"
      "  --exit-when-idle       stop once the queue is empty (default: run until a signal)\n"
      "  --max-wall S           seconds of wall time per job; beyond: the run fails with the\n"
      "                         limit (default %g)\n"
      "  --max-result-bytes B   estimated size of one study run's result; beyond: not run\n"
      "                         (default %g)\n"
      "  --max-attempts N       starts of a job cut short by a crash before it fails for good\n"
      "                         (default %d)\n"
      "  -h, --help             this text\n"
      "A study's --max-study-wall is the one of the instance it was posted to (kept with\n"
      "the study), not the worker's. Prints the number of jobs it ran on exit.\n",
      d->lease_s, d->max_wall, d->max_result_bytes, d->max_attempts);
}

/* A number of flag name in [lo, hi] from text, into *x; 0 ok. */
static int number(const char *name, const char *text, double lo, double hi, double *x) {
  char *end;
  errno = 0;
  *x = strtod(text, &end);
  if (errno || end == text || *end || !(*x >= lo && *x <= hi)) {
    fprintf(stderr, "cranesim worker: --%s needs a number in [%g, %g]\n", name, lo, hi);
    return -1;
  }
  return 0;
}

int cli_worker(int argc, char **argv) {
  static const struct option LONG[] = {{"database", required_argument, NULL, 'd'},
                                       {"jobs", required_argument, NULL, 'j'},
                                       {"lease", required_argument, NULL, 'l'},
                                       {"exit-when-idle", no_argument, NULL, 'x'},
                                       {"max-wall", required_argument, NULL, 'w'},
                                       {"max-result-bytes", required_argument, NULL, 'r'},
                                       {"max-attempts", required_argument, NULL, 'a'},
                                       {"help", no_argument, NULL, 'h'},
                                       {0, 0, 0, 0}};
  cd_server_config def, c;
  cd_server_config_defaults(&def);
  c = def;
  c.database = getenv("CRANEDYN_DATABASE");
  double threads = (double)sysconf(_SC_NPROCESSORS_ONLN);
  int exit_idle = 0;
  optind = 0; /* a fresh scan; argv[-1] is the command's name */
  for (int k, li = -1; (k = getopt_long(argc + 1, argv - 1, "j:h", LONG, &li)) != -1; li = -1) {
    const char *name = li >= 0 ? LONG[li].name : "jobs";
    double x = 0;
    switch (k) {
    case 'h': usage(stdout, &def); return 0;
    case 'd': c.database = optarg; break;
    case 'x': exit_idle = 1; break;
    case 'j':
      if (number(name, optarg, 1, 256, &threads)) return 1;
      break;
    case 'l':
      if (number(name, optarg, 0.5, 3600, &c.lease_s)) return 1;
      break;
    case 'w':
      if (number(name, optarg, 0.001, 1e6, &c.max_wall)) return 1;
      break;
    case 'r':
      if (number(name, optarg, 1024, 1e13, &c.max_result_bytes)) return 1;
      break;
    case 'a':
      if (number(name, optarg, 1, 1000, &x)) return 1;
      c.max_attempts = (int)x;
      break;
    default: usage(stderr, &def); return 1;
    }
  }
  if (optind < argc + 1) {
    fprintf(stderr, "cranesim worker: unexpected argument %s\n", argv[optind - 1]);
    usage(stderr, &def);
    return 1;
  }
  c.workers = (int)threads;
  if (!c.database || !*c.database) {
    fprintf(stderr, "cranesim worker: --database URL (or CRANEDYN_DATABASE) is needed\n");
    return 1;
  }
  char err[512] = "";
  long ran = 0;
  if (cd_worker_main(&c, exit_idle, &ran, err, sizeof err) != 0) {
    fprintf(stderr, "cranesim worker: %s\n", err);
    return 1;
  }
  fprintf(stderr, "cranesim worker: ran %ld simulations and study runs\n", ran);
  printf("%ld\n", ran);
  return 0;
}
