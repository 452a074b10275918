/* Internal to the server layer (the files of server/ only; cdserver.h is its public
 * header): the server and per-request state, the libmicrohttpd glue of
 * http.c, and the one response and wait layer every route handler uses
 * (route_util.c): looking an entry up, waiting on it, kept bytes, lazily
 * drawn pictures, JSON and problems. */
#ifndef CD_HTTP_INTERNAL_H
#define CD_HTTP_INTERNAL_H

#include <microhttpd.h>

#include "cdserver.h"
#include "store_db.h"

struct cd_server {
  cd_server_config cfg;
  struct MHD_Daemon *daemon;
  cd_pool *pool;
  cd_store *store;
  cd_store *studies; /* study runs (studies.c) */
  cd_metrics *metrics;
  struct cd_guard *guard; /* connection limits and deadlines (guard.c) */
  cd_persist *persist;    /* the durable store, NULL = memory only */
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
  int body_in;            /* the whole body is in (the guard was told) */
  int close;              /* answer with Connection: close (bad framing) */
  int answered;           /* a response is queued */
  int status;             /* its status code, for the metrics */
  double t0;              /* s, monotonic, first call */
  double deadline;        /* s, monotonic: the job's wall limit (0 = none) */
  struct watch *watch[2]; /* wake-ups at the deadline (guard.c) */
  cd_sim *sim;            /* referenced while the request lives */
  cd_sim *waited;         /* the entry it is suspended on (referenced), until it runs again */
  char location[96];      /* Location header of the answer, if set */
} cd_req;

/* The connection guard (guard.c): limits and deadlines of connections. */
typedef struct cd_guard cd_guard;
typedef struct {
  int max_conns, per_client, max_idle; /* 0 = no limit */
  double header_s, body_s;             /* deadlines, 0 = none */
} cd_guard_limits;
cd_guard *cd_guard_new(const cd_guard_limits *lim, cd_metrics *m);
/* Stops the sweeper (before the daemon stops). */
void cd_guard_stop(cd_guard *g);
void cd_guard_free(cd_guard *g);
/* MHD_OPTION_NOTIFY_CONNECTION callback (cls: the server). */
void cd_guard_notify(void *cls, struct MHD_Connection *c, void **socket_context,
                     enum MHD_ConnectionNotificationCode toe);
/* The request life cycle: header received, body received, answer sent. */
void cd_guard_headers_in(cd_server *srv, struct MHD_Connection *c);
void cd_guard_body_in(cd_server *srv, struct MHD_Connection *c);
void cd_guard_request_done(cd_server *srv, struct MHD_Connection *c);
/* Was this connection refused or cut off by the guard? */
int cd_guard_doomed(cd_server *srv, struct MHD_Connection *c);
/* The key the per-client limit counts by: an IPv4 address (also mapped into
 * IPv6) whole, an IPv6 address by its /64 prefix. */
void cd_guard_client_key(const struct sockaddr *sa, unsigned char key[17]);
/* Wakes the waiters of s at the monotonic time at (s is referenced until
 * then, or until cd_guard_unwatch). */
struct watch *cd_guard_watch(cd_guard *g, cd_sim *s, double at);
void cd_guard_unwatch(cd_guard *g, struct watch *w);
/* Sets rq's deadline to now + seconds (none if seconds <= 0) and wakes
 * rq->sim's waiters then; is rq past it? */
void cd_http_deadline(cd_req *rq, double seconds);
/* Wakes rq when its deadline comes while it waits on rq->sim (set now). */
void cd_http_watch(cd_req *rq);
int cd_http_past_deadline(cd_req *rq);
/* The 422 of a job over its wall time; what names the limit's flag. */
enum MHD_Result cd_http_over_wall(cd_req *rq, const char *flag, double limit, const char *what);

/* Strict framing (framing.c): 0, or 400/501 with the broken rule in why. */
int cd_framing_check(struct MHD_Connection *c, const char *version, char *why, size_t n);

