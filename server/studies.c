/* The studies routes. A study run is a cd_sim entry of the studies store
 * whose ext is the expanded study and its runs in bounded memory
 * (cd_study_runs: every variant, then every rigid twin; each run's
 * deviation from its twin computed as both end, series kept only by the
 * first MAX_OVERLAY variants that ran). Its runs go to the worker pool one
 * per job, in cd_study_runs_order: a job takes the next run, runs it, and
 * queues itself again at the back, so that other requests interleave and
 * idle workers join in; when the queue has no room it goes on in place.
 * The run that finishes last writes the comparison (cd_study_runs_json)
 * and marks the entry done. Overlay charts and each variant's full result
 * (run again when its series were dropped) are made by workers on first
 * request and kept in the entry. */
#include "http_internal.h"

#include <cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define API "/api/v1"

enum { NCHART = 4, MAX_OVERLAY = CD_STUDY_OVERLAY };
static const char *const chart_names[NCHART] = {"z", "drives", "supports", "base"};

/* What the stored comparison says of a run of a study loaded from the
 * store: its status and message, and whether it has a result. */
typedef struct {
  cd_status status;
  char *message;
  int has_result;
} stored_run;

/* The variants route's document of one variant, made on demand. */
typedef struct {
  struct vdoc *doc; /* (mu) */
  int doc_pending;  /* (mu) */
} run;

/* A variant's document, shared by the study's cache and the responses
 * sending it: the cache is bounded in bytes and may drop a document while
 * a response still sends it. */
typedef struct vdoc {
  atomic_int refs;
  size_t len;
  char text[];
} vdoc;

static void vdoc_unref(void *p) {
  vdoc *d = p;
  if (d && atomic_fetch_sub(&d->refs, 1) == 1) free(d);
}

typedef struct {
  cd_study st;
  int n; /* variants + twins */
  cd_study_runs *rs;
  const cd_study_item *items; /* of rs, once done */
  run *runs;                  /* (nvariant) */
  atomic_int next, done, failed;
  cd_pool *pool;
  cd_metrics *metrics;
  double max_wall;
  double max_result, max_study; /* bytes: --max-result-bytes, --max-study-bytes */
  double max_study_wall;        /* s of the whole study, 0 = none */
  atomic_llong series_bytes;    /* reserved by the runs under way */
  atomic_int cut;               /* why the rest was not run: CUT_* */
  size_t doc_bytes;             /* of the cached variant documents (mu) */
  double t0, wall_s;
  char *json; /* the comparison, once done */
  size_t json_len;
  char *csv; /* the result.csv route's table, made on first request (mu) */
  size_t csv_len;
  cd_png png[NCHART]; /* (mu) */
  cd_persist *persist;
  int overlay_n;                /* runs the charts overlay (set when done) */
  int runs_missing;             /* (runs_mu) loaded from the store without its runs */
  int from_store;               /* ended when loaded: its runs are made again only as needed */
  stored_run *stored;           /* (runs_mu) of its comparison, read on first need (n) */
  cd_study_run ov[MAX_OVERLAY]; /* (runs_mu) the runs its charts overlay, made again */
  int ov_idx[MAX_OVERLAY], nov, ov_made; /* (runs_mu) */
  pthread_mutex_t runs_mu;
} study_run;

/* Frees a study run (the entry's ext). */
static void study_free(void *p) {
  study_run *sr = p;
  for (int i = 0; sr->runs && i < sr->st.nvariant; i++) vdoc_unref(sr->runs[i].doc);
  cd_study_runs_free(sr->rs);
  for (int k = 0; k < NCHART; k++) free(sr->png[k].buf);
  for (int i = 0; sr->stored && i < sr->n; i++) free(sr->stored[i].message);
  free(sr->stored);
  for (int k = 0; k < sr->nov; k++) cd_study_run_free(&sr->ov[k]);
  free(sr->runs);
  free(sr->json);
  free(sr->csv);
  cd_study_free(&sr->st);
  pthread_mutex_destroy(&sr->runs_mu);
  free(sr);
}

/* The first runs that kept their samples (the first that ran to the
 * end), as the overlay charts take them; the study must be done. */
static int overlay_runs(study_run *sr, int *idx) {
  int k = 0;
  for (int i = 0; sr->items && i < sr->st.nvariant && k < MAX_OVERLAY; i++)
    if (sr->items[i].m && sr->items[i].r && sr->items[i].r->n > 0) idx[k++] = i;
  return k;
}

/* The outcome of every run by the stored comparison (runs_mu held; NULL
 * out of memory or when it does not parse). */
static const stored_run *stored_of(study_run *sr) {
  if (sr->stored || !sr->json) return sr->stored;
  cJSON *o = cJSON_ParseWithLength(sr->json, sr->json_len);
  const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, "variants"),
              *t = cJSON_GetObjectItemCaseSensitive(o, "rigid_twins");
  stored_run *sd = calloc((size_t)(sr->n ? sr->n : 1), sizeof *sd);
  if (sd && cJSON_GetArraySize(v) == sr->st.nvariant && cJSON_GetArraySize(t) == sr->st.ntwin) {
    for (int i = 0; i < sr->n; i++) {
      const cJSON *r = cJSON_GetArrayItem(i < sr->st.nvariant ? v : t,
                                          i < sr->st.nvariant ? i : i - sr->st.nvariant);
      const cJSON *st = cJSON_GetObjectItemCaseSensitive(r, "status"),
                  *msg = cJSON_GetObjectItemCaseSensitive(r, "message");
      sd[i].status = cJSON_IsString(st) ? cd_status_of(st->valuestring) : CD_ECANCEL;
      sd[i].message = strdup(cJSON_IsString(msg) ? msg->valuestring : "");
      sd[i].has_result = cJSON_IsObject(cJSON_GetObjectItemCaseSensitive(r, "result"));
    }
    sr->stored = sd;
  } else {
    free(sd);
  }
  cJSON_Delete(o);
  return sr->stored;
}

/* Is stored run sd to be made again: it ran, and not cut short by a limit
 * (whose point of stop depended on the time it had: such a run keeps the
 * status and message it had, without its series)? */
static int run_again(const stored_run *sd) {
  return sd->status == CD_OK || (sd->has_result && sd->status != CD_ELIMIT);
}

/* Makes the runs of a study loaded from the store again (deterministic:
 * the same results), in the calling worker, the first time a report needs
 * them all: the entry's fresh cd_study_runs runs those that ran (the
 * others end as the stored comparison says, unrun), in bounded memory as
 * the first time. */
static void need_runs(study_run *sr) {
  pthread_mutex_lock(&sr->runs_mu);
  if (sr->runs_missing) {
    const stored_run *sd = stored_of(sr);
    for (int k = 0; k < sr->n; k++) {
      const int i = cd_study_runs_order(sr->rs, k);
      if (!sd || run_again(&sd[i]))
        cd_study_runs_run(sr->rs, i);
      else
        cd_study_runs_skip(sr->rs, i, sd[i].status, sd[i].message);
    }
    sr->items = cd_study_runs_items(sr->rs);
    sr->runs_missing = 0;
  }
  pthread_mutex_unlock(&sr->runs_mu);
}

/* The runs the charts of a study loaded from the store overlay, made
 * again once (runs_mu): the first MAX_OVERLAY variants that ran to the
 * end by the stored comparison, and only them (at most MAX_OVERLAY runs of
 * --max-wall each, not the study). */
