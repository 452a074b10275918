/* POST /api/v1/reports: the engineering report of a run or a study as PDF
 * (or one HTML file with ?format=html). The body is a spec (run here, and
 * kept as a simulation), {"study": <study>} (run here, kept as a study),
 * {"simulation": "<id>"} or {"study_id": "<id>"} (stored ones). The request
 * first waits (suspended) on that entry, then on a report entry whose job
 * renders the document with the worker's renderer. */
#include "http_internal.h"
#include "store_db.h"

#include <cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
  cd_sim *target; /* the simulation or study run reported on */
  int html;
  unsigned char *bytes;
  size_t len;
  cd_metrics *metrics;
  cd_persist *persist; /* keeps the document with its target */
  int kept;            /* made before this request (the store's copy) */
} report;

/* Frees a report (the report entry's ext). */
static void report_free(void *p) {
  report *rp = p;
  cd_sim_unref(rp->target);
  free(rp->bytes);
  free(rp);
}

/* Report of one run, with its natural frequencies (computed here). */
static int run_report(cd_renderer *r, cd_sim *t, int html, unsigned char **out, size_t *len) {
  cd_mode_set ms;
  cd_failure fail;
  memset(&fail, 0, sizeof fail);
  if (cd_sim_need_result(t, 0) != 0 || cd_mode_set_alloc(t->model, &ms) != 0) return -3;
  cd_data *d = cd_data_new(t->model);
  cd_report_modes md = {.status = d ? cd_modes_into(t->model, d, &ms, &fail) : CD_ENOMEM};
  cd_data_free(d);
  md.nfree = ms.nfree;
  md.freq_hz = ms.freq_hz;
  md.shapes = ms.shapes;
  md.coord = ms.coord;
  md.message = fail.message;
  const int rc = html ? cd_report_html(r, t->model, &t->res, &md, NULL, out, len)
                      : cd_report_pdf(r, t->model, &t->res, &md, NULL, out, len);
  cd_mode_set_free(&ms);
  return rc;
}

/* Report of a study run. */
static int study_report(cd_renderer *r, cd_sim *t, int html, unsigned char **out, size_t *len) {
  const cd_study *st = NULL;
  cd_study_item *it = cd_study_items(t, &st);
  if (!it) return -3;
  int rc = html ? cd_report_study_html(r, st, it, it + st->nvariant, NULL, out, len)
                : cd_report_study_pdf(r, st, it, it + st->nvariant, NULL, out, len);
  free(it);
  return rc;
}

/* Job: renders the report of entry e (its ext) and publishes it. */
static void report_job(void *arg, cd_renderer **r, const int size[2]) {
  (void)size;
  cd_sim *e = arg;
  report *rp = e->ext;
  const double t0 = cd_clock_s();
  if (!*r) *r = cd_render_new(); /* NULL: the report has charts only */
  unsigned char *out = NULL;
  size_t len = 0;
  /* a report whose request is past its --max-wall is not drawn (a drawing
   * once begun runs to its end: the renderer has no cancel hook) */
  const double end = atomic_load(&e->deadline);
  int late = end > 0 && t0 >= end;
  int rc = late                                 ? -3
           : rp->target->kind == CD_ENTRY_STUDY ? study_report(*r, rp->target, rp->html, &out, &len)
                                                : run_report(*r, rp->target, rp->html, &out, &len);
  pthread_mutex_lock(&e->mu);
  if (rc == 0 && out) {
    rp->bytes = out;
    rp->len = len;
    cd_persist_put_blob(rp->persist, rp->target, rp->html ? "report.html" : "report.pdf", out, len);
    e->state = CD_SIM_DONE;
  } else {
    free(out);
    e->state = CD_SIM_FAILED;
  }
  pthread_mutex_unlock(&e->mu);
  cd_metrics_work(rp->metrics, CD_WORK_REPORT, cd_clock_s() - t0);
  cd_sim_notify(e);
  cd_sim_unref(e);
}

