/* A study spread over a fleet (a shared queue: PostgreSQL). The instance
 * that accepts a study commits it with one job per run (every variant and
 * every rigid twin, studies.c commit_spread); any instance's workers and
 * any `cranesim worker` claim those runs like simulations (leased, renewed,
 * fenced on the attempt, given up after --max-attempts). A variant is
 * claimable once its twin has ended: the twin keeps its tracked points'
 * series as a blob ("points"), and the variant's worker computes its
 * deviation from them. Each run keeps its summary ("result": the result
 * without series, the bytes the comparison quotes) and "meta" (status,
 * message, spec hash, samples, the deviation's text). Once every run has
 * ended the study itself is claimable: its job reads the runs back and
 * writes the comparison (cd_study_json, the same bytes as a study run in
 * one process) and the study's meta, then ends it; each instance serves it
 * from the store. */
#include "http_internal.h"

#include <cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef struct {
  cd_persist *p;
  cd_db_job j;
} fleet_job;

/* The tracked points of a run as the "points" blob: n, npoint (ints),
 * then t (n doubles) and points (n x npoint x 3 doubles), in this machine's
 * byte order (a fleet shares one engine build, so one architecture). */
static char *points_blob(const cd_result *r, size_t *len) {
  const size_t nt = (size_t)r->n, np = nt * (size_t)r->npoint * 3;
  *len = 2 * sizeof(int) + (nt + np) * sizeof(double);
  char *b = malloc(*len);
  if (!b) return NULL;
  memcpy(b, &r->n, sizeof(int));
  memcpy(b + sizeof(int), &r->npoint, sizeof(int));
  memcpy(b + 2 * sizeof(int), r->t, nt * sizeof(double));
  memcpy(b + 2 * sizeof(int) + nt * sizeof(double), r->points, np * sizeof(double));
  return b;
}

/* The deviation's text of run (a variant that ran to the end) from its
 * twin's points blob (twin id), or NULL when the twin has none. */
static char *deviation(cd_db *db, const char *twin, const cd_study_run *run) {
  char *b = NULL;
  size_t len = 0;
  if (db->ops->blob_get(db, twin, "points", &b, &len) != CD_DB_OK) return NULL;
  cd_result tw;
  memset(&tw, 0, sizeof tw);
  char *text = NULL;
  if (len >= 2 * sizeof(int)) {
    memcpy(&tw.n, b, sizeof(int));
    memcpy(&tw.npoint, b + sizeof(int), sizeof(int));
  }
  const size_t want =
      2 * sizeof(int) + ((size_t)tw.n + (size_t)tw.n * (size_t)tw.npoint * 3) * sizeof(double);
  if (tw.n > 0 && tw.npoint >= 0 && len == want) {
    tw.t = malloc((size_t)tw.n * sizeof(double));
    tw.points = malloc((size_t)tw.n * (size_t)tw.npoint * 3 * sizeof(double) + 1);
    const int np = run->r.npoint;
    double *per = calloc((size_t)(np ? np : 1), sizeof *per);
    if (tw.t && tw.points && per) {
      memcpy(tw.t, b + 2 * sizeof(int), (size_t)tw.n * sizeof(double));
      memcpy(tw.points, b + 2 * sizeof(int) + (size_t)tw.n * sizeof(double),
             (size_t)tw.n * (size_t)tw.npoint * 3 * sizeof(double));
      const double all = cd_result_deviation(&run->r, &tw, per);
      if (all >= 0) text = cd_study_deviation_json(cd_model_spec(run->m), per, np, all);
    }
    free(per);
    free(tw.t);
    free(tw.points);
  }
  free(b);
  return text;
}

double cd_fleet_study_bytes(const cd_study *st) {
  double b = 0;
  for (int i = 0; i < st->nvariant; i++) b += (double)strlen(st->v[i].spec_json);
  for (int t = 0; t < st->ntwin; t++) {
    b += (double)strlen(st->twin_json[t]);
    cd_spec s;
    cd_errors err;
    cd_errors_init(&err);
    if (cd_spec_parse(st->twin_json[t], strlen(st->twin_json[t]), NULL, &s, &err) == CD_OK) {
      b += cd_result_points_bytes(&s);
      cd_spec_free(&s);
    }
    cd_errors_free(&err);
  }
  return b;
}

double cd_study_limit_wall(cd_db *db, const char *study) {
  char *b = NULL;
  size_t len = 0;
  if (db->ops->blob_get(db, study, "limits", &b, &len) != CD_DB_OK) return 0;
  cJSON *o = cJSON_Parse(b);
  free(b);
  const double x = cJSON_GetNumberValue(cJSON_GetObjectItemCaseSensitive(o, "max_study_wall"));
  cJSON_Delete(o);
  return x > 0 ? x : 0;
}

/* The wall time run j (claimed) may take: cfg's --max-wall, and no more
 * than its study has left of the --max-study-wall it was posted with,
 * counted from the study's creation to the run's claim (both on the
 * database's clock, so that no instance's clock matters). 0 with *cut = 1
 * when nothing is left (the run is not run, as in one process). */