static void need_overlay(study_run *sr) {
  pthread_mutex_lock(&sr->runs_mu);
  const stored_run *sd = sr->ov_made ? NULL : stored_of(sr);
  cd_run_opts o = {NULL, NULL, sr->max_wall, 0};
  for (int i = 0; sd && i < sr->st.nvariant && sr->nov < MAX_OVERLAY; i++) {
    if (sd[i].status != CD_OK) continue;
    cd_study_run *r = &sr->ov[sr->nov];
    cd_study_run_item(&sr->st, i, &o, r);
    if (r->item.status == CD_OK && r->m && r->r.n > 0)
      sr->ov_idx[sr->nov++] = i;
    else
      cd_study_run_free(r);
  }
  sr->ov_made = 1;
  pthread_mutex_unlock(&sr->runs_mu);
}

/* The items of every run: variants first, then twins (malloc'd); the
 * study must be done. */
cd_study_item *cd_study_items(cd_sim *s, const cd_study **st) {
  study_run *sr = s->ext;
  need_runs(sr);
  cd_study_item *it = calloc((size_t)(sr->n ? sr->n : 1), sizeof *it);
  if (!it || !sr->items) {
    free(it);
    return NULL;
  }
  for (int i = 0; i < sr->n; i++) it[i] = sr->items[i];
  *st = &sr->st;
  return it;
}

/* Writes the comparison and publishes the end of the study. */
static void finish(cd_sim *s, study_run *sr) {
  sr->json = cd_study_runs_json(sr->rs, &sr->json_len);
  sr->items = cd_study_runs_items(sr->rs);
  sr->wall_s = cd_clock_s() - sr->t0;
  int idx[MAX_OVERLAY];
  sr->overlay_n = overlay_runs(sr, idx);
  char meta[192];
  snprintf(meta, sizeof meta,
           "{\"wall_s\":%.17g,\"failed\":%d,\"overlay\":%d,\"cut\":%d,\"max_study_wall\":%.17g}",
           sr->wall_s, atomic_load(&sr->failed), sr->overlay_n, atomic_load(&sr->cut),
           sr->max_study_wall);
  cd_db_blob b[2] = {{"result", sr->json, sr->json_len}, {"meta", meta, strlen(meta)}};
  cd_persist_end(sr->persist, s, sr->json != NULL, "out of memory writing the comparison", b,
                 sr->json ? 2 : 0);
  pthread_mutex_lock(&s->mu);
  s->state = sr->json ? CD_SIM_DONE : CD_SIM_FAILED;
  if (!sr->json)
    snprintf(s->res.failure.message, sizeof s->res.failure.message,
             "out of memory writing the comparison");
  pthread_mutex_unlock(&s->mu);
}

/* Is the result of the run of spec json over max_result bytes? Then it
 * fails with the limit (msg), unrun; *series: the bytes of its series (-1:
 * json does not parse, which cd_study_run_item reports). */
int cd_study_over_result(const char *json, double max_result, double *series, char *msg,
                         size_t msize) {
  cd_spec s;
  cd_errors err;
  cd_errors_init(&err);
  int parsed = cd_spec_parse(json, strlen(json), NULL, &s, &err) == CD_OK;
  cd_errors_free(&err);
  *series = -1;
  if (!parsed) return 0; /* cd_study_run_item reports it */
  double one = cd_result_estimate(&s);
  *series = cd_result_series_bytes(&s);
  cd_spec_free(&s);
  if (max_result > 0 && one > max_result) {
    snprintf(msg, msize,
             "not run: its result would take about %.0f bytes, over this server's limit "
             "--max-result-bytes %.0f",
             one, max_result);
    return 1;
  }
  return 0;
}

/* Is run i's result over --max-result-bytes, or would it take the study
 * over --max-study-bytes (the series the study holds, those of the runs
 * under way and its own)? Then it fails with the limit, unrun; else its
 * series are reserved in *reserved until it has run. */
static int over_limits(study_run *sr, int i, char *msg, size_t msize, long long *reserved) {
  const char *json =
      i < sr->st.nvariant ? sr->st.v[i].spec_json : sr->st.twin_json[i - sr->st.nvariant];
  double series;
  if (cd_study_over_result(json, sr->max_result, &series, msg, msize)) return 1;
  if (series < 0) return 0;
  if (sr->max_study > 0) {
    long long add = (long long)series;
    long long was = atomic_fetch_add(&sr->series_bytes, add);
    if ((double)was + (double)cd_study_runs_held_bytes(sr->rs) + series > sr->max_study) {
      atomic_fetch_sub(&sr->series_bytes, add);
      snprintf(msg, msize,
               "not run: its series (about %.0f bytes) would take the study's over this "
               "server's limit --max-study-bytes %.0f",
               series, sr->max_study);
      return 1;
    }
    *reserved = add;
  }
  return 0;
}

enum { CUT_NONE, CUT_WALL, CUT_STOP }; /* the study meta's "cut" (study_fleet.c: 1) */

/* Should the study stop before its next run: over --max-study-wall, or the
 * server stopping (SIGTERM)? The runs done are kept; the rest are marked. */
static int cut_now(study_run *sr) {
  int why = atomic_load(&sr->cut);
  if (why) return why;
  if (sr->max_study_wall > 0 && cd_clock_s() - sr->t0 >= sr->max_study_wall)
    why = CUT_WALL;
  else if (cd_pool_closing(sr->pool))
    why = CUT_STOP;
  if (why) atomic_store(&sr->cut, why);
  return why;
}

void cd_study_wall_message(char *msg, size_t msize, double limit) {
  snprintf(msg, msize, "not run: the study went over this server's limit --max-study-wall %g s",
           limit);
}

/* Ends run i as not run because the study was cut; its status. */
static cd_status mark_cut(study_run *sr, int i, int why) {
  char msg[160];
  if (why == CUT_WALL)
    cd_study_wall_message(msg, sizeof msg, sr->max_study_wall);
  else
    snprintf(msg, sizeof msg, "not run: the server was stopping (SIGTERM)");
  return cd_study_runs_skip(sr->rs, i, why == CUT_WALL ? CD_ELIMIT : CD_ECANCEL, msg);
}

/* Runs run i: cut, over a byte limit, or given --max-wall and no more than
 * the study has left. */
static cd_status run_one(study_run *sr, int i) {
  const int why = cut_now(sr);
  if (why) return mark_cut(sr, i, why);
  char msg[400];
  long long reserved = 0;
  if (over_limits(sr, i, msg, sizeof msg, &reserved))
    return cd_study_runs_skip(sr->rs, i, CD_ELIMIT, msg);
  double wall = sr->max_wall;
  if (sr->max_study_wall > 0) {
    double left = sr->max_study_wall - (cd_clock_s() - sr->t0);
    if (left < 0.001) left = 0.001;
    if (!(wall > 0) || left < wall) wall = left;
  }
  cd_run_opts o = {NULL, NULL, wall, 0};
  const cd_status st = cd_study_runs_run_with(sr->rs, i, &o);
  /* what it still holds is counted by cd_study_runs_held_bytes now */
  atomic_fetch_sub(&sr->series_bytes, reserved);
  return st;
}

/* Job: runs the next runs of the study; arg is the entry (one reference,
 * handed on to the job it queues). */
