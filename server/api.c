/* Route handlers of the API, the metrics and the static page. Each runs in
 * an HTTP thread once the request body is in; none blocks on a simulation:
 * a handler that must wait suspends its connection and runs again when the
 * simulation changes. */
#include "http_internal.h"
#include "store_db.h"
#include "trace.h"

#include <cJSON.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define API "/api/v1"

/* GET /api/v1/health */
static enum MHD_Result health(cd_req *rq) {
  cd_server *s = rq->srv;
  cJSON *st = cJSON_CreateObject();
  cJSON_AddNumberToObject(st, "entries", cd_store_count(s->store));
  cJSON_AddNumberToObject(st, "capacity", s->cfg.store);
  cJSON_AddNumberToObject(st, "cache_bytes", (double)cd_store_bytes(s->store));
  /* degraded too while the durable store does not answer (new jobs: 503) */
  const int store_ok = cd_persist_health(s->persist, st) == 0;
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "status",
                          cd_metrics_degraded(s->metrics) || !store_ok ? "degraded" : "ok");
  cJSON_AddStringToObject(o, "version", CD_VERSION);
  cJSON_AddNumberToObject(o, "workers", cd_pool_workers(s->pool));
  cJSON *q = cJSON_AddObjectToObject(o, "queue");
  cJSON_AddNumberToObject(q, "length", cd_pool_queued(s->pool));
  cJSON_AddNumberToObject(q, "capacity", cd_pool_capacity(s->pool));
  cJSON_AddNumberToObject(q, "running", cd_pool_running(s->pool));
  cJSON_AddItemToObject(o, "store", st);
  return cd_http_json(rq, 200, o);
}

/* GET /api/v1/examples */
static enum MHD_Result examples(cd_req *rq) {
  cJSON *o = cJSON_CreateObject();
  cJSON *a = cJSON_AddArrayToObject(o, "examples");
  for (int i = 0; i < cd_examples_count(); i++) {
    cJSON *e = cJSON_CreateObject();
    char url[128];
    snprintf(url, sizeof url, API "/examples/%s", cd_example_name(i));
    cJSON_AddStringToObject(e, "name", cd_example_name(i));
    cJSON_AddStringToObject(e, "title", cd_example_title(i));
    cJSON_AddStringToObject(e, "url", url);
    cJSON_AddItemToArray(a, e);
  }
  return cd_http_json(rq, 200, o);
}

/* GET /api/v1/examples/{name} */
static enum MHD_Result example(cd_req *rq) {
  size_t len = 0;
  char *s = cd_example_json(rq->par[0], &len);
  if (!s) return cd_http_problem(rq, 404, "not-found", "Not Found", "no such example", NULL, NULL);
  return cd_http_owned(rq, 200, "application/json", s, len);
}

/* Parses the body as a spec. 0 ok; else the status (400 or 422) with errs
 * filled, or 500. */
static int parse_body(cd_req *rq, cd_spec *spec, cd_model **m, cd_errors *errs) {
  cd_spec_limits lim = {rq->srv->cfg.max_steps, rq->srv->cfg.max_links};
  const char *b = rq->body ? rq->body : "";
  cd_status st = cd_spec_parse(b, rq->len, &lim, spec, errs);
  if (st == CD_EJSON) return 400;
  if (st == CD_ESPEC) return 422;
  if (st != CD_OK) return 500;
  if (m) {
    *m = cd_model_new(spec, errs);
    if (!*m) {
      cd_spec_free(spec);
      return errs->n ? 422 : 500;
    }
  }
  return 0;
}

