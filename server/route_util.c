/* The response and wait layer every route uses: query arguments, looking
 * an entry up, waiting on it, kept bytes, lazily drawn pictures, JSON and
 * parse problems. */
#include "http_internal.h"

#include <cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Value of a query argument. */
const char *cd_http_arg(cd_req *rq, const char *key) {
  return MHD_lookup_connection_value(rq->conn, MHD_GET_ARGUMENT_KIND, key);
}

/* Is query argument key "1" or "true"? */
int cd_http_flag(cd_req *rq, const char *key) {
  const char *v = cd_http_arg(rq, key);
  return v && (!strcmp(v, "1") || !strcmp(v, "true"));
}

/* The entry {id} (rq->par[0]) of store into rq->sim, unless rq already
 * holds one: from the cache or the durable store; the 404 (never existed),
 * 410 (removed by retention) or 503 queued in *ret and 0 when absent. */
int cd_http_lookup(cd_req *rq, cd_store *store, const char *what, enum MHD_Result *ret) {
  (void)what; /* the store says which kind */
  if (rq->sim) return 1;
  rq->sim = store == rq->srv->studies ? cd_http_find_study(rq, rq->par[0], ret)
                                      : cd_http_find_sim(rq, rq->par[0], ret);
  return rq->sim != NULL;
}

/* Has s ended (done or failed)? */
int cd_http_ended(cd_sim *s) {
  pthread_mutex_lock(&s->mu);
  int ended = s->state == CD_SIM_DONE || s->state == CD_SIM_FAILED;
  pthread_mutex_unlock(&s->mu);
  return ended;
}

/* Ended, or rq suspended on s under its lock (no lost wake-up). */
int cd_http_ended_or_wait(cd_req *rq, cd_sim *s) {
  pthread_mutex_lock(&s->mu);
  int ended = s->state == CD_SIM_DONE || s->state == CD_SIM_FAILED;
  if (!ended) cd_http_wait(rq, s);
  pthread_mutex_unlock(&s->mu);
  return ended;
}

/* Drops the reference a kept-bytes response held. */
static void unref_cb(void *cls) { cd_sim_unref(cls); }

/* Queues bytes owned by owner without copying them; the response holds a
 * reference on owner until MHD is done with it. */
enum MHD_Result cd_http_send_kept(cd_req *rq, int status, cd_sim *owner, const void *buf,
                                  size_t len, const char *type, const char *const *headers) {
  cd_sim_ref(owner);
  struct MHD_Response *r =
      MHD_create_response_from_buffer_with_free_callback_cls(len, (void *)buf, unref_cb, owner);
  if (!r) {
    cd_sim_unref(owner);
    return MHD_NO;
  }
  MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, type);
  for (int i = 0; headers && headers[i] && headers[i + 1]; i += 2)
    MHD_add_response_header(r, headers[i], headers[i + 1]);
  return cd_http_send(rq, status, r);
}

/* What a kept-pieces response frees when MHD is done with it. */
typedef struct {
  cd_sim *owner;
  char *head;
} pieces;

static void pieces_free(void *cls) {
  pieces *p = cls;
  free(p->head);
  cd_sim_unref(p->owner);
  free(p);
}

enum MHD_Result cd_http_send_wrapped(cd_req *rq, int status, cd_sim *owner, char *head,
                                     size_t head_len, const void *buf, size_t len, const char *tail,
                                     const char *type) {
  pieces *p = malloc(sizeof *p);
  if (!p) {
    free(head);
    return cd_http_owned(rq, 500, "application/json", NULL, 0);
  }
  cd_sim_ref(owner);
  p->owner = owner, p->head = head;
  const struct MHD_IoVec iov[3] = {{head, head_len}, {buf, len}, {tail, strlen(tail)}};
  struct MHD_Response *r = MHD_create_response_from_iovec(iov, 3, pieces_free, p);
  if (!r) {
    pieces_free(p);
    return MHD_NO;
  }
  MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, type);
  return cd_http_send(rq, status, r);
}

/* Queues 200 with a document in static storage (the embedded OpenAPI
 * document and schemas), revalidated on each use. */
enum MHD_Result cd_http_static_doc(cd_req *rq, const char *doc, size_t len, const char *type) {
  struct MHD_Response *r =
      MHD_create_response_from_buffer(len, (void *)doc, MHD_RESPMEM_PERSISTENT);
  if (!r) return MHD_NO;
  MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, type);
  MHD_add_response_header(r, MHD_HTTP_HEADER_CACHE_CONTROL, "no-cache");
  return cd_http_send(rq, 200, r);
}