static void lane(void *arg, cd_renderer **r, const int size[2]) {
  (void)r, (void)size;
  cd_sim *s = arg;
  study_run *sr = s->ext;
  for (;;) {
    const int i = atomic_fetch_add(&sr->next, 1);
    if (i >= sr->n) break;
    pthread_mutex_lock(&s->mu);
    int first = s->state == CD_SIM_QUEUED;
    if (first) s->state = CD_SIM_RUNNING;
    pthread_mutex_unlock(&s->mu);
    if (first) cd_persist_started(sr->persist, s);
    if (first) cd_sim_notify(s);
    const double t0 = cd_clock_s();
    const cd_status st = run_one(sr, cd_study_runs_order(sr->rs, i));
    cd_metrics_work(sr->metrics, CD_WORK_STUDY_RUN, cd_clock_s() - t0);
    if (st != CD_OK) atomic_fetch_add(&sr->failed, 1);
    const int done = atomic_fetch_add(&sr->done, 1) + 1;
    atomic_store(&s->progress, (double)done / sr->n);
    if (done == sr->n) finish(s, sr);
    cd_sim_notify(s);
    if (atomic_load(&sr->next) >= sr->n) break;
    if (cd_pool_call(sr->pool, lane, s) == 0) return;
  }
  cd_sim_unref(s);
}

/* A study entry (queued) for st, which it takes; NULL when out of memory. */
static cd_sim *study_new(cd_study *st, cd_pool *pool, cd_metrics *metrics,
                         const cd_server_config *cfg, cd_persist *persist) {
  study_run *sr = calloc(1, sizeof *sr);
  cd_spec none;
  memset(&none, 0, sizeof none);
  cd_sim *s = sr ? cd_sim_new(&none, NULL) : NULL;
  if (sr) {
    pthread_mutex_init(&sr->runs_mu, NULL);
    sr->st = *st;
    memset(st, 0, sizeof *st);
    sr->n = sr->st.nvariant + sr->st.ntwin;
    sr->runs = calloc((size_t)(sr->st.nvariant ? sr->st.nvariant : 1), sizeof *sr->runs);
    cd_run_opts o = {NULL, NULL, cfg->max_wall, 0};
    if (sr->runs) sr->rs = cd_study_runs_new(&sr->st, MAX_OVERLAY, &o);
  }
  if (!s || !sr->runs || !sr->rs) {
    if (sr)
      study_free(sr);
    else
      cd_study_free(st);
    cd_sim_unref(s);
    return NULL;
  }
  sr->pool = pool;
  sr->metrics = metrics;
  sr->max_wall = cfg->max_wall;
  sr->max_result = cfg->max_result_bytes;
  sr->max_study = cfg->max_study_bytes;
  sr->max_study_wall = cfg->max_study_wall;
  sr->persist = persist;
  sr->t0 = cd_clock_s();
  s->kind = CD_ENTRY_STUDY;
  s->ext = sr;
  s->ext_free = study_free;
  return s;
}

/* Queues the first jobs of s: one per worker (at most one per run); the
 * number queued. */
static int start_lanes(cd_sim *s) {
  study_run *sr = s->ext;
  int lanes = cd_pool_workers(sr->pool), queued = 0;
  if (lanes > sr->n) lanes = sr->n;
  for (int k = 0; k < lanes; k++) {
    cd_sim_ref(s);
    if (cd_pool_call(sr->pool, lane, s) != 0) {
      cd_sim_unref(s);
      break;
    }
    queued++;
  }
  return queued;
}

/* Commits study s spread over a fleet: its text and one job per run, in
 * the order the runs start (each twin just before its variants, which
 * need it first); 0 ok, else the answer queued in *ret. */
static int commit_spread(cd_req *rq, cd_sim *s, const char *text, size_t len,
                         enum MHD_Result *ret) {
  study_run *sr = s->ext;
  const int n = sr->n, nv = sr->st.nvariant;
  cd_db_job *runs = calloc((size_t)(n ? n : 1), sizeof *runs);
  char(*ids)[33] = calloc((size_t)(n ? n : 1), sizeof *ids);
  int made = runs && ids;
  for (int i = 0; made && i < n; i++) made = cd_random_id(ids[i]) == 0;
  if (!made) {
    free(runs);
    free(ids);
    *ret = cd_http_problem(rq, 500, "internal", "Internal Server Error", "cannot create the study",
                           NULL, NULL);
    return -1;
  }
  for (int k = 0; k < n; k++) {
    const int i = cd_study_runs_order(sr->rs, k);
    cd_db_job *j = &runs[k];
    memcpy(j->id, ids[i], sizeof j->id);
    j->kind = CD_DB_RUN;
    j->spec = i < nv ? sr->st.v[i].spec_json : sr->st.twin_json[i - nv];
    j->spec_len = strlen(j->spec);
    /* a twin's points are kept for the deviations of its variants */
    snprintf(j->hash, sizeof j->hash, "%s", i < nv ? "" : "rigid-twin");
    snprintf(j->build, sizeof j->build, "%s", cd_engine_build());
    memcpy(j->parent, s->id, sizeof j->parent);
    j->part = i;
    if (i < nv && sr->st.v[i].twin >= 0) memcpy(j->dep, ids[nv + sr->st.v[i].twin], sizeof j->dep);
  }
  /* the limits of this instance, which the study's runs keep wherever
   * they run (the claiming instance's --max-wall and --max-result-bytes
   * apply to each run too) */
  char limits[64];
  snprintf(limits, sizeof limits, "{\"max_study_wall\":%.17g}", sr->max_study_wall);
  const cd_db_blob b = {"limits", limits, strlen(limits)};
  int rc = cd_http_commit_spread(rq, s, text, len, runs, n, &b, 1, ret);
  free(runs);
  free(ids);
  return rc;
}

void cd_study_progress(cd_sim *s, int ended, int failed, int started) {
  study_run *sr = s->ext;
  atomic_store(&sr->done, ended);
  atomic_store(&sr->failed, failed);
  atomic_store(&s->progress, sr->n ? (double)ended / sr->n : 1.0);
  pthread_mutex_lock(&s->mu);
  if (started && s->state == CD_SIM_QUEUED) s->state = CD_SIM_RUNNING;
  pthread_mutex_unlock(&s->mu);
}

/* Study entry in the store, committed to the durable store with its text,
 * with its first jobs; 503 when the queue takes none. */
cd_sim *cd_study_start(cd_req *rq, cd_study *st, const char *text, size_t len,
                       enum MHD_Result *ret) {
  cd_server *srv = rq->srv;
  cd_sim *s = study_new(st, srv->pool, srv->metrics, &srv->cfg, srv->persist);
  if (!s) {
    *ret = cd_http_problem(rq, 500, "internal", "Internal Server Error", "cannot create the study",
                           NULL, NULL);
    return NULL;
  }
  if (cd_persist_spreads(srv->persist)) {
    /* a fleet: each run is a job of the shared queue, for any instance */
    if (commit_spread(rq, s, text, len, ret) != 0) {
      cd_sim_unref(s);
      return NULL;
    }
    cd_store_put(srv->studies, s);
    return s;
  }
  if (cd_http_commit(rq, s, CD_DB_STUDY, text, len, ret) != 0) {
    cd_sim_unref(s);
    return NULL;
  }
  cd_store_put(srv->studies, s);
  if (start_lanes(s) == 0) {
    cd_persist_drop(srv->persist, s);
    cd_store_remove(srv->studies, s);
    cd_sim_unref(s);
    *ret = cd_http_problem(rq, 503, "busy", "Service Unavailable",
                           "the job queue is full; retry later", NULL, NULL);
    return NULL;
  }
  return s;
}