/* POST /api/v1/validate: 200 with the list of broken rules (maybe empty). */
static enum MHD_Result validate(cd_req *rq) {
  cd_spec spec;
  cd_model *m = NULL;
  cd_errors errs;
  cd_errors_init(&errs);
  int code = parse_body(rq, &spec, &m, &errs);
  enum MHD_Result ret;
  if (code == 0 || code == 422) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddBoolToObject(o, "valid", code == 0);
    cJSON *a = cJSON_AddArrayToObject(o, "errors");
    for (int i = 0; i < errs.n; i++) {
      cJSON *e = cJSON_CreateObject();
      cJSON_AddStringToObject(e, "path", errs.e[i].path);
      cJSON_AddStringToObject(e, "rule", errs.e[i].rule);
      cJSON_AddItemToArray(a, e);
    }
    if (code == 0) cJSON_AddStringToObject(o, "hash", spec.hash_hex);
    ret = cd_http_json(rq, 200, o);
  } else {
    ret = cd_http_parse_problem(rq, code, &errs, "spec");
  }
  if (code == 0) {
    cd_model_free(m);
    cd_spec_free(&spec);
  }
  cd_errors_free(&errs);
  return ret;
}

/* A response body made of pieces read in place: texts made for it (owned)
 * and the entry's (the engine's JSON, the pictures' base64 taken from it),
 * which it references, so no per-request copy of the large parts. */
enum { NPIECE = 2 * CD_SIM_MAX_IMAGES + 8 };
typedef struct {
  cd_sim *sim;
  const char *p[NPIECE];
  size_t n[NPIECE];
  int np;
  char *own[NPIECE]; /* freed with the body */
  int nown;
  int oom;
} spliced;

/* Appends n bytes at p as the next piece; own: the body frees p. A NULL p
 * (a failed allocation) marks the body out of memory. */
static void piece(spliced *b, const char *p, size_t n, int own) {
  if (!p || b->np == NPIECE || b->nown == NPIECE) {
    if (own) free((char *)p);
    b->oom = 1;
    return;
  }
  b->p[b->np] = p;
  b->n[b->np++] = n;
  if (own) b->own[b->nown++] = (char *)p;
}

/* A piece printed like printf, owned. */
__attribute__((format(printf, 2, 3))) static void piecef(spliced *b, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  const int n = vsnprintf(NULL, 0, fmt, ap);
  va_end(ap);
  char *t = n >= 0 ? malloc((size_t)n + 1) : NULL;
  if (t) {
    va_start(ap, fmt);
    vsnprintf(t, (size_t)n + 1, fmt, ap);
    va_end(ap);
  }
  piece(b, t, t ? (size_t)n : 0, 1);
}

/* Content reader of a spliced body. */
static ssize_t spliced_read(void *cls, uint64_t pos, char *buf, size_t max) {
  spliced *b = cls;
  size_t done = 0;
  uint64_t off = 0;
  for (int i = 0; i < b->np && done < max; i++) {
    if (pos < off + b->n[i]) {
      size_t from = (size_t)(pos - off);
      size_t n = b->n[i] - from;
      if (n > max - done) n = max - done;
      memcpy(buf + done, b->p[i] + from, n);
      done += n;
      pos += n;
    }
    off += b->n[i];
  }
  return done ? (ssize_t)done : MHD_CONTENT_READER_END_OF_STREAM;
}

/* Frees a spliced body and drops its reference. */
static void spliced_free(void *cls) {
  spliced *b = cls;
  if (b->sim) cd_sim_unref(b->sim);
  for (int i = 0; i < b->nown; i++) free(b->own[i]);
  free(b);
}

/* Appends the members of the cJSON object o (printed without its braces,
 * after a comma) and deletes it; nothing for an empty object. */
static void members(spliced *b, cJSON *o) {
  char *t = cJSON_PrintUnformatted(o);
  cJSON_Delete(o);
  size_t n = t ? strlen(t) : 0;
  if (!t || n < 2) {
    piece(b, t, 0, 1);
    return;
  }
  if (n == 2) { /* {} */
    free(t);
    return;
  }
  t[0] = ','; /* ,"a":1,"b":2} : the closing brace dropped by the length */
  piece(b, t, n - 1, 1);
}

/* Status document of s: {"id", "status", "progress", "spec_hash", "links",
 * ["images", "videos", "timing"], ["failure"], ["result"]}: the engine's
 * JSON spliced in when the run has ended, and with inline_images each
 * drawn picture as base64, which the worker that drew it made (taken from
 * the entry: only this answer inlines them), else made here. */
