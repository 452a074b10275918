/* One run of a study: the variant's (or twin's) spec text compiled and run,
 * with the same statuses and messages wherever a study is run (cranesim
 * study, the service's studies). */
#include <stdio.h>
#include <string.h>

#include "cranedyn.h"

/* The first error as "path: rule" (nothing when there is none). */
static void first_error(char *out, size_t n, const cd_errors *err) {
  if (err->n > 0) snprintf(out, n, "%s: %s", err->e[0].path, err->e[0].rule);
}

void cd_study_run_item(const cd_study *st, int i, const cd_run_opts *o, cd_study_run *run) {
  cd_study_run_spec(i < st->nvariant ? st->v[i].spec_json : st->twin_json[i - st->nvariant], o,
                    run);
}

void cd_study_run_spec(const char *json, const cd_run_opts *o, cd_study_run *run) {
  memset(run, 0, sizeof *run);
  run->item.message = run->message;
  cd_spec s;
  cd_errors err;
  cd_errors_init(&err);
  run->item.status = cd_spec_parse(json, strlen(json), NULL, &s, &err);
  if (run->item.status == CD_OK) {
    run->m = cd_model_new(&s, &err);
    cd_spec_free(&s);
    cd_data *d = run->m ? cd_data_new(run->m) : NULL;
    if (d) {
      run->item.status = cd_simulate(run->m, d, &run->r, o);
      snprintf(run->message, sizeof run->message, "%s", run->r.failure.message);
      run->item.r = &run->r;
    } else {
      run->item.status = run->m ? CD_ENOMEM : CD_ESPEC;
      if (run->m) snprintf(run->message, sizeof run->message, "out of memory");
    }
    cd_data_free(d);
  }
  if (!run->m) first_error(run->message, sizeof run->message, &err);
  run->item.m = run->m;
  cd_errors_free(&err);
}

void cd_study_run_free(cd_study_run *run) {
  cd_result_free(&run->r);
  cd_model_free(run->m);
  run->m = NULL;
  run->item.m = NULL;
  run->item.r = NULL;
}
