/* The modes routes: natural frequencies and mode shapes of a simulation's
 * spec (cd_modes: linearised at the initial equilibrium, drives locked),
 * computed by a worker on first request and kept in the entry (its ext),
 * and a picture of each mode drawn by a worker on first request. */
#include "http_internal.h"

#include <cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define API "/api/v1"

typedef struct {
  int ended; /* (mu) the job has run */
  cd_status status;
  char message[256];
  cd_mode_set ms; /* sized from the model */
  cd_png *png;    /* (nq) (mu) picture of each mode */
  int npng;
} modes_cache;

/* Frees the cache (the entry's ext). */
static void modes_free(void *p) {
  modes_cache *mc = p;
  for (int k = 0; mc->png && k < mc->npng; k++)
    free(mc->png[k].buf); /* png NULL: its calloc failed */
  free(mc->png);
  cd_mode_set_free(&mc->ms);
  free(mc);
}

typedef struct {
  cd_sim *s;
  cd_metrics *metrics;
  int k;
} modes_arg;

/* Job: the equilibrium and the eigenproblem, with this worker's cd_data. */
static void modes_job(void *arg, cd_renderer **r, const int size[2]) {
  (void)r, (void)size;
  modes_arg *a = arg;
  modes_cache *mc = a->s->ext;
  const double t0 = cd_clock_s();
  cd_data *d = cd_data_new(a->s->model);
  cd_failure fail;
  memset(&fail, 0, sizeof fail);
  cd_status st = d ? cd_modes_into(a->s->model, d, &mc->ms, &fail) : CD_ENOMEM;
  cd_data_free(d);
  pthread_mutex_lock(&a->s->mu);
  mc->status = st;
  if (st != CD_OK) mc->ms.nfree = 0;
  snprintf(mc->message, sizeof mc->message, "%s", d ? fail.message : "out of memory");
  mc->ended = 1;
  pthread_mutex_unlock(&a->s->mu);
  cd_metrics_work(a->metrics, CD_WORK_MODES, cd_clock_s() - t0);
  cd_sim_notify(a->s);
  cd_sim_unref(a->s);
  free(a);
}

/* Queues job fn on s; 0 ok. */
static int submit(cd_req *rq, cd_job_fn fn, cd_sim *s, int k) {
  modes_arg *a = malloc(sizeof *a);
  if (!a) return -1;
  *a = (modes_arg){s, rq->srv->metrics, k};
  cd_sim_ref(s);
  if (cd_pool_call(rq->srv->pool, fn, a) == 0) return 0;
  cd_sim_unref(s);
  free(a);
  return -1;
}

/* The modes of rq->sim once computed; else NULL with rq suspended (a job
 * queued on first request) or an answer queued in *ret (503). */
static modes_cache *modes_or_wait(cd_req *rq, enum MHD_Result *ret) {
  cd_sim *s = rq->sim;
  *ret = MHD_YES;
  pthread_mutex_lock(&s->mu);
  modes_cache *mc = s->ext;
  if (mc && mc->ended) {
    pthread_mutex_unlock(&s->mu);
    return mc;
  }
  if (mc) {
    cd_http_wait(rq, s);
    pthread_mutex_unlock(&s->mu);
    return NULL;
  }
  mc = calloc(1, sizeof *mc);
  if (mc && cd_mode_set_alloc(s->model, &mc->ms) == 0) {
    mc->npng = cd_model_ncoord(s->model);
    mc->png = calloc((size_t)(mc->npng > 0 ? mc->npng : 1), sizeof *mc->png);
  }
  if (!mc || !mc->png) {
    if (mc) modes_free(mc);
    mc = NULL;
    pthread_mutex_unlock(&s->mu);
    *ret = cd_http_problem(rq, 500, "out-of-memory", "Out of memory", NULL, NULL, NULL);
    return NULL;
  }
  s->ext = mc;
  s->ext_free = modes_free;
  pthread_mutex_unlock(&s->mu);
  if (submit(rq, modes_job, s, -1) != 0) {
    /* no room: forget the cache; those who waited on it try again */
    pthread_mutex_lock(&s->mu);
    s->ext = NULL;
    s->ext_free = NULL;
    pthread_mutex_unlock(&s->mu);
    modes_free(mc);
    cd_sim_notify(s);
    *ret = cd_http_problem(rq, 503, "busy", "Service Unavailable",
                           "the job queue is full; retry later", NULL, NULL);
    return NULL;
  }
  pthread_mutex_lock(&s->mu);
  if (mc->ended) {
    pthread_mutex_unlock(&s->mu);
    return mc;
  }
  cd_http_wait(rq, s);
  pthread_mutex_unlock(&s->mu);
  return NULL;
}

/* 422 of an equilibrium (or eigenproblem) that could not be solved. */
static enum MHD_Result modes_failed(cd_req *rq, const modes_cache *mc) {
  char d[400];
  snprintf(d, sizeof d, "no natural frequencies (%s): %s", cd_status_name(mc->status), mc->message);
  return cd_http_problem(rq, 422, "modes-failed", "Modes Failed", d, NULL, NULL);
}