/* The entry the body names, with a reference; NULL with the answer queued. */
static cd_sim *target_of(cd_req *rq, enum MHD_Result *ret) {
  cd_server *srv = rq->srv;
  cJSON *o = rq->body ? cJSON_ParseWithLength(rq->body, rq->len) : NULL;
  cJSON *study = cJSON_GetObjectItemCaseSensitive(o, "study");
  cJSON *sim_id = cJSON_GetObjectItemCaseSensitive(o, "simulation");
  cJSON *study_id = cJSON_GetObjectItemCaseSensitive(o, "study_id");
  const int one = cJSON_IsObject(o) && cJSON_GetArraySize(o) == 1;
  cd_sim *s = NULL;
  if (one && cJSON_IsString(sim_id)) {
    s = cd_http_find_sim(rq, sim_id->valuestring, ret);
  } else if (one && cJSON_IsString(study_id)) {
    s = cd_store_get(srv->studies, study_id->valuestring);
    if (!s)
      *ret = cd_http_problem(rq, 404, "not-found", "Not Found",
                             "no study with this id (it may have been evicted)", NULL, NULL);
  } else if (one && cJSON_IsObject(study)) {
    char *text = cJSON_PrintUnformatted(study);
    if (!text)
      *ret = cd_http_problem(rq, 500, "out-of-memory", "Out of memory", NULL, NULL, NULL);
    else
      s = cd_study_submit(rq, text, strlen(text), ret); /* parsed by a worker */
    free(text);
  } else {
    /* a spec: malformed JSON and broken rules answered as for simulations */
    cd_spec_limits lim = {srv->cfg.max_steps, srv->cfg.max_links};
    cd_spec spec;
    cd_errors errs;
    cd_errors_init(&errs);
    cd_status st = cd_spec_parse(rq->body ? rq->body : "", rq->len, &lim, &spec, &errs);
    cd_model *m = st == CD_OK ? cd_model_new(&spec, &errs) : NULL;
    if (st == CD_OK && !m) cd_spec_free(&spec);
    if (m && cd_result_refused(rq, &spec, ret)) {
      cd_model_free(m);
      cd_spec_free(&spec);
    } else if (!m) {
      *ret = cd_http_parse_problem(rq,
                                   st == CD_EJSON               ? 400
                                   : (st == CD_ESPEC || errs.n) ? 422
                                                                : 500,
                                   &errs, "spec");
    } else if (!(s = cd_sim_new(&spec, m))) {
      cd_model_free(m);
      cd_spec_free(&spec);
      *ret = cd_http_problem(rq, 500, "internal", "Internal Server Error",
                             "cannot create the entry", NULL, NULL);
    } else if (cd_http_commit(rq, s, CD_DB_SIM, rq->body ? rq->body : "", rq->len, ret) != 0) {
      cd_sim_unref(s);
      s = NULL;
    } else {
      cd_store_put(srv->store, s);
      if (cd_persist_submit(srv->persist, srv->pool, s) != 0) {
        cd_persist_drop(srv->persist, s);
        cd_store_remove(srv->store, s);
        cd_sim_unref(s);
        s = NULL;
        *ret = cd_http_problem(rq, 503, "busy", "Service Unavailable",
                               "the job queue is full; retry later", NULL, NULL);
      }
    }
    cd_errors_free(&errs);
  }
  cJSON_Delete(o);
  return s;
}

/* Starts the report of the ended entry rq->sim: rq->sim becomes the report
 * entry. 0 ok, else the answer is queued in *ret. */
static int start_report(cd_req *rq, int html, enum MHD_Result *ret) {
  cd_sim *t = rq->sim;
  if (t->kind == CD_ENTRY_STUDY ? t->state != CD_SIM_DONE : t->samples == 0) {
    *ret = cd_http_problem(rq, 422, "nothing-to-report", "Nothing To Report",
                           t->kind == CD_ENTRY_STUDY ? "the study did not finish"
                                                     : "the run has no samples to report",
                           NULL, NULL);
    return -1;
  }
  report *rp = calloc(1, sizeof *rp);
  cd_spec none;
  memset(&none, 0, sizeof none);
  cd_sim *e = rp ? cd_sim_new(&none, NULL) : NULL;
  if (!e) {
    free(rp);
    *ret = cd_http_problem(rq, 500, "out-of-memory", "Out of memory", NULL, NULL, NULL);
    return -1;
  }
  rp->target = t; /* the request's reference goes to the report */
  rp->html = html;
  rp->metrics = rq->srv->metrics;
  rp->persist = rq->srv->persist;
  e->kind = CD_ENTRY_REPORT;
  e->ext = rp;
  e->ext_free = report_free;
  atomic_store(&e->deadline, rq->deadline); /* the job skips the drawing past it */
  rq->sim = e;
  /* made before (this process or an earlier one): the kept document */
  rp->bytes = t->persist ? (unsigned char *)cd_persist_blob(
                               rp->persist, t->id, html ? "report.html" : "report.pdf", &rp->len)
                         : NULL;
  if (rp->bytes) {
    rp->kept = 1;
    e->state = CD_SIM_DONE;
    return 0;
  }
  cd_sim_ref(e);
  if (cd_pool_call(rq->srv->pool, report_job, e) != 0) {
    cd_sim_unref(e);
    *ret = cd_http_problem(rq, 503, "busy", "Service Unavailable",
                           "the job queue is full; retry later", NULL, NULL);
    return -1;
  }
  return 0;
}