static double wall_left(cd_db *db, const cd_db_job *j, double max_wall, double *limit, int *cut) {
  *cut = 0;
  *limit = cd_study_limit_wall(db, j->parent);
  if (*limit <= 0) return max_wall;
  cd_db_job st;
  if (db->ops->job_get(db, j->parent, &st) != CD_DB_OK) return max_wall;
  double left = *limit - (j->started - st.created);
  cd_db_job_free(&st);
  if (left <= 0) {
    *cut = 1;
    return 0;
  }
  if (left < 0.001) left = 0.001;
  return max_wall > 0 && max_wall < left ? max_wall : left;
}

/* Job: runs one run of a spread study and publishes its end. */
static void run_job(void *arg, cd_renderer **rend, const int size[2]) {
  (void)rend, (void)size;
  fleet_job *f = arg;
  cd_persist *p = f->p;
  cd_db *db = cd_persist_db(p);
  const cd_server_config *cfg = cd_persist_config(p);
  const double t0 = cd_clock_s();
  cd_study_run run;
  char msg[400] = "";
  double series, limit;
  int cut;
  const double wall = wall_left(db, &f->j, cfg->max_wall, &limit, &cut);
  if (cut) {
    memset(&run, 0, sizeof run);
    run.item.status = CD_ELIMIT;
    cd_study_wall_message(run.message, sizeof run.message, limit);
  } else if (cd_study_over_result(f->j.spec, cfg->max_result_bytes, &series, msg, sizeof msg)) {
    memset(&run, 0, sizeof run);
    run.item.status = CD_ELIMIT;
    snprintf(run.message, sizeof run.message, "%s", msg);
  } else {
    cd_run_opts o = {NULL, NULL, wall, 0};
    cd_study_run_spec(f->j.spec, &o, &run);
  }
  const cd_status st = run.item.status;
  cd_json_opts jo = {0, 0};
  size_t slen = 0, plen = 0;
  char *summary = run.item.r ? cd_result_json(run.m, &run.r, &jo, &slen) : NULL;
  char *dev =
      f->j.dep[0] && st == CD_OK && run.m && run.r.n > 0 ? deviation(db, f->j.dep, &run) : NULL;
  char *points =
      !strcmp(f->j.hash, "rigid-twin") && run.r.n > 0 ? points_blob(&run.r, &plen) : NULL;
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "status", cd_status_name(st));
  cJSON_AddStringToObject(o, "message", run.message);
  cJSON_AddStringToObject(o, "hash", run.m ? cd_model_spec(run.m)->hash_hex : "");
  cJSON_AddNumberToObject(o, "samples", run.r.n);
  if (dev) cJSON_AddStringToObject(o, "deviation", dev);
  if (cut) cJSON_AddTrueToObject(o, "cut");
  char *meta = cJSON_PrintUnformatted(o);
  cJSON_Delete(o);
  cd_db_blob b[3];
  int nb = 0;
  if (meta) b[nb++] = (cd_db_blob){"meta", meta, strlen(meta)};
  if (summary) b[nb++] = (cd_db_blob){"result", summary, slen};
  if (points) b[nb++] = (cd_db_blob){"points", points, plen};
  /* out of memory: the run ends without its meta, and the comparison says so */
  int rc =
      cd_persist_end_job(p, f->j.id, f->j.attempts, CD_DB_DONE,
                         st == CD_OK && meta ? NULL : cd_status_name(meta ? st : CD_ENOMEM), b, nb);
  if (rc != CD_DB_OK && rc != CD_DB_STALE)
    fprintf(stderr, "crane-server: store: end of study run %s failed: %s\n", f->j.id, db->err);
  cd_metrics_work(cd_persist_metrics_of(p), CD_WORK_STUDY_RUN, cd_clock_s() - t0);
  free(meta);
  free(summary);
  free(dev);
  free(points);
  cd_study_run_free(&run);
  cd_persist_ran(p, 1);
  cd_db_job_free(&f->j);
  free(f);
}

/* A string member of o (or ""). */
static const char *str(const cJSON *o, const char *key) {
  const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
  return cJSON_IsString(v) ? v->valuestring : "";
}

/* Run k's item read back from the store into it (its texts malloc'd into
 * texts[0..2]: message, summary, deviation), and its sample count; *cut
 * set when the study's --max-study-wall left it unrun. */