/* Fills the study entry s with what the store keeps of its ended job j:
 * the comparison, counts, charts; its runs are made again when needed. */
void cd_study_fill(cd_persist *p, cd_sim *s, const cd_db_job *j) {
  study_run *sr = s->ext;
  sr->json = cd_persist_blob(p, s->id, "result", &sr->json_len);
  size_t ml = 0;
  char *meta = cd_persist_blob(p, s->id, "meta", &ml);
  cJSON *o = meta ? cJSON_Parse(meta) : NULL;
  free(meta);
  sr->wall_s = cJSON_GetNumberValue(cJSON_GetObjectItemCaseSensitive(o, "wall_s"));
  double failed = cJSON_GetNumberValue(cJSON_GetObjectItemCaseSensitive(o, "failed"));
  atomic_store(&sr->failed, failed == failed ? (int)failed : 0);
  double ov = cJSON_GetNumberValue(cJSON_GetObjectItemCaseSensitive(o, "overlay"));
  sr->overlay_n = ov == ov ? (int)ov : 0;
  /* cut short (by --max-study-wall: the limit of the instance that ran or
   * posted it, which the GET names) */
  double cut = cJSON_GetNumberValue(cJSON_GetObjectItemCaseSensitive(o, "cut"));
  if (cut == CUT_WALL || cut == CUT_STOP) atomic_store(&sr->cut, (int)cut);
  double limit = cJSON_GetNumberValue(cJSON_GetObjectItemCaseSensitive(o, "max_study_wall"));
  if (limit == limit) sr->max_study_wall = limit;
  cJSON_Delete(o);
  for (int k = 0; k < NCHART; k++) {
    char name[32];
    snprintf(name, sizeof name, "chart:%s", chart_names[k]);
    sr->png[k].buf = (unsigned char *)cd_persist_blob(p, s->id, name, &sr->png[k].len);
  }
  if (!sr->json)
    snprintf(s->res.failure.message, sizeof s->res.failure.message, "%.*s",
             (int)sizeof s->res.failure.message - 1, j->error);
  atomic_store(&sr->next, sr->n);
  atomic_store(&sr->done, sr->n);
  atomic_store(&s->progress, 1.0);
  pthread_mutex_lock(&sr->runs_mu);
  sr->runs_missing = 1;
  sr->from_store = 1;
  pthread_mutex_unlock(&sr->runs_mu);
  pthread_mutex_lock(&s->mu);
  s->state = sr->json ? CD_SIM_DONE : CD_SIM_FAILED;
  pthread_mutex_unlock(&s->mu);
}

/* A study entry of a stored job: its text parsed again; an ended one with
 * its comparison and the charts drawn before, its runs made again only
 * when needed. */
cd_sim *cd_study_from_store(cd_persist *p, const cd_db_job *j, cd_pool *pool, cd_metrics *metrics,
                            const cd_server_config *cfg, char *why, size_t whylen) {
  cd_study st;
  cd_errors err;
  cd_errors_init(&err);
  cd_status rc = cd_study_parse(j->spec, j->spec_len, NULL, &st, &err);
  if (rc != CD_OK) {
    snprintf(why, whylen, "the study no longer parses with this build: %s: %s",
             err.n ? err.e[0].path : "", err.n ? err.e[0].rule : cd_status_name(rc));
    cd_errors_free(&err);
    return NULL;
  }
  cd_errors_free(&err);
  cd_sim *s = study_new(&st, pool, metrics, cfg, p);
  if (!s) {
    snprintf(why, whylen, "out of memory");
    return NULL;
  }
  memcpy(s->id, j->id, sizeof s->id);
  s->persist = 1;
  s->attempt = j->attempts;
  if (j->state == CD_DB_DONE || j->state == CD_DB_FAILED) cd_study_fill(p, s, j);
  return s;
}

/* Starts the runs of a study taken up from the store. */
int cd_study_resume(cd_sim *s) { return start_lanes(s) > 0 ? 0 : -1; }

/* The status document of a study run, with the comparison once done. */
static enum MHD_Result send_study(cd_req *rq, cd_sim *s, int status) {
  study_run *sr = s->ext;
  pthread_mutex_lock(&s->mu);
  cd_sim_state state = s->state;
  pthread_mutex_unlock(&s->mu);
  char base[96], url[192];
  snprintf(base, sizeof base, API "/studies/%s", s->id);
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "id", s->id);
  cJSON_AddStringToObject(o, "status", cd_sim_state_name(state));
  cJSON_AddStringToObject(o, "study", sr->st.name);
  const int done = atomic_load(&sr->done);
  cJSON_AddNumberToObject(o, "progress", sr->n ? (double)done / sr->n : 1.0);
  cJSON_AddNumberToObject(o, "runs_done", done);
  cJSON_AddNumberToObject(o, "runs_total", sr->n);
  cJSON_AddNumberToObject(o, "runs_failed", atomic_load(&sr->failed));
  cJSON_AddNumberToObject(o, "nvariant", sr->st.nvariant);
  cJSON_AddNumberToObject(o, "ntwin", sr->st.ntwin);
  cJSON *links = cJSON_AddObjectToObject(o, "links");
  cJSON_AddStringToObject(links, "self", base);
  snprintf(url, sizeof url, "%s/variants/{k}", base);
  cJSON_AddStringToObject(links, "variant", url);
  snprintf(url, sizeof url, "%s/result.csv", base);
  cJSON_AddStringToObject(links, "csv", url);
  cJSON_AddStringToObject(links, "report", API "/reports");
  if (state == CD_SIM_DONE) {
    cJSON_AddNumberToObject(o, "wall_s", sr->wall_s);
    cJSON *im = cJSON_AddObjectToObject(o, "images");
    for (int k = 0; k < NCHART; k++) {
      snprintf(url, sizeof url, "%s/images/%s.png", base, chart_names[k]);
      cJSON_AddStringToObject(im, chart_names[k], url);
    }
    const int nov = sr->overlay_n;
    cJSON *ov = cJSON_AddObjectToObject(o, "overlay");
    cJSON_AddNumberToObject(ov, "runs", nov);
    cJSON_AddNumberToObject(ov, "of", sr->st.nvariant);
    if (sr->st.nvariant > nov) {
      char note[160];
      snprintf(note, sizeof note,
               "the charts overlay the first %d of %d variants (at most %d that ran)", nov,
               sr->st.nvariant, MAX_OVERLAY);
      cJSON_AddStringToObject(ov, "note", note);
    }
  }
  if (state == CD_SIM_FAILED) cJSON_AddStringToObject(o, "failure", s->res.failure.message);
  const int cut = atomic_load(&sr->cut);
  if (state == CD_SIM_DONE && cut) {
    char why[160];
    if (cut == CUT_WALL)
      snprintf(why, sizeof why, "stopped by this server's limit --max-study-wall %g s",
               sr->max_study_wall);
    else
      snprintf(why, sizeof why, "stopped at a variant boundary: the server was stopping");
    cJSON_AddStringToObject(o, "stopped", why);
  }
  char *head = cJSON_PrintUnformatted(o);
  cJSON_Delete(o);
  if (!head) return cd_http_owned(rq, 500, "application/json", NULL, 0);
  size_t hl = strlen(head);
  if (state != CD_SIM_DONE) return cd_http_owned(rq, status, "application/json", head, hl);
  /* {...head..., "result": <the comparison, not copied>} */
  static const char key[] = ",\"result\":";
  char *h = realloc(head, hl - 1 + sizeof key);
  if (!h) {
    free(head);
    return cd_http_owned(rq, 500, "application/json", NULL, 0);
  }
  memcpy(h + hl - 1, key, sizeof key); /* over the closing brace, with the NUL */
  return cd_http_send_wrapped(rq, status, s, h, hl - 1 + sizeof key - 1, sr->json, sr->json_len,
                              "}", "application/json");
}

