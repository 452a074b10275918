/* Internal to the server layer (the files of server/ only; cdserver.h is its public
 * header): the server and per-request state, the libmicrohttpd glue of
 * http.c, and the one response and wait layer every route handler uses
 * (route_util.c): looking an entry up, waiting on it, kept bytes, lazily
 * drawn pictures, JSON and problems. */
#ifndef CD_HTTP_INTERNAL_H
#define CD_HTTP_INTERNAL_H

#include <microhttpd.h>

#include "cdserver.h"

struct cd_server {
  cd_server_config cfg;
  struct MHD_Daemon *daemon;
  cd_pool *pool;
  cd_store *store;
  cd_store *studies; /* study runs (studies.c) */
  cd_metrics *metrics;
  int port;
  atomic_int active;    /* requests between first call and completion */
  atomic_int suspended; /* of those, waiting on a simulation */
};

/* One request, from its first handler call to the completion callback. */
typedef struct cd_req {
  cd_waiter w; /* first: the waiter is the request */
  cd_server *srv;
  struct MHD_Connection *conn;
  const cd_route *route;
  char par[2][128];
  unsigned method; /* CD_M_* */
  char *body;      /* NUL terminated */
  size_t len, cap;
  int too_large;
  int answered;      /* a response is queued */
  int status;        /* its status code, for the metrics */
  double t0;         /* s, monotonic, first call */
  cd_sim *sim;       /* referenced while the request lives */
  char location[96]; /* Location header of the answer, if set */
} cd_req;

/* Queues a response with the common headers; takes r. */
enum MHD_Result cd_http_send(cd_req *rq, int status, struct MHD_Response *r);
/* Queues malloc'd text (freed by MHD). */
enum MHD_Result cd_http_owned(cd_req *rq, int status, const char *type, char *text, size_t len);
/* Queues a problem document. */
enum MHD_Result cd_http_problem(cd_req *rq, int status, const char *slug, const char *title,
                                const char *detail, const cd_errors *errs, const char *extra);
/* Suspends rq until s changes (caller holds s->mu). */
void cd_http_wait(cd_req *rq, cd_sim *s);

/* The route handlers (api.c), called once the whole body is in. */
enum MHD_Result cd_api_dispatch(cd_req *rq);

/* The studies, modes and reports routes (studies.c, modes.c, reports.c). */
enum MHD_Result cd_api_studies(cd_req *rq);
enum MHD_Result cd_api_study(cd_req *rq);
enum MHD_Result cd_api_study_image(cd_req *rq);
enum MHD_Result cd_api_study_variant(cd_req *rq);
enum MHD_Result cd_api_modes(cd_req *rq);
enum MHD_Result cd_api_mode_image(cd_req *rq);
enum MHD_Result cd_api_reports(cd_req *rq);
enum MHD_Result cd_api_animation(cd_req *rq);  /* media.c */
enum MHD_Result cd_api_mode_video(cd_req *rq); /* media.c */
enum MHD_Result cd_api_scene(cd_req *rq);      /* media.c */
/* Adds "videos" (url, state, frames done, frames of each) to the status
 * document (a cJSON object) of s. */
void cd_media_status(cd_sim *s, void *cjson);
/* The modes of rq->sim (modes.c): 1 computed, with their count; else 0
 * with rq suspended or an answer (503, 422) queued in *ret. */
int cd_api_modes_wait(cd_req *rq, int *nfree, enum MHD_Result *ret);
/* Mode number text ("1" = the lowest) as a 0-based index below nfree, or -1. */
int cd_api_mode_number(const char *text, int nfree);
/* Frequency and shapes of mode k of s once computed (after
 * cd_api_modes_wait said 1). 0 ok. */
int cd_api_modes_kept(cd_sim *s, int *nfree, double *freq, int k, const double **shapes,
                      const int **coord);
enum MHD_Result cd_api_schema(cd_req *rq);

/* The response and wait layer every route uses (route_util.c). */
/* Value of query argument key, or NULL. */
const char *cd_http_arg(cd_req *rq, const char *key);
/* Is query argument key "1" or "true"? */
int cd_http_flag(cd_req *rq, const char *key);
/* The entry {id} (rq->par[0]) of store into rq->sim unless rq holds one
 * already; 0 with the 404 ("no <what> with this id") queued in *ret. */
int cd_http_lookup(cd_req *rq, cd_store *store, const char *what, enum MHD_Result *ret);
/* Has s ended (done or failed)? If not, suspends rq on it (returns 0). */
int cd_http_ended_or_wait(cd_req *rq, cd_sim *s);
/* Serves the PNG in slot g of s, drawn first by queue(rq, s, k) on a
 * worker; ETag "<id>-<tag><k>", 500 "could not draw this <what>", 503. */
enum MHD_Result cd_http_lazy_png(cd_req *rq, cd_sim *s, cd_png *g, const char *tag, int k,
                                 const char *what, int (*queue)(cd_req *, cd_sim *, int));
/* Queues bytes that owner keeps (a reference is held until sent); extra
 * headers as name, value, name, value, ..., NULL (headers may be NULL). */
enum MHD_Result cd_http_send_kept(cd_req *rq, int status, cd_sim *owner, const void *buf,
                                  size_t len, const char *type, const char *const *headers);
/* Queues 200 with doc (static storage, not copied) of content type type. */
enum MHD_Result cd_http_static_doc(cd_req *rq, const char *doc, size_t len, const char *type);
/* Queues a cJSON tree (freed). */
enum MHD_Result cd_http_json(cd_req *rq, int status, void *cjson);
/* Queues the 400 (malformed JSON, line and column) or 422 (every broken
 * rule) of a failed parse; what names the document ("spec", "study"). */
enum MHD_Result cd_http_parse_problem(cd_req *rq, int code, const cd_errors *errs,
                                      const char *what);
/* Queues the parse of a study text (copied) on the pool: the parse entry
 * (kind CD_ENTRY_STUDY_PARSE, one reference, for rq->sim), or NULL with the answer queued in *ret.
 */
cd_sim *cd_study_submit(cd_req *rq, const char *json, size_t len, enum MHD_Result *ret);
/* When the parse entry rq->sim has ended: starts the study run, which
 * replaces it as rq->sim; NULL with rq suspended (*ret MHD_YES) or the
 * 400/422 (also over --max-variants)/503 queued in *ret. */
cd_sim *cd_study_after_parse(cd_req *rq, enum MHD_Result *ret);
/* Starts a study run: an entry (kind CD_ENTRY_STUDY) in the studies store and its first jobs on
 * the pool; takes st. NULL with the answer queued in *ret (503, 500). */
cd_sim *cd_study_start(cd_req *rq, cd_study *st, enum MHD_Result *ret);
/* The study of a run and its items (variants, then twins; malloc'd). */
cd_study_item *cd_study_items(cd_sim *s, const cd_study **st);

#endif