static enum MHD_Result send_sim(cd_req *rq, cd_sim *s, int status, int inline_images) {
  pthread_mutex_lock(&s->mu);
  cd_sim_state state = s->state;
  pthread_mutex_unlock(&s->mu);
  int ended = state == CD_SIM_DONE || state == CD_SIM_FAILED;
  char base[96];
  snprintf(base, sizeof base, API "/simulations/%s", s->id);
  spliced *b = calloc(1, sizeof *b);
  if (!b) return cd_http_owned(rq, 500, "application/json", NULL, 0);
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "id", s->id);
  cJSON_AddStringToObject(o, "status", cd_sim_state_name(state));
  cJSON_AddNumberToObject(o, "progress", atomic_load(&s->progress));
  cJSON_AddStringToObject(o, "spec_hash", s->spec.hash_hex);
  cJSON *links = cJSON_AddObjectToObject(o, "links");
  cJSON_AddStringToObject(links, "self", base);
  char url[160];
  snprintf(url, sizeof url, "%s/result.csv", base);
  cJSON_AddStringToObject(links, "csv", url);
  snprintf(url, sizeof url, "%s/animation.mp4", base);
  cJSON_AddStringToObject(links, "animation", url);
  char *head = cJSON_PrintUnformatted(o);
  cJSON_Delete(o);
  piece(b, head, head ? strlen(head) - 1 : 0, 1); /* {"id":...,"links":{...} without its } */
  cJSON *rest = cJSON_CreateObject();
  if (ended) {
    int n = 0;
    const char *const *names = cd_render_names(&n);
    for (int k = 0; k < n && k < CD_SIM_MAX_IMAGES; k++) {
      if (k)
        piecef(b, ",\"%s\":", names[k]);
      else
        piecef(b, ",\"images\":{\"%s\":", names[k]);
      char *b64 = NULL;
      size_t blen = 0;
      if (inline_images) {
        pthread_mutex_lock(&s->mu);
        b64 = s->png[k].b64, blen = s->png[k].b64_len;
        s->png[k].b64 = NULL, s->png[k].b64_len = 0;
        if (!b64 && s->png[k].buf) b64 = cd_base64_json(s->png[k].buf, s->png[k].len, &blen);
        pthread_mutex_unlock(&s->mu);
      }
      if (b64) /* base64 needs no escape in a JSON string */
        piece(b, b64, blen, 1);
      else
        piecef(b, "\"%s/images/%s.png\"", base, names[k]);
    }
    piece(b, n > 0 ? "}" : ",\"images\":{}", n > 0 ? 1 : 12, 0);
    cd_media_status(s, rest);
    cJSON *t = cJSON_AddObjectToObject(rest, "timing");
    cJSON_AddNumberToObject(t, "engine_s", s->engine_s);
    cJSON_AddNumberToObject(t, "json_s", s->json_s);
  }
  if (state == CD_SIM_FAILED) {
    cJSON *f = cJSON_AddObjectToObject(rest, "failure");
    cJSON_AddStringToObject(f, "status", cd_status_name(s->status));
    cJSON_AddNumberToObject(f, "t", s->res.failure.t);
    cJSON_AddNumberToObject(f, "coord", s->res.failure.coord);
    cJSON_AddStringToObject(f, "message", s->res.failure.message);
  }
  members(b, rest);
  if (ended && s->json) { /* the engine's text follows */
    piece(b, ",\"result\":", 10, 0);
    piece(b, s->json, s->json_len, 0);
  }
  piece(b, "}", 1, 0);
  if (b->oom) {
    spliced_free(b);
    return cd_http_owned(rq, 500, "application/json", NULL, 0);
  }
  uint64_t total = 0;
  for (int i = 0; i < b->np; i++) total += b->n[i];
  cd_sim_ref(s);
  b->sim = s;
  struct MHD_Response *r =
      MHD_create_response_from_callback(total, 64 * 1024, spliced_read, b, spliced_free);
  if (!r) {
    spliced_free(b);
    return MHD_NO;
  }
  MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, "application/json");
  MHD_add_response_header(r, MHD_HTTP_HEADER_CACHE_CONTROL, "no-store");
  return cd_http_send(rq, status, r);
}