/* Is e a report kept from before this request (sent whatever its
 * request's time: nothing is drawn for it)? A report drawn for this
 * request and ended past its --max-wall is answered 422 like one still
 * drawing, whichever the handler sees first (it was answered 200 when its
 * end woke the handler before the deadline's sweep did). */
static int kept_report(cd_sim *e) { return e->kind == CD_ENTRY_REPORT && ((report *)e->ext)->kept; }

/* POST /api/v1/reports[?format=pdf|html] */
enum MHD_Result cd_api_reports(cd_req *rq) {
  const char *fmt = cd_http_arg(rq, "format");
  if (fmt && strcmp(fmt, "pdf") != 0 && strcmp(fmt, "html") != 0)
    return cd_http_problem(rq, 400, "bad-parameter", "Bad Request", "format is pdf or html", NULL,
                           NULL);
  const int html = fmt && !strcmp(fmt, "html");
  enum MHD_Result ret = MHD_NO;
  if (!rq->sim) {
    if (!(rq->sim = target_of(rq, &ret))) return ret;
    /* --max-wall covers the whole request: the run (if it is one), the
     * pictures and the document */
    if (rq->sim->kind == CD_ENTRY_SIM) cd_http_deadline(rq, rq->srv->cfg.max_wall);
  }
  if (cd_http_past_deadline(rq) && !kept_report(rq->sim))
    return cd_http_over_wall(rq, "--max-wall", rq->srv->cfg.max_wall, "the report");
  if (rq->sim->kind == CD_ENTRY_STUDY_PARSE && !cd_study_after_parse(rq, &ret)) return ret;
  if (rq->sim->kind != CD_ENTRY_REPORT) {
    if (!cd_http_ended_or_wait(rq, rq->sim)) return MHD_YES;
    if (start_report(rq, html, &ret) != 0) return ret;
    cd_http_watch(rq);
  }
  cd_sim *e = rq->sim;
  if (!cd_http_ended_or_wait(rq, e)) return MHD_YES;
  report *rp = e->ext;
  if (e->state != CD_SIM_DONE)
    return cd_http_problem(rq, 500, "render-failed", "Render Failed",
                           "the report could not be made", NULL, NULL);
  char disp[128];
  cd_sim *t = rp->target;
  snprintf(disp, sizeof disp, "%s; filename=\"cranedyn-%s-%.16s.%s\"",
           html ? "inline" : "attachment", t->kind == CD_ENTRY_STUDY ? "study" : "report",
           t->kind == CD_ENTRY_STUDY ? t->id : t->spec.hash_hex, html ? "html" : "pdf");
  /* the report is one file: nothing outside it may load */
  static const char csp[] = "default-src 'none'; img-src data:; style-src 'unsafe-inline'; "
                            "base-uri 'none'; form-action 'none'; frame-ancestors 'none'";
  if (html)
    return cd_http_send_kept(rq, 200, e, rp->bytes, rp->len, "text/html; charset=utf-8",
                             (const char *const[]){"Content-Disposition", disp,
                                                   MHD_HTTP_HEADER_CACHE_CONTROL, "no-store",
                                                   "Content-Security-Policy", csp, NULL});
  return cd_http_send_kept(rq, 200, e, rp->bytes, rp->len, "application/pdf",
                           (const char *const[]){"Content-Disposition", disp,
                                                 MHD_HTTP_HEADER_CACHE_CONTROL, "no-store", NULL});
}