/* The study text of a request: ?builtin=NAME, {"builtin": NAME} or the
 * body itself. NULL with the answer queued when the name is unknown. */
static const char *study_text(cd_req *rq, size_t *len, enum MHD_Result *ret) {
  const char *name = cd_http_arg(rq, "builtin");
  cJSON *o = NULL;
  if (!name && rq->body) {
    o = cJSON_ParseWithLength(rq->body, rq->len);
    cJSON *b = cJSON_GetObjectItemCaseSensitive(o, "builtin");
    if (cJSON_IsString(b) && cJSON_GetArraySize(o) == 1) name = b->valuestring;
  }
  if (!name) {
    cJSON_Delete(o);
    *len = rq->len;
    return rq->body ? rq->body : "";
  }
  const char *json = cd_study_builtin_json(name);
  if (!json) {
    int n = 0;
    const char *const *names = cd_study_builtin_names(&n);
    cd_errors errs;
    cd_errors_init(&errs);
    char rule[256] = "one of the built-in studies:";
    for (int i = 0; i < n; i++) {
      strncat(rule, i ? ", " : " ", sizeof rule - strlen(rule) - 1);
      strncat(rule, names[i], sizeof rule - strlen(rule) - 1);
    }
    cd_errors_add(&errs, "builtin", "%s", rule);
    *ret = cd_http_parse_problem(rq, 422, &errs, "study");
    cd_errors_free(&errs);
    cJSON_Delete(o);
    return NULL;
  }
  cJSON_Delete(o);
  *len = strlen(json);
  return json;
}

/* A study being parsed by a worker (cd_study_parse of a thousand variants
 * takes about half a second, too long for an HTTP thread). */
typedef struct {
  char *text;
  size_t len;
  cd_spec_limits lim;
  cd_status status;
  cd_study st;
  cd_errors errs;
  int taken; /* st went to a study run */
} parse;

/* Frees a parse (the parse entry's ext). */
static void parse_free(void *p) {
  parse *ps = p;
  if (ps->status == CD_OK && !ps->taken) cd_study_free(&ps->st);
  cd_errors_free(&ps->errs);
  free(ps->text);
  free(ps);
}

/* Job: parses the study text of entry e. */
static void parse_job(void *arg, cd_renderer **r, const int size[2]) {
  (void)r, (void)size;
  cd_sim *e = arg;
  parse *ps = e->ext;
  cd_status st = cd_study_parse(ps->text, ps->len, &ps->lim, &ps->st, &ps->errs);
  pthread_mutex_lock(&e->mu);
  ps->status = st;
  e->state = st == CD_OK ? CD_SIM_DONE : CD_SIM_FAILED;
  pthread_mutex_unlock(&e->mu);
  cd_sim_notify(e);
  cd_sim_unref(e);
}

/* Queues the parse of a copy of json; the entry (one reference) or NULL
 * with the answer queued in *ret. */
cd_sim *cd_study_submit(cd_req *rq, const char *json, size_t len, enum MHD_Result *ret) {
  parse *ps = calloc(1, sizeof *ps);
  cd_spec none;
  memset(&none, 0, sizeof none);
  cd_sim *e = ps ? cd_sim_new(&none, NULL) : NULL;
  if (ps) ps->text = malloc(len + 1);
  if (!e || !ps->text) {
    if (ps) free(ps->text);
    free(ps);
    cd_sim_unref(e);
    *ret = cd_http_problem(rq, 500, "out-of-memory", "Out of memory", NULL, NULL, NULL);
    return NULL;
  }
  memcpy(ps->text, json, len);
  ps->text[len] = 0;
  ps->len = len;
  ps->lim.max_steps = rq->srv->cfg.max_steps;
  ps->lim.max_links = rq->srv->cfg.max_links;
  ps->status = CD_EJSON;
  cd_errors_init(&ps->errs);
  e->kind = CD_ENTRY_STUDY_PARSE;
  e->ext = ps;
  e->ext_free = parse_free;
  cd_sim_ref(e);
  if (cd_pool_call(rq->srv->pool, parse_job, e) != 0) {
    cd_sim_unref(e);
    cd_sim_unref(e);
    *ret = cd_http_problem(rq, 503, "busy", "Service Unavailable",
                           "the job queue is full; retry later", NULL, NULL);
    return NULL;
  }
  return e;
}

/* Once the parse entry rq->sim has ended: the study run started from it
 * (it becomes rq->sim), or NULL with rq suspended or the 400/422 (also
 * over --max-variants) or 503 queued in *ret. */
cd_sim *cd_study_after_parse(cd_req *rq, enum MHD_Result *ret) {
  *ret = MHD_YES;
  cd_sim *e = rq->sim;
  if (!cd_http_ended_or_wait(rq, e)) return NULL;
  parse *ps = e->ext;
  if (ps->status != CD_OK) {
    *ret = cd_http_parse_problem(rq,
                                 ps->status == CD_EJSON   ? 400
                                 : ps->status == CD_ESPEC ? 422
                                                          : 500,
                                 &ps->errs, "study");
    return NULL;
  }
  const int max = rq->srv->cfg.max_variants;
  if (ps->st.nvariant > max) {
    cd_errors errs;
    cd_errors_init(&errs);
    cd_errors_add(&errs, "vary",
                  "at most %d variants on this server (--max-variants); this study has %d", max,
                  ps->st.nvariant);
    char d[160];
    snprintf(d, sizeof d, "the study has %d variants, over this server's limit --max-variants %d",
             ps->st.nvariant, max);
    *ret = cd_http_problem(rq, 422, "limit-exceeded", "Limit Exceeded", d, &errs, NULL);
    cd_errors_free(&errs);
    return NULL;
  }
  /* spread over a fleet, no process holds its series: what --max-study-bytes
   * bounds is what the study keeps in the store */
  const double lim = rq->srv->cfg.max_study_bytes,
               kept = lim > 0 && cd_persist_spreads(rq->srv->persist)
                          ? cd_fleet_study_bytes(&ps->st)
                          : 0;
  if (kept > lim) {
    cd_errors errs;
    cd_errors_init(&errs);
    cd_errors_add(&errs, "vary",
                  "the study would keep about %.0f bytes in the store, over --max-study-bytes %.0f",
                  kept, lim);
    char d[320];
    snprintf(d, sizeof d,
             "the study would keep about %.0f bytes in the shared store (its %d runs' specs and "
             "its %d rigid twins' tracked points), over this server's limit --max-study-bytes "
             "%.0f; fewer variants, or raise simulation.output_dt",
             kept, ps->st.nvariant + ps->st.ntwin, ps->st.ntwin, lim);
    *ret = cd_http_problem(rq, 422, "limit-exceeded", "Limit Exceeded", d, &errs, NULL);
    cd_errors_free(&errs);
    return NULL;
  }
  ps->taken = 1;
  cd_sim *s = cd_study_start(rq, &ps->st, ps->text, ps->len, ret);
  if (!s) return NULL;
  cd_sim_unref(e);
  rq->sim = s;
  return s;
}