/* Queues the 422 of a run that ended in failure, pointing at its entry. */
static enum MHD_Result failed_run(cd_req *rq, cd_sim *s) {
  char d[512], extra[160];
  const cd_failure *f = &s->res.failure;
  const char *slug = "simulation-failed", *title = "Simulation Failed";
  if (s->status == CD_ELIMIT) {
    slug = "limit-exceeded";
    title = "Limit Exceeded";
    snprintf(d, sizeof d,
             "the run was stopped at t = %g s by the server's limit (--max-wall %g s, --max-steps "
             "%g): %s",
             f->t, rq->srv->cfg.max_wall, rq->srv->cfg.max_steps, f->message);
  } else {
    snprintf(d, sizeof d, "%s at t = %g s (coordinate %d): %s", cd_status_name(s->status), f->t,
             f->coord, f->message);
  }
  snprintf(extra, sizeof extra, "{\"id\":\"%s\",\"failure_status\":\"%s\",\"t\":%.17g}", s->id,
           cd_status_name(s->status), f->t);
  if (s->status == CD_ENOMEM) /* the server's trouble: 503, retry later */
    return cd_http_problem(rq, 503, "out-of-memory", "Out of memory", d, NULL, extra);
  return cd_http_problem(rq, 422, slug, title, d, NULL, extra);
}

/* Are all pictures of s drawn (or given up)? If not, suspends rq on s. */
static int images_or_wait(cd_req *rq, cd_sim *s) {
  int n = 0, all = 1;
  cd_render_names(&n);
  pthread_mutex_lock(&s->mu);
  for (int k = 0; k < n && k < CD_SIM_MAX_IMAGES; k++)
    if (s->png[k].pending) all = 0;
  if (!all) cd_http_wait(rq, s);
  pthread_mutex_unlock(&s->mu);
  return all;
}

/* Has s ended, with every picture drawn when they are asked inline? */
static int complete(cd_sim *s, int inline_images) {
  int n = 0, all = 1;
  cd_render_names(&n);
  pthread_mutex_lock(&s->mu);
  int ended = s->state == CD_SIM_DONE || s->state == CD_SIM_FAILED;
  for (int k = 0; inline_images && k < n && k < CD_SIM_MAX_IMAGES; k++)
    all &= s->png[k].buf != NULL;
  pthread_mutex_unlock(&s->mu);
  return ended && all;
}

/* Has the run of s ended here with its end not yet committed to the
 * durable store (which it is published after)? */
static int ending(cd_sim *s) {
  pthread_mutex_lock(&s->mu);
  int e = s->ending;
  pthread_mutex_unlock(&s->mu);
  return e;
}

