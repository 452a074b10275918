/* Shared parts of the cranesim subcommands. */
#ifndef CD_CLI_H
#define CD_CLI_H
#include <stddef.h>

void cli_usage(void);
int cli_write_all(const char *path, const char *buf, size_t len);
int cli_study(int argc, char **argv);
int cli_report(int argc, char **argv);
int cli_animate(int argc, char **argv);

#include "cdutil.h"
#include "cranedyn.h"
/* Parses spec text from path (NULL = built-in) into *s, printing the
 * errors; 0 or the exit code. */
int cli_load_spec(const char *path, cd_spec *s);
/* Compiles a model, printing the errors; NULL on failure. */
cd_model *cli_compile(const cd_spec *s);
/* Both: the model of the spec at path (NULL = built-in); 0 or the exit code. */
int cli_load_model(const char *path, cd_model **m);

/* The runs of a study (cli_study.c): every variant and rigid twin run on
 * a pool of threads. */
typedef struct cli_runs cli_runs;
cli_runs *cli_study_run(const cd_study *st, int threads); /* NULL: no memory */
const cd_study_item *cli_runs_items(const cli_runs *rs);  /* variants, then twins */
void cli_runs_free(cli_runs *rs);
/* Reads and expands a study (file, '-' or built-in name); 0 or exit code. */
int cli_study_load(const char *path, cd_study *st);
#endif