/* Prints a cJSON tree compactly and queues it. */
enum MHD_Result cd_http_json(cd_req *rq, int status, void *cjson) {
  cJSON *o = cjson;
  char *s = o ? cJSON_PrintUnformatted(o) : NULL;
  cJSON_Delete(o);
  return cd_http_owned(rq, status, "application/json", s, s ? strlen(s) : 0);
}

/* 400 with line and column, or 422 with every {path, rule}. */
enum MHD_Result cd_http_parse_problem(cd_req *rq, int code, const cd_errors *errs,
                                      const char *what) {
  char d[200], extra[96];
  if (code == 400) {
    snprintf(d, sizeof d, "malformed JSON at line %d, column %d", errs->line, errs->column);
    snprintf(extra, sizeof extra, "{\"line\":%d,\"column\":%d}", errs->line, errs->column);
    return cd_http_problem(rq, 400, "malformed-json", "Malformed JSON", d, errs, extra);
  }
  if (code == 422) {
    /* a rule about a limit names this server's limit */
    char lim[64] = "";
    int about_steps = 0, about_links = 0;
    for (int i = 0; i < errs->n; i++) {
      about_steps |= strstr(errs->e[i].rule, "more than the limit") != NULL;
      about_links |= strstr(errs->e[i].rule, "links besides the base") != NULL;
    }
    if (about_steps && rq->srv->cfg.max_steps > 0)
      snprintf(lim, sizeof lim, " (this server's limit: --max-steps %.0f)", rq->srv->cfg.max_steps);
    else if (about_links && rq->srv->cfg.max_links > 0)
      snprintf(lim, sizeof lim, " (this server's limit: --max-links %d)", rq->srv->cfg.max_links);
    snprintf(d, sizeof d, "the %s breaks %d rule%s%s", what, errs->n, errs->n == 1 ? "" : "s", lim);
    int study = !strcmp(what, "study");
    return cd_http_problem(rq, 422, study ? "invalid-study" : "invalid-spec",
                           study ? "Invalid Study" : "Invalid Spec", d, errs, NULL);
  }
  snprintf(d, sizeof d, "the %s could not be read", what);
  return cd_http_problem(rq, 500, "internal", "Internal Server Error", d, NULL, NULL);
}

/* Serves the PNG kept in slot g of s (tag and k name it in the ETag),
 * drawing it first on a worker: queue(rq, s, k) submits the job that fills
 * g and wakes the waiters. Concurrent requests for one picture draw it once. */
enum MHD_Result cd_http_lazy_png(cd_req *rq, cd_sim *s, cd_png *g, const char *tag, int k,
                                 const char *what, int (*queue)(cd_req *, cd_sim *, int)) {
  char etag[64], detail[96];
  snprintf(etag, sizeof etag, "\"%.16s-%s%d\"", s->id, tag, k);
  for (;;) {
    pthread_mutex_lock(&s->mu);
    if (g->buf) {
      pthread_mutex_unlock(&s->mu);
      return cd_http_send_kept(rq, 200, s, g->buf, g->len, "image/png",
                               (const char *const[]){MHD_HTTP_HEADER_CACHE_CONTROL,
                                                     "private, max-age=3600", MHD_HTTP_HEADER_ETAG,
                                                     etag, NULL});
    }
    if (g->failed) {
      pthread_mutex_unlock(&s->mu);
      snprintf(detail, sizeof detail, "the renderer could not draw this %s", what);
      return cd_http_problem(rq, 500, "render-failed", "Render Failed", detail, NULL, NULL);
    }
    if (g->pending) {
      cd_http_wait(rq, s);
      pthread_mutex_unlock(&s->mu);
      return MHD_YES;
    }
    g->pending = 1;
    pthread_mutex_unlock(&s->mu);
    if (queue(rq, s, k) != 0) {
      pthread_mutex_lock(&s->mu);
      g->pending = 0;
      pthread_mutex_unlock(&s->mu);
      cd_sim_notify(s);
      return cd_http_problem(rq, 503, "busy", "Service Unavailable",
                             "the job queue is full; retry later", NULL, NULL);
    }
  }
}