/* POST /api/v1/studies[?builtin=NAME][&wait=1]: 202 at once, or with
 * ?wait=1 201 with the comparison when every run has ended. */
enum MHD_Result cd_api_studies(cd_req *rq) {
  enum MHD_Result ret = MHD_NO;
  if (!rq->sim) {
    size_t len = 0;
    const char *json = study_text(rq, &len, &ret);
    if (!json || !(rq->sim = cd_study_submit(rq, json, len, &ret))) return ret;
  }
  if (rq->sim->kind == CD_ENTRY_STUDY_PARSE) {
    cd_sim *s = cd_study_after_parse(rq, &ret);
    if (!s) return ret;
    snprintf(rq->location, sizeof rq->location, API "/studies/%s", s->id);
    if (!cd_http_flag(rq, "wait")) return send_study(rq, s, 202);
    cd_http_deadline(rq, rq->srv->cfg.max_study_wall);
  }
  if (cd_http_past_deadline(rq) && !cd_http_ended(rq->sim))
    return cd_http_over_wall(rq, "--max-study-wall", rq->srv->cfg.max_study_wall, "the study");
  if (!cd_http_ended_or_wait(rq, rq->sim)) return MHD_YES;
  study_run *sr = rq->sim->ext;
  if (atomic_load(&sr->cut) == CUT_WALL)
    return cd_http_over_wall(rq, "--max-study-wall", rq->srv->cfg.max_study_wall, "the study");
  return send_study(rq, rq->sim, 201);
}

/* GET /api/v1/studies/{id} */
enum MHD_Result cd_api_study(cd_req *rq) {
  enum MHD_Result ret;
  if (!cd_http_lookup(rq, rq->srv->studies, "study", &ret)) return ret;
  return send_study(rq, rq->sim, 200);
}

typedef struct {
  cd_sim *s;
  int k;
} part;

/* Job: draws overlay chart k of the first runs. */
static void chart_job(void *arg, cd_renderer **r, const int size[2]) {
  part *p = arg;
  study_run *sr = p->s->ext;
  const double t0 = cd_clock_s();
  int idx[MAX_OVERLAY], n;
  const cd_model *models[MAX_OVERLAY];
  const cd_result *results[MAX_OVERLAY];
  const char *labels[MAX_OVERLAY];
  if (sr->from_store) {
    need_overlay(sr); /* the first runs that ran, made again: not the study */
    n = sr->nov;
    for (int i = 0; i < n; i++) {
      models[i] = sr->ov[i].m;
      results[i] = &sr->ov[i].r;
      labels[i] = sr->st.v[sr->ov_idx[i]].label;
    }
  } else {
    n = overlay_runs(sr, idx);
    for (int i = 0; i < n; i++) {
      models[i] = sr->items[idx[i]].m;
      results[i] = sr->items[idx[i]].r;
      labels[i] = sr->st.v[idx[i]].label;
    }
  }
  unsigned char *png = NULL;
  size_t len = 0;
  cd_render_opts o = {size[0], size[1], NULL};
  int rc = n > 0 ? cd_render_compare_png(*r, models, results, labels, n, chart_names[p->k], &o,
                                         &png, &len)
                 : -3;
  pthread_mutex_lock(&p->s->mu);
  if (rc == 0 && png) {
    sr->png[p->k].buf = png;
    sr->png[p->k].len = len;
    char name[32];
    snprintf(name, sizeof name, "chart:%s", chart_names[p->k]);
    cd_persist_put_blob(sr->persist, p->s, name, png, len);
  } else {
    free(png);
    sr->png[p->k].failed = 1;
  }
  sr->png[p->k].pending = 0;
  pthread_mutex_unlock(&p->s->mu);
  cd_metrics_work(sr->metrics, CD_WORK_CHART, cd_clock_s() - t0);
  cd_sim_notify(p->s);
  cd_sim_unref(p->s);
  free(p);
}

/* Job: writes the variants route's document of run k. */
static void variant_job(void *arg, cd_renderer **r, const int size[2]) {
  (void)r, (void)size;
  part *p = arg;
  study_run *sr = p->s->ext;
  run *j = &sr->runs[p->k];
  const cd_variant *v = &sr->st.v[p->k];
  const double t0 = cd_clock_s();
  size_t rl = 0;
  char *res = NULL;
  cd_status status = CD_ENOMEM;
  const char *message = "out of memory";
  stored_run sd = {CD_ENOMEM, NULL, 0};
  if (sr->from_store) {
    /* this variant alone, made again if it ran (one run of --max-wall,
     * not the study), its status and message as the stored comparison
     * says */
    pthread_mutex_lock(&sr->runs_mu);
    const stored_run *all = stored_of(sr);
    if (all && all[p->k].message) sd = all[p->k], sd.message = strdup(sd.message);
    pthread_mutex_unlock(&sr->runs_mu);
    if (sd.message) status = sd.status, message = sd.message;
    if (sd.message && run_again(&sd)) {
      cd_run_opts ro = {NULL, NULL, sr->max_wall, 0};
      cd_study_run one;
      cd_study_run_item(&sr->st, p->k, &ro, &one);
      cd_json_opts jo = {0, 1};
      if (one.m && one.item.r && one.r.n > 0) res = cd_result_json(one.m, &one.r, &jo, &rl);
      cd_study_run_free(&one);
    }
  } else {
    need_runs(sr);
    status = sr->items[p->k].status;
    message = sr->items[p->k].message;
    res = cd_study_runs_result_json(sr->rs, p->k, &rl);
  }
  cJSON *o = cJSON_CreateObject();
  cJSON_AddNumberToObject(o, "index", p->k);
  cJSON_AddStringToObject(o, "label", v->label);
  cJSON_AddRawToObject(o, "changes", v->changes_json);
  cJSON_AddStringToObject(o, "status", cd_status_name(status));
  if (status != CD_OK) cJSON_AddStringToObject(o, "message", message);
  cJSON_AddRawToObject(o, "spec", v->spec_json);
  char *head = cJSON_PrintUnformatted(o);
  cJSON_Delete(o);
  free(sd.message);
  vdoc *doc = NULL;
  size_t total = 0;
  if (head) {
    static const char key[] = ",\"result\":";
    const size_t hl = strlen(head);
    const char *body = res ? res : "null";
    const size_t bl = res ? rl : 4;
    total = hl - 1 + (sizeof key - 1) + bl + 1;
    doc = malloc(sizeof *doc + total + 1);
    if (doc) {
      atomic_init(&doc->refs, 1);
      doc->len = total;
      memcpy(doc->text, head, hl - 1);
      memcpy(doc->text + hl - 1, key, sizeof key - 1);
      memcpy(doc->text + hl - 1 + sizeof key - 1, body, bl);
      doc->text[total - 1] = '}';
      doc->text[total] = 0;
    }
  }
  free(head);
  free(res);
  pthread_mutex_lock(&p->s->mu);
  j->doc = doc;
  j->doc_pending = 0;
  /* the cache keeps this one and as many others as fit in
   * --max-result-bytes: reading every variant in turn holds one or a few */
  sr->doc_bytes += doc ? doc->len : 0;
  for (int i = 0; i < sr->st.nvariant && sr->doc_bytes > sr->max_result; i++) {
    run *other = &sr->runs[i];
    if (i == p->k || !other->doc) continue;
    sr->doc_bytes -= other->doc->len;
    vdoc_unref(other->doc);
    other->doc = NULL;
  }
  pthread_mutex_unlock(&p->s->mu);
  cd_metrics_work(sr->metrics, CD_WORK_VARIANT_JSON, cd_clock_s() - t0);
  cd_sim_notify(p->s);
  cd_sim_unref(p->s);
  free(p);
}