/* Result sizes before a run (limits.c): bytes of the series alone, and of
 * series, JSON and CSV together, estimated from the spec. */
/* Is the result of s over --max-result-bytes? Then the 422 is queued in
 * *ret (what names the document, "the result"). */
int cd_result_refused(cd_req *rq, const cd_spec *s, enum MHD_Result *ret);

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
enum MHD_Result cd_api_study_csv(cd_req *rq);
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
/* Has s ended (done or failed)? */
int cd_http_ended(cd_sim *s);
/* Serves the PNG in slot g of s, drawn first by queue(rq, s, k) on a
 * worker; ETag "<id>-<tag><k>", 500 "could not draw this <what>", 503. */
enum MHD_Result cd_http_lazy_png(cd_req *rq, cd_sim *s, cd_png *g, const char *tag, int k,
                                 const char *what, int (*queue)(cd_req *, cd_sim *, int));
/* Queues bytes that owner keeps (a reference is held until sent); extra
 * headers as name, value, name, value, ..., NULL (headers may be NULL). */
enum MHD_Result cd_http_send_kept(cd_req *rq, int status, cd_sim *owner, const void *buf,
                                  size_t len, const char *type, const char *const *headers);
/* Queues head (malloc'd, freed after), then len bytes at buf that owner
 * keeps (a reference is held until sent), then tail (static): one body,
 * nothing copied (a study's comparison is tens of MB). */
enum MHD_Result cd_http_send_wrapped(cd_req *rq, int status, cd_sim *owner, char *head,
                                     size_t head_len, const void *buf, size_t len, const char *tail,
                                     const char *type);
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
cd_sim *cd_study_start(cd_req *rq, cd_study *st, const char *text, size_t len,
                       enum MHD_Result *ret);
/* The study of a run and its items (variants, then twins; malloc'd). */
cd_study_item *cd_study_items(cd_sim *s, const cd_study **st);

/* The durable store (store_persist.c). */
/* Opens the store the flags name; NULL with err[0] == 0 when none is. */
cd_persist *cd_persist_open(const cd_server_config *c, char *err, size_t errlen);
/* Takes the unfinished jobs up again, starts the janitor. 0 ok. */
int cd_persist_attach(cd_persist *p, cd_pool *pool, cd_store *cache, cd_store *studies,
                      cd_metrics *metrics, char *err, size_t errlen);
void cd_persist_quiesce(cd_persist *p); /* stops the janitor */
void cd_persist_close(cd_persist *p);
const char *cd_persist_backend(const cd_persist *p); /* "sqlite", "memory" */
/* Forgets a committed job refused afterwards (queue full). */
void cd_persist_drop(cd_persist *p, cd_sim *s);
/* A finished simulation of the same spec and engine build, or NULL. */
cd_sim *cd_persist_same(cd_persist *p, cd_store *cache, const cd_spec *spec);
/* A kept blob of an entry (malloc'd, NUL terminated), or NULL. */
char *cd_persist_blob(cd_persist *p, const char *id, const char *name, size_t *len);
/* Keeps a blob of an entry that is a durable job. */
void cd_persist_put_blob(cd_persist *p, cd_sim *s, const char *name, const void *buf, size_t len);
/* Bytes kept and jobs queued or running in the store; 0 ok. */
int cd_persist_stats(cd_persist *p, long long *bytes, long *unfinished);
/* The health document's store part (a cJSON object) and the metrics text. */
int cd_persist_health(cd_persist *p, void *cjson_obj); /* 0, or -1: unreachable */
char *cd_persist_metrics(cd_persist *p, size_t cache_bytes, size_t *len);
/* The simulation {id} (a new reference), from the cache or the store, or
 * NULL with the 404 / 410 Gone / 503 queued in *ret. */
cd_sim *cd_http_find_sim(cd_req *rq, const char *id, enum MHD_Result *ret);
cd_sim *cd_http_find_study(cd_req *rq, const char *id, enum MHD_Result *ret);
/* Did s leave the store while rq waited on it (cd_sim.gone)? Then 1 with
 * its 410 queued in *ret. */