static int read_run(cd_db *db, const char *id, cd_study_item *it, char *texts[3], int *cut) {
  char *meta = NULL, *summary = NULL;
  size_t len = 0;
  cJSON *o = NULL;
  if (db->ops->blob_get(db, id, "meta", &meta, &len) == CD_DB_OK) o = cJSON_Parse(meta);
  free(meta);
  int samples = 0;
  if (o) {
    it->status = cd_status_of(str(o, "status"));
    texts[0] = strdup(str(o, "message"));
    if (*str(o, "deviation")) texts[2] = strdup(str(o, "deviation"));
    samples = (int)cJSON_GetNumberValue(cJSON_GetObjectItemCaseSensitive(o, "samples"));
    if (cJSON_IsTrue(cJSON_GetObjectItemCaseSensitive(o, "cut"))) *cut = 1;
    cJSON_Delete(o);
    if (db->ops->blob_get(db, id, "result", &summary, &len) == CD_DB_OK) texts[1] = summary;
  } else {
    /* given up (attempts used up) or ended without its meta */
    cd_db_job j;
    it->status = CD_ECANCEL;
    if (db->ops->job_get(db, id, &j) == CD_DB_OK) {
      texts[0] = strdup(j.error[0] ? j.error : "the run ended without its result");
      cd_db_job_free(&j);
    }
  }
  it->message = texts[0] ? texts[0] : "";
  it->summary_json = texts[1];
  it->deviation_json = texts[2];
  it->deviation = -1;
  return samples;
}

/* Job: writes the comparison of a spread study whose runs all ended and
 * publishes the study's end. */
static void compare_job(void *arg, cd_renderer **rend, const int size[2]) {
  (void)rend, (void)size;
  fleet_job *f = arg;
  cd_persist *p = f->p;
  cd_db *db = cd_persist_db(p);
  cd_study st;
  cd_errors err;
  cd_errors_init(&err);
  char why[800] = "";
  char(*ids)[33] = NULL;
  int n = 0, ended = 0, failed = 0, running = 0;
  cd_status prc = cd_study_parse(f->j.spec, f->j.spec_len, NULL, &st, &err);
  if (prc != CD_OK)
    snprintf(why, sizeof why, "the study no longer parses with this build: %s: %s",
             err.n ? err.e[0].path : "", err.n ? err.e[0].rule : cd_status_name(prc));
  cd_errors_free(&err);
  if (!why[0] && db->ops->study_parts(db, f->j.id, &ended, &failed, &running, &ids, &n) != CD_DB_OK)
    snprintf(why, sizeof why, "reading the study's runs: %s", db->err);
  else if (!why[0] && n != st.nvariant + st.ntwin)
    snprintf(why, sizeof why, "the store holds %d runs of this study's %d", n,
             st.nvariant + st.ntwin);
  char *json = NULL, meta[192];
  size_t jlen = 0;
  if (!why[0]) {
    cd_study_item *it = calloc((size_t)(n ? n : 1), sizeof *it);
    char *(*texts)[3] = calloc((size_t)(n ? n : 1), sizeof *texts);
    int overlay = 0, bad = 0, cut = 0;
    for (int i = 0; it && texts && i < n; i++) {
      const int samples = read_run(db, ids[i], &it[i], texts[i], &cut);
      if (i < st.nvariant && overlay < CD_STUDY_OVERLAY && it[i].status == CD_OK && samples > 0)
        overlay++;
      bad += it[i].status != CD_OK;
    }
    json = it && texts ? cd_study_json(&st, it, it + st.nvariant, &jlen) : NULL;
    if (!json) snprintf(why, sizeof why, "out of memory writing the comparison");
    struct timespec now;
    clock_gettime(CLOCK_REALTIME, &now);
    const double wall = (double)now.tv_sec + (double)now.tv_nsec * 1e-9 - f->j.created;
    /* as a study of one process writes it; cut 1: by --max-study-wall */
    snprintf(meta, sizeof meta,
             "{\"wall_s\":%.17g,\"failed\":%d,\"overlay\":%d,\"cut\":%d,\"max_study_wall\":%.17g}",
             wall, bad, overlay, cut, cd_study_limit_wall(db, f->j.id));
    for (int i = 0; texts && i < n; i++)
      for (int k = 0; k < 3; k++) free(texts[i][k]);
    free(texts);
    free(it);
  }
  if (prc == CD_OK) cd_study_free(&st);
  free(ids);
  cd_db_blob b[2] = {{"result", json, jlen}, {"meta", meta, json ? strlen(meta) : 0}};
  int rc = cd_persist_end_job(p, f->j.id, f->j.attempts, json ? CD_DB_DONE : CD_DB_FAILED,
                              json ? NULL : why, b, json ? 2 : 0);
  if (rc != CD_DB_OK && rc != CD_DB_STALE)
    fprintf(stderr, "crane-server: store: end of study %s failed: %s\n", f->j.id, db->err);
  free(json);
  cd_persist_ran(p, 0);
  cd_db_job_free(&f->j);
  free(f);
}

int cd_fleet_submit(cd_persist *p, cd_pool *pool, cd_db_job *j) {
  fleet_job *f = malloc(sizeof *f);
  if (!f) return -1;
  f->p = p;
  f->j = *j;
  j->spec = NULL; /* moved */
  if (cd_pool_call(pool, j->kind == CD_DB_RUN ? run_job : compare_job, f) == 0) return 0;
  j->spec = f->j.spec;
  free(f);
  return -1;
}