/* Queues job fn for part k of s; 0 ok. */
static int submit_part(cd_server *srv, cd_job_fn fn, cd_sim *s, int k) {
  part *p = malloc(sizeof *p);
  if (!p) return -1;
  p->s = s;
  p->k = k;
  cd_sim_ref(s);
  if (cd_pool_call(srv->pool, fn, p) == 0) return 0;
  cd_sim_unref(s);
  free(p);
  return -1;
}

/* Queues the job that draws overlay chart k of study s. */
static int queue_chart(cd_req *rq, cd_sim *s, int k) {
  return submit_part(rq->srv, chart_job, s, k);
}

/* GET /api/v1/studies/{id}/images/{name}.png: overlay of the first 8 runs. */
enum MHD_Result cd_api_study_image(cd_req *rq) {
  int k = -1;
  for (int i = 0; i < NCHART; i++)
    if (!strcmp(chart_names[i], rq->par[1])) k = i;
  if (k < 0)
    return cd_http_problem(rq, 404, "not-found", "Not Found",
                           "no such chart (z, drives, supports, base)", NULL, NULL);
  enum MHD_Result ret;
  if (!cd_http_lookup(rq, rq->srv->studies, "study", &ret)) return ret;
  cd_sim *s = rq->sim;
  if (!cd_http_ended_or_wait(rq, s)) return MHD_YES;
  study_run *sr = s->ext;
  if (s->state != CD_SIM_DONE || sr->overlay_n == 0)
    return cd_http_problem(rq, 404, "not-found", "Not Found",
                           "no run of this study has samples to draw", NULL, NULL);
  return cd_http_lazy_png(rq, s, &sr->png[k], "s", k, "chart", queue_chart);
}

/* Index in 0..n-1 written in plain decimal, or -1. */
static int parse_index(const char *t, int n) {
  long v = 0;
  if (!*t || strlen(t) > 6) return -1;
  for (const char *c = t; *c; c++) {
    if (*c < '0' || *c > '9') return -1;
    v = v * 10 + (*c - '0');
  }
  return v < n ? (int)v : -1;
}

/* GET /api/v1/studies/{id}/variants/{k}: variant k's label, changes, spec
 * and whole result (series included), as POST /simulations gives it. */
enum MHD_Result cd_api_study_variant(cd_req *rq) {
  enum MHD_Result ret;
  if (!cd_http_lookup(rq, rq->srv->studies, "study", &ret)) return ret;
  cd_sim *s = rq->sim;
  study_run *sr = s->ext;
  const int k = parse_index(rq->par[1], sr->st.nvariant);
  if (k < 0)
    return cd_http_problem(rq, 404, "not-found", "Not Found", "no variant with this index", NULL,
                           NULL);
  if (!cd_http_ended_or_wait(rq, s)) return MHD_YES;
  run *j = &sr->runs[k];
  for (;;) {
    pthread_mutex_lock(&s->mu);
    if (j->doc) {
      vdoc *d = j->doc;
      atomic_fetch_add(&d->refs, 1);
      pthread_mutex_unlock(&s->mu);
      struct MHD_Response *r =
          MHD_create_response_from_buffer_with_free_callback_cls(d->len, d->text, vdoc_unref, d);
      if (!r) {
        vdoc_unref(d);
        return MHD_NO;
      }
      MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, "application/json");
      MHD_add_response_header(r, MHD_HTTP_HEADER_CACHE_CONTROL, "no-store");
      return cd_http_send(rq, 200, r);
    }
    if (j->doc_pending) {
      cd_http_wait(rq, s);
      pthread_mutex_unlock(&s->mu);
      return MHD_YES;
    }
    j->doc_pending = 1;
    pthread_mutex_unlock(&s->mu);
    if (submit_part(rq->srv, variant_job, s, k) != 0) {
      pthread_mutex_lock(&s->mu);
      j->doc_pending = 0;
      pthread_mutex_unlock(&s->mu);
      cd_sim_notify(s);
      return cd_http_problem(rq, 503, "busy", "Service Unavailable",
                             "the job queue is full; retry later", NULL, NULL);
    }
    /* a job that failed to write leaves doc NULL and not pending: 500 */
    pthread_mutex_lock(&s->mu);
    int gave_up = !j->doc && !j->doc_pending;
    pthread_mutex_unlock(&s->mu);
    if (gave_up)
      return cd_http_problem(rq, 500, "out-of-memory", "Out of memory", NULL, NULL, NULL);
  }
}

/* ------------------------------------------------ the study as a table */

/* Unit of a summary figure by its dotted name; joints maps driven link
 * names to their joint ("prismatic": N, else N m). */
static const char *figure_unit(const char *key, const cJSON *joints) {
  const char *last = strrchr(key, '.');
  last = last ? last + 1 : key;
  if (!strcmp(last, "t") || !strncmp(last, "t_", 2)) return "s";
  if (!strncmp(key, "drives", 6)) {
    char name[128];
    const char *a = strchr(key, '.');
    size_t n = a ? strcspn(a + 1, ".") : 0;
    snprintf(name, sizeof name, "%.*s", (int)n, a ? a + 1 : "");
    const cJSON *j = cJSON_GetObjectItemCaseSensitive(joints, name);
    return cJSON_IsString(j) && !strcmp(j->valuestring, "prismatic") ? "N" : "N m";
  }
  if (!strncmp(key, "sdes", 4)) return "N";
  if (!strcmp(key, "max_tilt")) return "deg";
  if (!strncmp(key, "point_excursion.", 16) || !strncmp(key, "deviation_from_rigid.", 21))
    return "m";
  if (!strncmp(key, "energy_", 7)) return "J";
  if (!strcmp(key, "engine_ms")) return "ms";
  return "1";
}

/* A growing list of column names (dotted), in order of first appearance. */
typedef struct {
  char **name;
  int n, cap;
} columns;

/* Index of name in c, added when new; -1 when out of memory. */
static int column(columns *c, const char *name) {
  for (int i = c->n - 1; i >= 0; i--)
    if (!strcmp(c->name[i], name)) return i;
  if (c->n == c->cap) {
    int cap = c->cap ? 2 * c->cap : 64;
    char **nn = realloc(c->name, (size_t)cap * sizeof *nn);
    if (!nn) return -1;
    c->name = nn;
    c->cap = cap;
  }
  if (!(c->name[c->n] = strdup(name))) return -1;
  return c->n++;
}

/* Adds the number and boolean leaves of o under prefix to the columns
 * (arrays, such as the tipping events, are left out). */
