/* Prometheus counters of the service, updated with atomics. */
#include "cdserver.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const int status_codes[] = {200, 201, 202, 204, 304, 400, 401, 404,
                                   405, 413, 415, 422, 500, 501, 503};
enum { NSTATUS = sizeof status_codes / sizeof status_codes[0] + 1 }; /* + other */

struct cd_metrics {
  atomic_long requests[CD_NROUTE][NSTATUS];
  atomic_long sims_ok, sims_failed, renders;
  atomic_llong engine_us, json_us, render_us;
  atomic_long work[CD_NWORK];
  atomic_llong work_us[CD_NWORK];
  atomic_long guard[CD_NGUARD];
  atomic_long oom[2];                     /* answering, in a job */
  atomic_llong last_oom_us, last_done_us; /* monotonic */
};

static const char *const guard_names[CD_NGUARD] = {
    "per_client_limit",   "connection_limit", "idle_evicted", "header_deadline",
    "keepalive_deadline", "body_deadline",    "bad_framing"};

static const char *const work_names[CD_NWORK] = {
    "study_run", "study_chart", "variant_json", "modes", "mode_picture", "report", "video"};

static const char *const route_names[CD_NROUTE] = {
    "health",  "examples",    "example",       "validate",  "simulations", "simulation",
    "image",   "csv",         "openapi",       "metrics",   "static",      "studies",
    "study",   "study_image", "study_variant", "study_csv", "modes",       "mode_image",
    "reports", "animation",   "mode_video",    "scene",     "schema",      "none"};

/* Zeroed counters. */
cd_metrics *cd_metrics_new(void) { return calloc(1, sizeof(cd_metrics)); }

/* Frees the counters. */
void cd_metrics_free(cd_metrics *m) { free(m); }

/* Slot of a status code (the last one is "other"). */
static int status_slot(int status) {
  for (int i = 0; i < NSTATUS - 1; i++)
    if (status_codes[i] == status) return i;
  return NSTATUS - 1;
}

/* Counts one answered request. */
void cd_metrics_request(cd_metrics *m, int route, int status) {
  if (route < 0 || route >= CD_NROUTE) route = CD_ROUTE_NONE;
  atomic_fetch_add(&m->requests[route][status_slot(status)], 1);
}

/* Counts one simulation and its engine and JSON-writer time. */
void cd_metrics_simulation(cd_metrics *m, int ok, double engine_s, double json_s) {
  if (ok) atomic_store(&m->last_done_us, (long long)(cd_clock_s() * 1e6));
  atomic_fetch_add(ok ? &m->sims_ok : &m->sims_failed, 1);
  atomic_fetch_add(&m->engine_us, (long long)(engine_s * 1e6));
  atomic_fetch_add(&m->json_us, (long long)(json_s * 1e6));
}

/* Counts render time. */
void cd_metrics_render(cd_metrics *m, double render_s) {
  atomic_fetch_add(&m->renders, 1);
  atomic_fetch_add(&m->render_us, (long long)(render_s * 1e6));
}

/* Counts one function job. */
void cd_metrics_work(cd_metrics *m, int kind, double seconds) {
  if (!m || kind < 0 || kind >= CD_NWORK) return;
  atomic_fetch_add(&m->work[kind], 1);
  atomic_fetch_add(&m->work_us[kind], (long long)(seconds * 1e6));
}

/* Counts running out of memory and when. */
void cd_metrics_oom(cd_metrics *m, int in_job) {
  if (!m) return;
  atomic_fetch_add(&m->oom[in_job ? 1 : 0], 1);
  atomic_store(&m->last_oom_us, (long long)(cd_clock_s() * 1e6));
}

int cd_metrics_degraded(cd_metrics *m) {
  long long oom = atomic_load(&m->last_oom_us), done = atomic_load(&m->last_done_us);
  return oom > 0 && oom > done && cd_clock_s() * 1e6 - (double)oom < 30e6;
}

/* Counts one guard action. */
void cd_metrics_guard(cd_metrics *m, int kind) {
  if (m && kind >= 0 && kind < CD_NGUARD) atomic_fetch_add(&m->guard[kind], 1);
}

