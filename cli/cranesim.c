/* cranesim: the command-line front of the engine.
 *   cranesim run [SPEC.json] [-o result.json] [--csv result.csv] [--pretty]
 *   cranesim validate SPEC.json
 *   cranesim modes [SPEC.json]
 *   cranesim study STUDY.json [-o out.json] [-j threads]
 *   cranesim report [SPEC.json | --study STUDY.json] -o report.pdf [--format html]
 *   cranesim animate [SPEC.json] -o run.mp4|.webm|.glb [--fps N --size WxH --view V ...]
 *   cranesim example
 * Exit codes: 0 ok, 1 usage or I/O error, 2 invalid spec, 3 simulation failed. */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "cranedyn.h"

enum { EXIT_USAGE = 1, EXIT_SPEC = 2, EXIT_SIM = 3 };

static void usage(FILE *f);
void cli_usage(void) { usage(stderr); }

static void usage(FILE *f) {
  fputs("usage: cranesim run [SPEC.json] [-o result.json] [--csv result.csv] [--pretty]\n"
        "       cranesim validate SPEC.json\n"
        "       cranesim modes [SPEC.json]\n"
        "       cranesim study STUDY.json|rigid-vs-flexible|stiffness-by-fixing-point [-o "
        "out.json] [-j threads]\n"
        "       cranesim report [SPEC.json | --study STUDY.json|NAME] -o report.pdf|.html "
        "[--format pdf|html] [-j threads]\n"
        "       cranesim animate [SPEC.json] -o run.mp4|run.webm|scene.glb [--fps N] [--size WxH]\n"
        "         [--view V] [--speed X] [--exaggerate K] [--forces] [--trail] [--mode K]\n"
        "         (cranesim animate --help lists them)\n"
        "       cranesim example\n"
        "       cranesim worker --database URL [-j threads] [--lease S] [--exit-when-idle]\n"
        "         [--max-wall S] [--max-result-bytes B] [--max-attempts N]\n"
        "         (cranesim worker --help lists them)\n"
        "Options (--name=VALUE or --name VALUE):\n"
        "  -o, --output FILE  where the result, comparison or report goes (default: standard\n"
        "                     output; report: required)\n"
        "  --csv FILE         run: also the series as CSV (default: none)\n"
        "  --pretty           run: indented JSON (default: compact)\n"
        "  -j, --jobs N       study, report --study: threads (default: one per core)\n"
        "  --study STUDY      report: of a study (a file, '-' or a built-in name) instead of a\n"
        "                     spec (default: a spec)\n"
        "  --format pdf|html  report: the format (default: from the output's extension, else pdf)\n"

        "  -h, --help         this text\n"
        "Without SPEC the built-in reference crane is used; '-' reads standard input.\n"
        "Exit codes: 0 ok, 1 usage or I/O error, 2 invalid spec, 3 simulation failed.\n",
        f);
}

int cli_parse(int argc, char **argv, const char *allowed, int minarg, int maxarg, cli_opts *o) {
  static const struct option all[] = {{"output", required_argument, NULL, 'o'},
                                      {"csv", required_argument, NULL, 'c'},
                                      {"pretty", no_argument, NULL, 'p'},
                                      {"jobs", required_argument, NULL, 'j'},
                                      {"study", required_argument, NULL, 's'},
                                      {"format", required_argument, NULL, 'f'},
                                      {0, 0, 0, 0}};
  memset(o, 0, sizeof *o);
  o->threads = (int)sysconf(_SC_NPROCESSORS_ONLN);
  optind = 0; /* a fresh scan */
  for (int k; (k = getopt_long(argc + 1, argv - 1, "o:j:", all, NULL)) != -1;) {
    if (k == '?' || !strchr(allowed, k)) return usage(stderr), EXIT_USAGE;
    switch (k) {
    case 'o': o->out = optarg; break;
    case 'c': o->csv = optarg; break;
    case 'p': o->pretty = 1; break;
    case 'j': o->threads = atoi(optarg); break;
    case 's': o->study = optarg; break;
    default: o->format = optarg; break;
    }
  }
  o->arg = argv - 1 + optind; /* GNU getopt puts the positional ones last */
  o->narg = argc + 1 - optind;
  if (o->narg < minarg || o->narg > maxarg) return usage(stderr), EXIT_USAGE;
  return 0;
}