static int collect(columns *c, const cJSON *o, const char *prefix) {
  for (const cJSON *e = o ? o->child : NULL; e; e = e->next) {
    char key[256];
    snprintf(key, sizeof key, "%s%s%s", prefix, *prefix ? "." : "", e->string);
    if (cJSON_IsObject(e)) {
      if (collect(c, e, key) != 0) return -1;
    } else if ((cJSON_IsNumber(e) || cJSON_IsBool(e)) && column(c, key) < 0) {
      return -1;
    }
  }
  return 0;
}

/* The value at dotted key of o, or NULL. */
static const cJSON *at_key(const cJSON *o, const char *key) {
  char seg[256];
  while (o && *key) {
    size_t n = strcspn(key, ".");
    snprintf(seg, sizeof seg, "%.*s", (int)n, key);
    o = cJSON_GetObjectItemCaseSensitive(o, seg);
    key += n + (key[n] == '.');
  }
  return o;
}

/* Writes text as one CSV field (quoted when it holds a comma, quote or
 * line break). */
static void csv_field(cd_buf *f, const char *text) {
  if (!strpbrk(text, ",\"\r\n")) {
    cd_buf_puts(f, text);
    return;
  }
  cd_buf_putc(f, '"');
  for (const char *p = text; *p; p++) {
    if (*p == '"') cd_buf_putc(f, '"');
    cd_buf_putc(f, *p);
  }
  cd_buf_putc(f, '"');
}

/* Writes a JSON scalar as a CSV field (numbers in full precision). */
static void csv_value(cd_buf *f, const cJSON *v) {
  if (cJSON_IsNumber(v)) {
    /* the shortest of 15 to 17 digits that reads back to the same double */
    char t[32];
    for (int p = 15; p <= 17; p++) {
      snprintf(t, sizeof t, "%.*g", p, v->valuedouble);
      if (strtod(t, NULL) == v->valuedouble) break;
    }
    cd_buf_puts(f, t);
  } else if (cJSON_IsBool(v))
    cd_buf_puts(f, cJSON_IsTrue(v) ? "1" : "0");
  else if (cJSON_IsString(v))
    csv_field(f, v->valuestring);
  else if (v && !cJSON_IsNull(v)) {
    char *t = cJSON_PrintUnformatted(v);
    if (t) csv_field(f, t);
    cJSON_free(t);
  }
}

/* The study's table: one row per variant with its index, label, status,
 * the value of every varied parameter and every summary figure (with the
 * deviation from the rigid twin), units in the header. NULL when out of
 * memory. */
static char *study_csv(const study_run *sr, size_t *len) {
  cJSON *doc = cJSON_ParseWithLength(sr->json, sr->json_len);
  const cJSON *vars = cJSON_GetObjectItemCaseSensitive(doc, "variants");
  cJSON *spec = sr->st.nvariant ? cJSON_Parse(sr->st.v[0].spec_json) : NULL;
  cJSON *joints = cJSON_CreateObject();
  const cJSON *link;
  cJSON_ArrayForEach(link, cJSON_GetObjectItemCaseSensitive(spec, "links")) {
    const cJSON *n = cJSON_GetObjectItemCaseSensitive(link, "name");
    const cJSON *j = cJSON_GetObjectItemCaseSensitive(link, "joint");
    if (cJSON_IsString(n) && cJSON_IsString(j))
      cJSON_AddStringToObject(joints, n->valuestring, j->valuestring);
  }
  columns par = {0}, fig = {0};
  int oom = !doc || !joints;
  const cJSON *v;
  cJSON_ArrayForEach(v, vars) {
    const cJSON *ch = cJSON_GetObjectItemCaseSensitive(v, "changes");
    for (const cJSON *e = ch ? ch->child : NULL; e && !oom; e = e->next)
      oom = column(&par, e->string) < 0;
    const cJSON *sm = at_key(v, "result.summary");
    oom = oom || collect(&fig, sm, "") != 0 ||
          collect(&fig, cJSON_GetObjectItemCaseSensitive(v, "deviation_from_rigid"),
                  "deviation_from_rigid") != 0;
  }
  cd_buf buf = {0}, *f = &buf;
  char *out = NULL;
  size_t n = 0;
  if (!oom) {
    cd_buf_puts(f, "variant,label,status");
    for (int i = 0; i < par.n; i++) {
      cd_buf_putc(f, ',');
      csv_field(f, par.name[i]);
    }
    for (int i = 0; i < fig.n; i++) {
      char head[300];
      snprintf(head, sizeof head, "%s (%s)", fig.name[i], figure_unit(fig.name[i], joints));
      cd_buf_putc(f, ',');
      csv_field(f, head);
    }
    cd_buf_putc(f, '\n');
    int k = 0;
    cJSON_ArrayForEach(v, vars) {
      cd_buf_printf(f, "%d,", k++);
      csv_value(f, cJSON_GetObjectItemCaseSensitive(v, "label"));
      cd_buf_putc(f, ',');
      csv_value(f, cJSON_GetObjectItemCaseSensitive(v, "status"));
      const cJSON *ch = cJSON_GetObjectItemCaseSensitive(v, "changes");
      for (int i = 0; i < par.n; i++) {
        cd_buf_putc(f, ',');
        csv_value(f, cJSON_GetObjectItemCaseSensitive(ch, par.name[i]));
      }
      const cJSON *sm = at_key(v, "result.summary");
      for (int i = 0; i < fig.n; i++) {
        cd_buf_putc(f, ',');
        csv_value(f, !strncmp(fig.name[i], "deviation_from_rigid.", 21) ? at_key(v, fig.name[i])
                                                                        : at_key(sm, fig.name[i]));
      }
      cd_buf_putc(f, '\n');
    }
    out = cd_buf_take(f, &n);
  }
  for (int i = 0; i < par.n; i++) free(par.name[i]);
  for (int i = 0; i < fig.n; i++) free(fig.name[i]);
  free(par.name);
  free(fig.name);
  cJSON_Delete(joints);
  cJSON_Delete(spec);
  cJSON_Delete(doc);
  *len = out ? n : 0;
  return out;
}

/* GET /api/v1/studies/{id}/result.csv: the study as a table (made on the
 * first request, then kept with the study). */
enum MHD_Result cd_api_study_csv(cd_req *rq) {
  enum MHD_Result ret;
  if (!cd_http_lookup(rq, rq->srv->studies, "study", &ret)) return ret;
  cd_sim *s = rq->sim;
  if (!cd_http_ended_or_wait(rq, s)) return MHD_YES;
  study_run *sr = s->ext;
  if (s->state != CD_SIM_DONE || !sr->json)
    return cd_http_problem(rq, 404, "not-found", "Not Found", "the study has no result", NULL,
                           NULL);
  pthread_mutex_lock(&s->mu);
  if (!sr->csv) sr->csv = study_csv(sr, &sr->csv_len);
  const char *csv = sr->csv;
  const size_t len = sr->csv_len;
  pthread_mutex_unlock(&s->mu);
  if (!csv) return cd_http_problem(rq, 500, "out-of-memory", "Out of memory", NULL, NULL, NULL);
  return cd_http_send_kept(
      rq, 200, s, csv, len, "text/csv; charset=utf-8",
      (const char *const[]){"Content-Disposition", "attachment; filename=\"study.csv\"", NULL});
}
