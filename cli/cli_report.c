/* cranesim report: runs a spec (with its natural frequencies) or a study
 * and writes the engineering report as PDF or as one HTML file. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cdrender.h"
#include "cli.h"

enum { EXIT_USAGE = 1, EXIT_SPEC = 2, EXIT_SIM = 3 };

/* "pdf" or "html" from --format, else from the output's extension. */
static int want_html(const char *format, const char *out) {
  if (format) return !strcmp(format, "html");
  const char *dot = out ? strrchr(out, '.') : NULL;
  return dot && (!strcmp(dot, ".html") || !strcmp(dot, ".htm"));
}

/* Writes the report bytes; exit code. */
static int write_out(const char *out, unsigned char *bytes, size_t len, int rc) {
  if (rc != 0) {
    fprintf(stderr, "cranesim: the report could not be made (%d)\n", rc);
    return EXIT_USAGE;
  }
  if (cli_write_all(out, (const char *)bytes, len) != 0) {
    fprintf(stderr, "cranesim: cannot write %s\n", out);
    return EXIT_USAGE;
  }
  return 0;
}

/* Report of one spec: run, natural frequencies, report. */
static int spec_report(const char *path, const char *out, int html) {
  cd_model *m;
  cd_data *d;
  cd_result r;
  cd_status st;
  int rc = cli_run_spec(path, &m, &d, &r, &st);
  if (rc) return rc;
  cd_mode_set ms;
  cd_failure fail = {0};
  const int room = cd_mode_set_alloc(m, &ms) == 0;
  cd_report_modes modes = {.status = d && room ? cd_modes_into(m, d, &ms, &fail) : CD_ENOMEM};
  modes.nfree = ms.nfree;
  modes.freq_hz = ms.freq_hz;
  modes.shapes = ms.shapes;
  modes.coord = ms.coord;
  modes.message = fail.message;
  cd_renderer *ren = cd_render_new();
  if (!ren) fprintf(stderr, "cranesim: no 3D renderer; the report has charts only\n");
  unsigned char *bytes = NULL;
  size_t len = 0;
  if (r.n > 0) {
    int k = html ? cd_report_html(ren, m, &r, &modes, NULL, &bytes, &len)
                 : cd_report_pdf(ren, m, &r, &modes, NULL, &bytes, &len);
    rc = write_out(out, bytes, len, k);
  } else {
    fprintf(stderr, "cranesim: no samples to report\n");
    rc = EXIT_SIM;
  }
  free(bytes);
  cd_render_free(ren);
  if (room) cd_mode_set_free(&ms);
  cd_result_free(&r);
  cd_data_free(d);
  cd_model_free(m);
  return rc ? rc : st != CD_OK ? EXIT_SIM : 0;
}

/* Report of a study: every variant and twin run, then the report. */
static int study_report(const char *path, const char *out, int html, int threads) {
  cd_study st;
  int rc = cli_study_load(path, &st);
  if (rc) return rc;
  cli_runs *runs = cli_study_run(&st, threads);
  if (!runs) {
    cd_study_free(&st);
    return EXIT_USAGE;
  }
  const cd_study_item *items = cli_runs_items(runs);
  cd_renderer *ren = cd_render_new();
  unsigned char *bytes = NULL;
  size_t len = 0;
  int k = html ? cd_report_study_html(ren, &st, items, items + st.nvariant, NULL, &bytes, &len)
               : cd_report_study_pdf(ren, &st, items, items + st.nvariant, NULL, &bytes, &len);
  rc = write_out(out, bytes, len, k);
  int failed = 0;
  for (int i = 0; i < st.nvariant + st.ntwin; i++) failed += items[i].status != CD_OK;
  if (!rc && failed) {
    fprintf(stderr, "cranesim report: %d of %d runs failed\n", failed, st.nvariant + st.ntwin);
    rc = EXIT_SIM;
  }
  free(bytes);
  cd_render_free(ren);
  cli_runs_free(runs);
  cd_study_free(&st);
  return rc;
}

/* cranesim report: arguments, then the run or the study. */
int cli_report(int argc, char **argv) {
  cli_opts op;
  if (cli_parse(argc, argv, "osfj", 0, 1, &op)) return EXIT_USAGE;
  const char *spec = op.narg ? op.arg[0] : NULL, *study = op.study, *out = op.out,
             *format = op.format;
  const int threads = op.threads;
  if (!out || (spec && study) ||
      (format && strcmp(format, "pdf") != 0 && strcmp(format, "html") != 0)) {
    cli_usage();
    return EXIT_USAGE;
  }
  const int html = want_html(format, out);
  return study ? study_report(study, out, html, threads) : spec_report(spec, out, html);
}