int cd_http_answer_gone(cd_req *rq, cd_sim *s, enum MHD_Result *ret);
/* Publishes the end of the durable job s with its blobs, fenced on its
 * attempt. */
void cd_persist_end(cd_persist *p, cd_sim *s, int done, const char *error, const cd_db_blob *b,
                    int nblob);
/* A study entry for a stored job (ended ones with their comparison and
 * charts, the runs made again when a route needs them); NULL with the
 * reason in why. */
cd_sim *cd_study_from_store(cd_persist *p, const cd_db_job *j, cd_pool *pool, cd_metrics *metrics,
                            const cd_server_config *cfg, char *why, size_t whylen);
/* Fills a study entry with what the store keeps of its ended job. */
void cd_study_fill(cd_persist *p, cd_sim *s, const cd_db_job *j);
/* Starts the runs of a study entry taken up from the store. 0 ok. */
int cd_study_resume(cd_sim *s);
/* Commits the job s (kind CD_DB_SIM or CD_DB_STUDY, with the text as
 * posted) before its answer; 0 ok, else the 507 or 503 queued in *ret. */
int cd_http_commit(cd_req *rq, cd_sim *s, int kind, const char *text, size_t len,
                   enum MHD_Result *ret);

/* A study spread over a fleet (a shared queue: study_fleet.c): each of its
 * runs is a job of the queue, its comparison a last job once all ended. */
/* Does the store spread studies (PostgreSQL)? */
int cd_persist_spreads(const cd_persist *p);
/* Commits study s and its n runs, with the study's blobs, before its 202;
 * as cd_http_commit. */
int cd_http_commit_spread(cd_req *rq, cd_sim *s, const char *text, size_t len,
                          const cd_db_job *runs, int n, const cd_db_blob *blobs, int nblob,
                          enum MHD_Result *ret);
/* Publishes the end of attempt of job id (fenced, tried again for a minute
 * while the database is away); CD_DB_*. */
int cd_persist_end_job(cd_persist *p, const char *id, int attempt, int state, const char *error,
                       const cd_db_blob *b, int nblob);
cd_db *cd_persist_db(cd_persist *p);
cd_metrics *cd_persist_metrics_of(cd_persist *p);
const cd_server_config *cd_persist_config(cd_persist *p);
void cd_persist_ran(cd_persist *p, int run); /* a job ended here (run: a run, counted) */
long cd_persist_runs(cd_persist *p);         /* runs of spread studies run here */
/* Queues the claimed job j (a run, or a spread study's comparison) on the
 * pool (its spec moves to the job: j->spec becomes NULL); 0 ok. */
int cd_fleet_submit(cd_persist *p, cd_pool *pool, cd_db_job *j);
/* A spread study's entry brought up to date: ended and failed runs, and
 * whether any started. */
void cd_study_progress(cd_sim *s, int ended, int failed, int started);
/* Is the result of a run's spec over max_result bytes (0 = no limit)?
 * Then 1 with the message; *series is its series' bytes, -1 when the spec
 * does not parse. */
int cd_study_over_result(const char *json, double max_result, double *series, char *msg,
                         size_t msize);
/* Estimated bytes a study spread over a fleet keeps in the store: its
 * runs' spec texts and its rigid twins' points (their summaries aside). */
double cd_fleet_study_bytes(const cd_study *st);
/* The message of a study's run not run because the study went over
 * --max-study-wall (limit s), into msg. */
void cd_study_wall_message(char *msg, size_t msize, double limit);
/* The --max-study-wall of a spread study (as the instance it was posted to
 * recorded it in its "limits" blob; 0 = none, also when there is none). */
double cd_study_limit_wall(cd_db *db, const char *study);
/* The cd_status of its name (cd_status_name's inverse; CD_ECANCEL if none). */
cd_status cd_status_of(const char *name);
/* Runs a study keeps series of for its overlay charts. */
enum { CD_STUDY_OVERLAY = 8 };

#endif