/* POST /api/v1/simulations[?async=1][&images=inline]. */
static enum MHD_Result simulations(cd_req *rq) {
  const char *inl = cd_http_arg(rq, "images");
  int inline_images = inl && !strcmp(inl, "inline");
  if (!rq->sim) {
    int async = cd_http_flag(rq, "async");
    cd_spec spec;
    cd_model *m = NULL;
    cd_errors errs;
    cd_errors_init(&errs);
    int code = parse_body(rq, &spec, &m, &errs);
    if (code) {
      enum MHD_Result ret = cd_http_parse_problem(rq, code, &errs, "spec");
      cd_errors_free(&errs);
      return ret;
    }
    cd_errors_free(&errs);
    enum MHD_Result refused;
    if (cd_result_refused(rq, &spec, &refused)) {
      cd_model_free(m);
      cd_spec_free(&spec);
      return refused;
    }
    /* the same spec and engine build: the stored result, unless ?fresh=1 */
    const int fresh = cd_http_flag(rq, "fresh");
    cd_sim *s =
        fresh || inline_images ? NULL : cd_persist_same(rq->srv->persist, rq->srv->store, &spec);
    if (s) {
      cd_model_free(m);
      cd_spec_free(&spec);
      rq->sim = s;
      snprintf(rq->location, sizeof rq->location, API "/simulations/%s", s->id);
      if (async) return send_sim(rq, s, 202, 0);
      return s->state == CD_SIM_FAILED ? failed_run(rq, s) : send_sim(rq, s, 201, 0);
    }
    s = cd_sim_new(&spec, m);
    if (!s) {
      cd_model_free(m);
      cd_spec_free(&spec);
      return cd_http_problem(rq, 500, "internal", "Internal Server Error",
                             "cannot create the entry", NULL, NULL);
    }
    s->render_all = inline_images;
    enum MHD_Result ret;
    if (cd_http_commit(rq, s, CD_DB_SIM, rq->body ? rq->body : "", rq->len, &ret) != 0) {
      cd_sim_unref(s);
      return ret;
    }
    cd_store_put(rq->srv->store, s);
    if (cd_persist_submit(rq->srv->persist, rq->srv->pool, s) != 0) {
      cd_persist_drop(rq->srv->persist, s);
      cd_store_remove(rq->srv->store, s);
      cd_sim_unref(s);
      return cd_http_problem(rq, 503, "busy", "Service Unavailable",
                             "the job queue is full; retry later", NULL, NULL);
    }
    rq->sim = s;
    CD_TRACE_SINCE(rq->t0, s->id, "post-to-queued");
    snprintf(rq->location, sizeof rq->location, API "/simulations/%s", s->id);
    if (async) return send_sim(rq, s, 202, 0);
    cd_http_deadline(rq, rq->srv->cfg.max_wall);
  }
  if (cd_http_past_deadline(rq) && !complete(rq->sim, inline_images))
    return ending(rq->sim)
               ? cd_http_problem(rq, 503, "store-unavailable", "Service Unavailable",
                                 "the run ended, but the result store has not taken its end "
                                 "yet: GET the Location later",
                                 NULL, NULL)
               : cd_http_over_wall(rq, "--max-wall", rq->srv->cfg.max_wall, "the simulation");
  if (!cd_http_ended_or_wait(rq, rq->sim)) return MHD_YES;
  if (rq->sim->state == CD_SIM_FAILED) return failed_run(rq, rq->sim);
  if (inline_images && !images_or_wait(rq, rq->sim)) return MHD_YES;
  /* pictures left undrawn because the job reached its --max-wall */
  const double end = atomic_load(&rq->sim->deadline);
  if (inline_images && !complete(rq->sim, 1) && end > 0 && cd_clock_s() >= end)
    return cd_http_over_wall(rq, "--max-wall", rq->srv->cfg.max_wall, "the simulation");
  CD_TRACE_SINCE(rq->t0, rq->sim->id, "post-to-answer");
  CD_TRACE_BEGIN(tr_send);
  enum MHD_Result ret = send_sim(rq, rq->sim, 201, inline_images);
  CD_TRACE_END(tr_send, rq->sim->id, "answer-document");
  return ret;
}

/* GET /api/v1/simulations/{id} */
static enum MHD_Result simulation(cd_req *rq) {
  enum MHD_Result ret;
  if (!cd_http_lookup(rq, rq->srv->store, "simulation", &ret)) return ret;
  return send_sim(rq, rq->sim, 200, 0);
}

/* Queues the job that draws image k of s. */
static int queue_image(cd_req *rq, cd_sim *s, int k) {
  return cd_pool_submit(rq->srv->pool, CD_JOB_RENDER, s, k);
}

/* GET /api/v1/simulations/{id}/images/{name}.png: rendered by a worker on
 * the first request (or at the end of the run), then kept in the entry. */