/* GET /api/v1/simulations/{id}/modes */
enum MHD_Result cd_api_modes(cd_req *rq) {
  enum MHD_Result ret;
  if (!cd_http_lookup(rq, rq->srv->store, "simulation", &ret)) return ret;
  modes_cache *mc = modes_or_wait(rq, &ret);
  if (!mc) return ret;
  if (mc->status != CD_OK) return modes_failed(rq, mc);
  cd_sim *s = rq->sim;
  const int n = mc->ms.nfree;
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "id", s->id);
  cJSON_AddStringToObject(o, "spec_hash", s->spec.hash_hex);
  cJSON_AddStringToObject(o, "linearised_at", "initial static equilibrium, drives locked");
  cJSON_AddItemToObject(o, "frequencies_hz", cJSON_CreateDoubleArray(mc->ms.freq_hz, n));
  cJSON *a = cJSON_AddArrayToObject(o, "modes");
  for (int k = 0; k < n; k++) {
    cJSON *e = cJSON_CreateObject();
    cJSON_AddNumberToObject(e, "frequency_hz", mc->ms.freq_hz[k]);
    cJSON *sh = cJSON_AddObjectToObject(e, "shape");
    for (int i = 0; i < n; i++)
      cJSON_AddNumberToObject(sh, cd_model_coord_name(s->model, mc->ms.coord[i]),
                              mc->ms.shapes[n * i + k]);
    char url[192];
    snprintf(url, sizeof url, API "/simulations/%s/modes/%d.png", s->id, k + 1);
    cJSON_AddStringToObject(e, "picture", url);
    cJSON_AddItemToArray(a, e);
  }
  return cd_http_json(rq, 200, o);
}

/* Job: draws mode k at the run's first sample (its equilibrium). */
static void picture_job(void *arg, cd_renderer **r, const int size[2]) {
  modes_arg *a = arg;
  cd_sim *s = a->s;
  modes_cache *mc = s->ext;
  const double t0 = cd_clock_s();
  if (!*r) *r = cd_render_new();
  double *full = malloc(sizeof(double) * (size_t)cd_model_nfull(s->model)); /* this job's */
  unsigned char *png = NULL;
  size_t len = 0;
  int rc = -3;
  cd_render_opts o = {size[0], size[1], NULL};
  if (*r && full && cd_sim_need_result(s, 0) == 0 &&
      cd_render_mode_shape_full(s->model, mc->ms.nfree, mc->ms.shapes, mc->ms.coord, a->k, full) ==
          0)
    rc = cd_render_mode_png(*r, s->model, s->res.q, full, mc->ms.freq_hz[a->k], a->k, &o, &png,
                            &len);
  free(full);
  pthread_mutex_lock(&s->mu);
  cd_png *g = &mc->png[a->k];
  if (rc == 0 && png) {
    g->buf = png;
    g->len = len;
  } else {
    free(png);
    g->failed = 1;
  }
  g->pending = 0;
  pthread_mutex_unlock(&s->mu);
  cd_metrics_work(a->metrics, CD_WORK_MODE_PICTURE, cd_clock_s() - t0);
  cd_sim_notify(s);
  cd_sim_unref(s);
  free(a);
}

/* Queues the job that draws mode picture k of s. */
static int queue_picture(cd_req *rq, cd_sim *s, int k) { return submit(rq, picture_job, s, k); }

/* Mode number text as a 0-based index, or -1. */
int cd_api_mode_number(const char *t, int nfree) {
  int k = t[0] == '0' || strlen(t) > 3 ? -1 : 0;
  for (const char *c = t; *c && k >= 0; c++) k = *c >= '0' && *c <= '9' ? k * 10 + (*c - '0') : -1;
  return k >= 1 && k <= nfree ? k - 1 : -1;
}

/* The modes of rq->sim computed (1), or an answer queued / rq suspended. */
int cd_api_modes_wait(cd_req *rq, int *nfree, enum MHD_Result *ret) {
  modes_cache *mc = modes_or_wait(rq, ret);
  if (!mc) return 0;
  if (mc->status != CD_OK) {
    *ret = modes_failed(rq, mc);
    return 0;
  }
  *nfree = mc->ms.nfree;
  return 1;
}

/* Mode k of s as computed; 0 ok. */
int cd_api_modes_kept(cd_sim *s, int *nfree, double *freq, int k, const double **shapes,
                      const int **coord) {
  pthread_mutex_lock(&s->mu);
  modes_cache *mc = s->ext;
  int ok = mc && mc->ended && mc->status == CD_OK && k >= 0 && k < mc->ms.nfree;
  pthread_mutex_unlock(&s->mu);
  if (!ok) return -1;
  *nfree = mc->ms.nfree;
  *freq = mc->ms.freq_hz[k];
  *shapes = mc->ms.shapes;
  *coord = mc->ms.coord;
  return 0;
}

/* GET /api/v1/simulations/{id}/modes/{k}.png (k from 1, lowest first) */
enum MHD_Result cd_api_mode_image(cd_req *rq) {
  enum MHD_Result ret;
  if (!cd_http_lookup(rq, rq->srv->store, "simulation", &ret)) return ret;
  cd_sim *s = rq->sim;
  /* the pose is the run's first sample, so the run comes first */
  if (!cd_http_ended_or_wait(rq, s)) return MHD_YES;
  int nfree = 0;
  if (!cd_api_modes_wait(rq, &nfree, &ret)) return ret;
  modes_cache *mc = s->ext;
  int k = cd_api_mode_number(rq->par[1], nfree);
  if (k < 0)
    return cd_http_problem(rq, 404, "not-found", "Not Found",
                           "no mode with this number (1 = the lowest)", NULL, NULL);
  if (s->samples == 0)
    return cd_http_problem(rq, 404, "not-found", "Not Found",
                           "the run has no samples (the picture's pose is its first)", NULL, NULL);
  return cd_http_lazy_png(rq, s, &mc->png[k], "m", k, "mode", queue_picture);
}