/* Writes len bytes to path (or stdout for NULL / "-"); 0 ok. */
int cli_write_all(const char *path, const char *buf, size_t len) {
  FILE *f = path && strcmp(path, "-") != 0 ? fopen(path, "wb") : stdout;
  if (!f) return -1;
  int ok = fwrite(buf, 1, len, f) == len;
  if (f != stdout)
    ok = fclose(f) == 0 && ok;
  else
    fflush(f);
  return ok ? 0 : -1;
}

/* Parses spec text (NULL = built-in) into *s; prints errors; exit code. */
int cli_load_spec(const char *path, cd_spec *s) {
  size_t len = 0;
  char *text = NULL;
  const char *json = cd_reference_spec_json();
  if (path) {
    text = cd_read_file(path, &len);
    if (!text) {
      fprintf(stderr, "cranesim: cannot read %s: %s\n", path, strerror(errno));
      return EXIT_USAGE;
    }
    json = text;
  } else {
    len = strlen(json);
  }
  cd_errors err;
  cd_errors_init(&err);
  cd_status st = cd_spec_parse(json, len, NULL, s, &err);
  free(text);
  int rc = 0;
  if (st == CD_EJSON) {
    fprintf(stderr, "%s:%d:%d: malformed JSON", path ? path : "(built-in)", err.line, err.column);
    for (int i = 0; i < err.n; i++) fprintf(stderr, ": %s", err.e[i].rule);
    fputc('\n', stderr);
    rc = EXIT_SPEC;
  } else if (st != CD_OK) {
    for (int i = 0; i < err.n; i++) fprintf(stderr, "%s: %s\n", err.e[i].path, err.e[i].rule);
    rc = EXIT_SPEC;
  }
  cd_errors_free(&err);
  return rc;
}

/* Compiles a model; prints errors; NULL on failure. */
cd_model *cli_compile(const cd_spec *s) {
  cd_errors err;
  cd_errors_init(&err);
  cd_model *m = cd_model_new(s, &err);
  for (int i = 0; i < err.n; i++) fprintf(stderr, "%s: %s\n", err.e[i].path, err.e[i].rule);
  cd_errors_free(&err);
  return m;
}

/* Reads and compiles the spec at path (NULL = built-in) into *m, printing
 * the errors; 0 or the exit code. */
int cli_load_model(const char *path, cd_model **m) {
  cd_spec s;
  *m = NULL;
  const int rc = cli_load_spec(path, &s);
  if (rc) return rc;
  *m = cli_compile(&s);
  cd_spec_free(&s);
  return *m ? 0 : EXIT_SPEC;
}

int cli_run_spec(const char *path, cd_model **m, cd_data **d, cd_result *r, cd_status *st) {
  *d = NULL;
  memset(r, 0, sizeof *r);
  const int rc = cli_load_model(path, m);
  if (rc) return rc;
  *d = cd_data_new(*m);
  *st = *d ? cd_simulate(*m, *d, r, NULL) : CD_ENOMEM;
  if (*st != CD_OK)
    fprintf(stderr, "cranesim: simulation failed (%s): %s\n", cd_status_name(*st),
            r->failure.message);
  return 0;
}

static int cmd_run(int argc, char **argv) {
  cli_opts op;
  if (cli_parse(argc, argv, "ocp", 0, 1, &op)) return EXIT_USAGE;
  const char *spec_path = op.narg ? op.arg[0] : NULL, *out = op.out, *csv = op.csv;
  const int pretty = op.pretty;
  cd_model *m;
  cd_data *d;
  cd_result r;
  cd_status st;
  int rc = cli_run_spec(spec_path, &m, &d, &r, &st);
  if (rc) return rc;
  cd_json_opts jo = {.indent = pretty ? 2 : 0, .with_series = 1};
  size_t len = 0;
  char *json = cd_result_json(m, &r, &jo, &len);
  if (!json || cli_write_all(out, json, len) != 0) {
    fprintf(stderr, "cranesim: cannot write the result%s%s\n", out ? " to " : "", out ? out : "");
    rc = EXIT_USAGE;
  }
  free(json);
  if (!rc && csv) {
    char *text = cd_result_csv(m, &r, &len);
    if (!text || cli_write_all(csv, text, len) != 0) {
      fprintf(stderr, "cranesim: cannot write %s\n", csv);
      rc = EXIT_USAGE;
    }
    free(text);
  }
  if (!rc && st != CD_OK) rc = EXIT_SIM;
  cd_result_free(&r);
  cd_data_free(d);
  cd_model_free(m);
  return rc;
}