static enum MHD_Result image(cd_req *rq) {
  int n = 0, k = -1;
  const char *const *names = cd_render_names(&n);
  for (int i = 0; i < n && i < CD_SIM_MAX_IMAGES; i++)
    if (!strcmp(names[i], rq->par[1])) k = i;
  if (k < 0) return cd_http_problem(rq, 404, "not-found", "Not Found", "no such image", NULL, NULL);
  enum MHD_Result ret;
  if (!cd_http_lookup(rq, rq->srv->store, "simulation", &ret)) return ret;
  cd_sim *s = rq->sim;
  if (!cd_http_ended_or_wait(rq, s)) return MHD_YES;
  if (s->samples == 0)
    return cd_http_problem(rq, 404, "not-found", "Not Found", "the run has no samples to draw",
                           NULL, NULL);
  return cd_http_lazy_png(rq, s, &s->png[k], "", k, "image", queue_image);
}

/* GET /api/v1/simulations/{id}/result.csv */
static enum MHD_Result csv(cd_req *rq) {
  enum MHD_Result ret;
  if (!cd_http_lookup(rq, rq->srv->store, "simulation", &ret)) return ret;
  cd_sim *s = rq->sim;
  if (!cd_http_ended_or_wait(rq, s)) return MHD_YES;
  pthread_mutex_lock(&s->mu);
  const int made = s->csv != NULL;
  pthread_mutex_unlock(&s->mu);
  size_t len = 0;
  const char *text = cd_sim_csv(s, &len);
  if (!text)
    return cd_http_problem(rq, 500, "internal", "Internal Server Error",
                           s->json ? "out of memory making the CSV" : "no CSV for this run", NULL,
                           NULL);
  if (!made) cd_store_trim(rq->srv->store); /* the entry grew */
  char etag[64];
  snprintf(etag, sizeof etag, "\"%.16s-csv\"", s->id);
  return cd_http_send_kept(rq, 200, s, text, len, "text/csv; charset=utf-8",
                           (const char *const[]){MHD_HTTP_HEADER_CACHE_CONTROL,
                                                 "private, max-age=3600", MHD_HTTP_HEADER_ETAG,
                                                 etag, NULL});
}

/* GET /api/v1/openapi.json */
static enum MHD_Result openapi(cd_req *rq) {
  size_t len = 0;
  const char *doc = cd_openapi_json(&len);
  return cd_http_static_doc(rq, doc, len, "application/json");
}

/* GET /metrics */
static enum MHD_Result metrics(cd_req *rq) {
  cd_server *s = rq->srv;
  size_t len = 0;
  char *t = cd_metrics_text(s->metrics, cd_pool_queued(s->pool), cd_pool_running(s->pool),
                            cd_store_count(s->store), &len);
  /* requests between their first call and their completion (this one
   * included): a request that is never completed shows here */
  char active[192];
  int n = snprintf(active, sizeof active,
                   "# HELP cranedyn_http_requests_active Requests in progress, this one included.\n"
                   "# TYPE cranedyn_http_requests_active gauge\n"
                   "cranedyn_http_requests_active %d\n",
                   atomic_load(&s->active));
  char *all = t ? realloc(t, len + (size_t)n + 1) : NULL;
  if (!all) {
    free(t);
    return cd_http_problem(rq, 500, "internal", "Internal Server Error", "out of memory", NULL,
                           NULL);
  }
  memcpy(all + len, active, (size_t)n + 1);
  size_t sl = 0;
  char *st = cd_persist_metrics(s->persist, cd_store_bytes(s->store), &sl);
  char *more = st ? realloc(all, len + (size_t)n + sl + 1) : NULL;
  if (more) {
    memcpy(more + len + n, st, sl + 1);
    all = more;
    len += sl;
  }
  free(st);
  return cd_http_owned(rq, 200, "text/plain; version=0.0.4; charset=utf-8", all, len + (size_t)n);
}