/* The exposition text: requests by route and status, runs, seconds, gauges. */
char *cd_metrics_text(cd_metrics *m, int queue_len, int running, int store, size_t *len) {
  cd_buf b = {0};
  cd_buf_printf(&b,
                "# HELP cranedyn_http_requests_total HTTP requests answered, by route and status.\n"
                "# TYPE cranedyn_http_requests_total counter\n");
  for (int r = 0; r < CD_NROUTE; r++)
    for (int k = 0; k < NSTATUS; k++) {
      long v = atomic_load(&m->requests[r][k]);
      if (!v) continue;
      if (k < NSTATUS - 1)
        cd_buf_printf(&b, "cranedyn_http_requests_total{route=\"%s\",status=\"%d\"} %ld\n",
                      route_names[r], status_codes[k], v);
      else
        cd_buf_printf(&b, "cranedyn_http_requests_total{route=\"%s\",status=\"other\"} %ld\n",
                      route_names[r], v);
    }
  cd_buf_printf(&b,
                "# HELP cranedyn_simulations_total Simulations run, by outcome.\n"
                "# TYPE cranedyn_simulations_total counter\n"
                "cranedyn_simulations_total{outcome=\"done\"} %ld\n"
                "cranedyn_simulations_total{outcome=\"failed\"} %ld\n"
                "# HELP cranedyn_engine_seconds_total Wall time spent in cd_simulate.\n"
                "# TYPE cranedyn_engine_seconds_total counter\n"
                "cranedyn_engine_seconds_total %.6f\n"
                "# HELP cranedyn_json_seconds_total Wall time spent writing result JSON.\n"
                "# TYPE cranedyn_json_seconds_total counter\n"
                "cranedyn_json_seconds_total %.6f\n"
                "# HELP cranedyn_render_seconds_total Wall time spent rendering images.\n"
                "# TYPE cranedyn_render_seconds_total counter\n"
                "cranedyn_render_seconds_total %.6f\n"
                "# HELP cranedyn_renders_total Render jobs run.\n"
                "# TYPE cranedyn_renders_total counter\n"
                "cranedyn_renders_total %ld\n"
                "# HELP cranedyn_queue_length Jobs waiting for a worker.\n"
                "# TYPE cranedyn_queue_length gauge\n"
                "cranedyn_queue_length %d\n"
                "# HELP cranedyn_jobs_running Jobs being run by a worker.\n"
                "# TYPE cranedyn_jobs_running gauge\n"
                "cranedyn_jobs_running %d\n"
                "# HELP cranedyn_store_entries Results held in the store.\n"
                "# TYPE cranedyn_store_entries gauge\n"
                "cranedyn_store_entries %d\n",
                atomic_load(&m->sims_ok), atomic_load(&m->sims_failed),
                (double)atomic_load(&m->engine_us) * 1e-6, (double)atomic_load(&m->json_us) * 1e-6,
                (double)atomic_load(&m->render_us) * 1e-6, atomic_load(&m->renders), queue_len,
                running, store);
  cd_buf_printf(
      &b,
      "# HELP cranedyn_work_total Worker jobs of the studies, modes and reports routes, by kind.\n"
      "# TYPE cranedyn_work_total counter\n");
  for (int k = 0; k < CD_NWORK; k++)
    cd_buf_printf(&b, "cranedyn_work_total{kind=\"%s\"} %ld\n", work_names[k],
                  atomic_load(&m->work[k]));
  cd_buf_printf(&b, "# HELP cranedyn_work_seconds_total Wall time of those jobs, by kind.\n"
                    "# TYPE cranedyn_work_seconds_total counter\n");
  for (int k = 0; k < CD_NWORK; k++)
    cd_buf_printf(&b, "cranedyn_work_seconds_total{kind=\"%s\"} %.6f\n", work_names[k],
                  (double)atomic_load(&m->work_us[k]) * 1e-6);
  cd_buf_printf(&b, "# HELP cranedyn_guard_total Connections refused or cut off, and requests "
                    "refused for their framing, by reason.\n"
                    "# TYPE cranedyn_guard_total counter\n");
  for (int k = 0; k < CD_NGUARD; k++)
    cd_buf_printf(&b, "cranedyn_guard_total{reason=\"%s\"} %ld\n", guard_names[k],
                  atomic_load(&m->guard[k]));
  cd_buf_printf(&b,
                "# HELP cranedyn_out_of_memory_total Times memory ran out, in a job or in "
                "answering (each answered 503).\n"
                "# TYPE cranedyn_out_of_memory_total counter\n"
                "cranedyn_out_of_memory_total{where=\"job\"} %ld\n"
                "cranedyn_out_of_memory_total{where=\"answer\"} %ld\n",
                atomic_load(&m->oom[1]), atomic_load(&m->oom[0]));
  return cd_buf_take(&b, len);
}
