/* Size of a result before it runs, from its spec: samples x series. A
 * finished run holds its series (8 bytes a value), the engine's JSON and
 * the CSV (each at most CD_FMT_MAX digits and a separator a value), so a
 * spec whose estimate is over --max-result-bytes is refused before it runs
 * (422, naming the limit) instead of pinning gigabytes. */
#include "http_internal.h"

#include <math.h>
#include <stdio.h>

enum { TEXT_PER_VALUE = 27 }; /* CD_FMT_MAX (26) digits and a comma */

/* Output samples of a spec: 0, output_dt, ..., t_end (as the engine). */
static double samples(const cd_spec *s) {
  if (!(s->output_dt > 0) || !(s->t_end >= 0)) return 0;
  return floor(s->t_end / s->output_dt + 1e-9) + 2;
}

/* Values a sample holds: t, q and qd of every coordinate, points, drive
 * forces, the three axes of every support element, the energies. */
static double values_per_sample(const cd_spec *s) {
  int ndrive = 0;
  for (int i = 0; i < s->nlink; i++) ndrive += s->link[i].driven != 0;
  double nfull = 6.0 + (s->nlink > 0 ? s->nlink - 1 : 0);
  return 1 + 2 * nfull + 3.0 * s->npoint + ndrive + 3.0 * s->nsde + CD_NENERGY;
}

double cd_result_series_bytes(const cd_spec *s) { return samples(s) * values_per_sample(s) * 8.0; }

double cd_result_points_bytes(const cd_spec *s) {
  return 2.0 * sizeof(int) + samples(s) * (1 + 3.0 * s->npoint) * 8.0;
}

double cd_result_estimate(const cd_spec *s) {
  double v = samples(s) * values_per_sample(s);
  return v * (8.0 + 2.0 * TEXT_PER_VALUE); /* series, JSON, CSV */
}

/* Queues the 422 of a spec whose result would be over the limit. */
int cd_result_refused(cd_req *rq, const cd_spec *s, enum MHD_Result *ret) {
  double est = cd_result_estimate(s), lim = rq->srv->cfg.max_result_bytes;
  if (!(lim > 0) || est <= lim) return 0;
  char d[256];
  snprintf(d, sizeof d,
           "the result would take about %.0f bytes (%.0f samples x %.0f series, as values, JSON "
           "and CSV), over this server's limit --max-result-bytes %.0f; raise "
           "simulation.output_dt or shorten simulation.t_end",
           est, samples(s), values_per_sample(s), lim);
  cd_errors errs;
  cd_errors_init(&errs);
  cd_errors_add(&errs, "simulation.output_dt",
                "the result would be %.0f bytes, over --max-result-bytes %.0f", est, lim);
  *ret = cd_http_problem(rq, 422, "limit-exceeded", "Limit Exceeded", d, &errs, NULL);
  cd_errors_free(&errs);
  return 1;
}

/* The wall limit of the job a request waits on. */
void cd_http_deadline(cd_req *rq, double seconds) {
  if (!(seconds > 0) || !rq->sim) return;
  /* half a second of grace: a job that stops itself at the limit (the
   * engine does) ends first, and its failed entry is what is answered */
  rq->deadline = cd_clock_s() + seconds + 0.5;
  cd_http_watch(rq);
}

void cd_http_watch(cd_req *rq) {
  int k = rq->watch[0] ? 1 : 0;
  if (rq->deadline > 0 && !rq->watch[k])
    rq->watch[k] = cd_guard_watch(rq->srv->guard, rq->sim, rq->deadline);
}

int cd_http_past_deadline(cd_req *rq) { return rq->deadline > 0 && cd_clock_s() >= rq->deadline; }

enum MHD_Result cd_http_over_wall(cd_req *rq, const char *flag, double limit, const char *what) {
  char d[256], extra[96];
  snprintf(d, sizeof d,
           "%s took longer than this server's limit %s %g s (the whole job: run, result, "
           "pictures, report)",
           what, flag, limit);
  snprintf(extra, sizeof extra, "{\"id\":\"%s\",\"failure_status\":\"limit\"}",
           rq->sim ? rq->sim->id : "");
  return cd_http_problem(rq, 422, "limit-exceeded", "Limit Exceeded", d, NULL, extra);
}
