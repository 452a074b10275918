/* Shared parts of the cranesim subcommands. */
#ifndef CD_CLI_H
#define CD_CLI_H
#include <stddef.h>

void cli_usage(void);
/* The options of every subcommand (cranesim --help lists them). */
typedef struct {
  const char *out;    /* -o, --output (NULL: standard output) */
  const char *csv;    /* --csv */
  const char *study;  /* --study */
  const char *format; /* --format */
  int pretty;         /* --pretty */
  int threads;        /* -j, --jobs (default: one per core) */
  char **arg;         /* the positional arguments */
  int narg;
} cli_opts;
/* Parses a subcommand's arguments as main hands them on (argv[0] its first
 * argument, argv[-1] its name) with getopt_long: --name=VALUE and --name
 * VALUE alike. allowed names the options it takes by their letters (o csv
 * -> 'c', pretty 'p', j, study 's', format 'f'), between minarg and maxarg
 * positional ones. 0 ok, else the usage is printed and 1 returned. */
int cli_parse(int argc, char **argv, const char *allowed, int minarg, int maxarg, cli_opts *o);
int cli_write_all(const char *path, const char *buf, size_t len);
int cli_study(int argc, char **argv);
int cli_report(int argc, char **argv);
int cli_animate(int argc, char **argv);
int cli_worker(int argc, char **argv); /* cli_worker.c: a fleet's pure worker */

#include "cdutil.h"
#include "cranedyn.h"
/* Parses spec text from path (NULL = built-in) into *s, printing the
 * errors; 0 or the exit code. */
int cli_load_spec(const char *path, cd_spec *s);
/* Compiles a model, printing the errors; NULL on failure. */
cd_model *cli_compile(const cd_spec *s);
/* Both: the model of the spec at path (NULL = built-in); 0 or the exit code. */
int cli_load_model(const char *path, cd_model **m);
/* And the run of it: *m, *d (NULL when out of memory) and *r (zeroed
 * first) set, *st the run's status (a failure said on stderr, the partial
 * result kept); 0 or the exit code of a spec that does not load. */
int cli_run_spec(const char *path, cd_model **m, cd_data **d, cd_result *r, cd_status *st);

/* The runs of a study (cli_study.c): every variant and rigid twin run on
 * a pool of threads. */
typedef struct cli_runs cli_runs;
cli_runs *cli_study_run(const cd_study *st, int threads); /* NULL: no memory */
const cd_study_item *cli_runs_items(const cli_runs *rs);  /* variants, then twins */
char *cli_runs_json(cli_runs *rs, size_t *len);           /* the comparison (cd_study_runs_json) */
void cli_runs_free(cli_runs *rs);
/* Reads and expands a study (file, '-' or built-in name); 0 or exit code. */
int cli_study_load(const char *path, cd_study *st);
#endif