static int cmd_validate(int argc, char **argv) {
  cli_opts op;
  if (cli_parse(argc, argv, "", 1, 1, &op)) return EXIT_USAGE;
  const char *path = op.arg[0];
  cd_model *m;
  const int rc = cli_load_model(path, &m);
  if (rc) return rc;
  const cd_spec *ms = cd_model_spec(m);
  int drives = 0;
  for (int p = 1; p < ms->nlink; p++) drives += ms->link[p].driven;
  printf("%s: valid (%d coordinates, %d drives, spec sha256 %s)\n", path, cd_model_ncoord(m),
         drives, ms->hash_hex);
  cd_model_free(m);
  return 0;
}

static int cmd_modes(int argc, char **argv) {
  cd_model *m;
  cli_opts op;
  if (cli_parse(argc, argv, "", 0, 1, &op)) return EXIT_USAGE;
  int rc = cli_load_model(op.narg ? op.arg[0] : NULL, &m);
  if (rc) return rc;
  cd_data *d = cd_data_new(m);
  cd_mode_set ms = {0};
  cd_failure fail = {0};
  const int room = d && cd_mode_set_alloc(m, &ms) == 0;
  cd_status st = room ? cd_modes_into(m, d, &ms, &fail) : CD_ENOMEM;
  if (st != CD_OK) {
    fprintf(stderr, "cranesim: %s\n", room ? fail.message : "out of memory");
    rc = EXIT_SIM;
  }
  const int n = room ? ms.nfree : 0;
  const double *f = ms.freq_hz, *shapes = ms.shapes;
  const int *coord = ms.coord;
  for (int k = 0; k < n && !rc; k++) {
    int big = 0;
    for (int i = 0; i < n; i++)
      if (fabs(shapes[n * i + k]) > fabs(shapes[n * big + k])) big = i;
    printf("mode %d: %.5f Hz (mostly %s)\n", k + 1, f[k], cd_model_coord_name(m, coord[big]));
  }
  if (room) cd_mode_set_free(&ms);
  cd_data_free(d);
  cd_model_free(m);
  return rc;
}

#ifndef CD_CLI_FULL
/* The commands that draw (report, animate) are in cranesim-full beside this
 * program, which links the renderer: cranesim links the engine alone, so
 * that run, validate, modes and study start without loading OSMesa's and
 * cairo's libraries (tens of milliseconds of dynamic linking). Replaces
 * this process by cranesim-full with the same arguments (every command
 * this program does not know goes there). */
static int exec_full(char **argv) {
  char path[4096];
  const ssize_t n = readlink("/proc/self/exe", path, sizeof path - 32);
  if (n <= 0) {
    fprintf(stderr, "cranesim: cannot find this program's folder: %s\n", strerror(errno));
    return EXIT_USAGE;
  }
  path[n] = 0;
  char *slash = strrchr(path, '/');
  char *name = slash ? slash + 1 : path; /* 32 bytes of room at least (readlink's bound) */
  snprintf(name, sizeof path - (size_t)(name - path), "cranesim-full");
  execv(path, argv);
  fprintf(stderr, "cranesim: %s needs %s (the commands that draw): %s\n", argv[1], path,
          strerror(errno));
  return EXIT_USAGE;
}
#endif

int main(int argc, char **argv) {
  if (argc < 2 || !strcmp(argv[1], "-h") || !strcmp(argv[1], "--help")) {
    usage(argc < 2 ? stderr : stdout);
    return argc < 2 ? EXIT_USAGE : 0;
  }
  if (!strcmp(argv[1], "--version")) {
    printf("cranesim %s\n", CD_VERSION);
    return 0;
  }
  if (!strcmp(argv[1], "run")) return cmd_run(argc - 2, argv + 2);
  if (!strcmp(argv[1], "validate")) return cmd_validate(argc - 2, argv + 2);
  if (!strcmp(argv[1], "modes")) return cmd_modes(argc - 2, argv + 2);
  if (!strcmp(argv[1], "study")) return cli_study(argc - 2, argv + 2);
  if (!strcmp(argv[1], "example")) {
    fputs(cd_reference_spec_json(), stdout);
    return 0;
  }
#ifdef CD_CLI_FULL
  /* the commands that draw or serve: only in cranesim-full */
  if (!strcmp(argv[1], "report")) return cli_report(argc - 2, argv + 2);
  if (!strcmp(argv[1], "animate")) return cli_animate(argc - 2, argv + 2);
  if (!strcmp(argv[1], "worker")) return cli_worker(argc - 2, argv + 2);
  usage(stderr);
  return EXIT_USAGE;
#else
  return exec_full(argv); /* report, animate, and the usage of an unknown command */
#endif
}