/* GET / and the files under --static: ETag, Cache-Control, 304. */
static enum MHD_Result static_file(cd_req *rq) {
  char path[300];
  snprintf(path, sizeof path, "/%s", rq->route->tail ? rq->par[0] : "");
  int status = 404;
  char *file = cd_static_resolve(rq->srv->cfg.static_dir, path, &status);
  if (!file)
    return cd_http_problem(rq, status, status == 400 ? "bad-path" : "not-found",
                           status == 400 ? "Bad Request" : "Not Found",
                           status == 400 ? "the path is not allowed" : "no such file", NULL, NULL);
  int fd = open(file, O_RDONLY | O_CLOEXEC);
  struct stat st;
  if (fd < 0 || fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    if (fd >= 0) close(fd);
    free(file);
    return cd_http_problem(rq, 404, "not-found", "Not Found", "no such file", NULL, NULL);
  }
  char etag[64];
  snprintf(etag, sizeof etag, "\"%llx-%llx\"", (unsigned long long)st.st_size,
           (unsigned long long)st.st_mtim.tv_sec * 1000000000ull +
               (unsigned long long)st.st_mtim.tv_nsec);
  const char *type = cd_static_type(file);
  int html = strncmp(type, "text/html", 9) == 0;
  const char *inm =
      MHD_lookup_connection_value(rq->conn, MHD_HEADER_KIND, MHD_HTTP_HEADER_IF_NONE_MATCH);
  struct MHD_Response *r;
  int code = 200;
  if (inm && strstr(inm, etag)) {
    close(fd);
    r = MHD_create_response_from_buffer(0, (void *)"", MHD_RESPMEM_PERSISTENT);
    code = 304;
  } else {
    r = MHD_create_response_from_fd((size_t)st.st_size, fd);
    if (!r) close(fd);
  }
  free(file);
  if (!r) return MHD_NO;
  MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, type);
  MHD_add_response_header(r, MHD_HTTP_HEADER_ETAG, etag);
  /* the page revalidates each time (it names the API it talks to); assets
   * may be kept an hour */
  MHD_add_response_header(r, MHD_HTTP_HEADER_CACHE_CONTROL,
                          html ? "no-cache" : "public, max-age=3600");
  if (html) {
    MHD_add_response_header(
        r, "Content-Security-Policy",
        "default-src 'self'; img-src 'self' data: blob:; style-src 'self' 'unsafe-inline'; "
        "script-src 'self'; connect-src 'self'; object-src 'none'; base-uri 'none'; "
        "frame-ancestors 'none'; form-action 'self'");
    MHD_add_response_header(r, "Referrer-Policy", "no-referrer");
  }
  return cd_http_send(rq, code, r);
}

/* Calls the handler of the matched route. */
enum MHD_Result cd_api_dispatch(cd_req *rq) {
  switch (rq->route->route) {
  case CD_ROUTE_HEALTH: return health(rq);
  case CD_ROUTE_EXAMPLES: return examples(rq);
  case CD_ROUTE_EXAMPLE: return example(rq);
  case CD_ROUTE_VALIDATE: return validate(rq);
  case CD_ROUTE_SIMULATIONS: return simulations(rq);
  case CD_ROUTE_SIMULATION: return simulation(rq);
  case CD_ROUTE_IMAGE: return image(rq);
  case CD_ROUTE_CSV: return csv(rq);
  case CD_ROUTE_OPENAPI: return openapi(rq);
  case CD_ROUTE_METRICS: return metrics(rq);
  case CD_ROUTE_STATIC: return static_file(rq);
  case CD_ROUTE_STUDIES: return cd_api_studies(rq);
  case CD_ROUTE_STUDY: return cd_api_study(rq);
  case CD_ROUTE_STUDY_IMAGE: return cd_api_study_image(rq);
  case CD_ROUTE_STUDY_VARIANT: return cd_api_study_variant(rq);
  case CD_ROUTE_STUDY_CSV: return cd_api_study_csv(rq);
  case CD_ROUTE_MODES: return cd_api_modes(rq);
  case CD_ROUTE_MODE_IMAGE: return cd_api_mode_image(rq);
  case CD_ROUTE_REPORTS: return cd_api_reports(rq);
  case CD_ROUTE_ANIMATION: return cd_api_animation(rq);
  case CD_ROUTE_MODE_VIDEO: return cd_api_mode_video(rq);
  case CD_ROUTE_SCENE: return cd_api_scene(rq);
  case CD_ROUTE_SCHEMA: return cd_api_schema(rq);
  default: return cd_http_problem(rq, 404, "not-found", "Not Found", "no such route", NULL, NULL);
  }
}
