/* cranedyn server layer: the HTTP service (libmicrohttpd), its worker pool,
 * the result store and the pieces they share. The only layer with sockets
 * and threads of its own; it uses the engine and the renderer as libraries.
 *
 * Ownership: a cd_sim (one simulation and everything derived from it) is
 * reference counted. The store holds one reference while it lists the
 * entry, every queued job one, every request and every response body that
 * points into the entry one. The last cd_sim_unref frees it.
 */
#ifndef CDSERVER_H
#define CDSERVER_H

#include <pthread.h>
#include <stdatomic.h>
#include <stddef.h>

#include "cdrender.h"
#include "cranedyn.h"

/* ---------------------------------------------------------------- config */
typedef struct {
  const char *bind;        /* IPv4 address, default "127.0.0.1" */
  int port;                /* 0 = ephemeral */
  int workers;             /* simulation/render threads */
  int queue;               /* pending jobs beyond the running ones */
  size_t max_body;         /* bytes of a request body */
  double max_steps;        /* integration steps per run, 0 = no limit */
  int max_links;           /* chain links of a spec (the run's matrices grow as links^2) */
  double max_wall;         /* s of wall time per run, 0 = no limit */
  int store;               /* results kept (least recently used out) */
  const char *static_dir;  /* page and assets; NULL = none */
  const char *cors;        /* allowed origin, NULL = CORS off */
  const char *token;       /* bearer token, NULL = no auth */
  int http_threads;        /* MHD polling threads */
  int conn_timeout;        /* s of inactivity before a connection is closed */
  int body_deadline;       /* s a client may take to send one request body */
  int max_variants;        /* variants of one study (POST /studies) */
  int max_conns;           /* open connections in all; beyond: refused (503) */
  int max_per_client;      /* of one IPv4 address or IPv6 /64; 0 = no limit */
  int max_idle;            /* idle keep-alive connections; the oldest closed first */
  int header_timeout;      /* s to receive a request's whole header */
  double max_result_bytes; /* estimated bytes of one result (series, JSON, CSV) */
  double max_study_bytes;  /* series bytes of all the runs of one study */
  double max_study_wall;   /* s of wall time of one whole study, 0 = no limit */
  const char *data_dir;    /* durable store DIR/cranedyn.db; NULL = memory only */
  size_t cache_bytes;      /* bytes of results kept in memory (0 = no bound) */
  int max_attempts;        /* starts of one job before it fails for good */
  double keep_days;        /* finished jobs older than this removed (0 = kept) */
  size_t keep_bytes;       /* oldest finished removed beyond this (0 = no bound) */
  double keep_grace;       /* s: a job ended less long ago is never removed by retention */
  const char *database;    /* PostgreSQL URL of a shared store (a fleet), or NULL */
  double lease_s;          /* a fleet's lease on a running job, s */
} cd_server_config;

void cd_server_config_defaults(cd_server_config *c);

/* ------------------------------------------------------------ simulation */
typedef enum { CD_SIM_QUEUED, CD_SIM_RUNNING, CD_SIM_DONE, CD_SIM_FAILED } cd_sim_state;

/* What an entry is; set when it is made, before anyone else sees it. */
typedef enum {
  CD_ENTRY_SIM,         /* a simulation (its ext: the modes, once asked for) */
  CD_ENTRY_STUDY_PARSE, /* a study being parsed (studies.c) */
  CD_ENTRY_STUDY,       /* a study run (studies.c) */
  CD_ENTRY_REPORT       /* a report being made (reports.c) */
} cd_entry_kind;

enum { CD_SIM_MAX_IMAGES = 16, CD_ID_HEX = 32 };

/* A request waiting (suspended) on a change of a cd_sim. */
typedef struct cd_waiter {
  struct cd_waiter *next;
  void (*wake)(struct cd_waiter *w); /* called without the sim's lock */
} cd_waiter;

typedef struct cd_png {
  unsigned char *buf; /* malloc'd PNG bytes, NULL until rendered */
  size_t len;
  int pending; /* a render job is queued or running */
  int failed;  /* the renderer gave an error */
  /* buf as a quoted base64 JSON string, made by the worker that drew it
   * for the answer that inlines it (?images=inline), which takes it */
  char *b64;
  size_t b64_len;
} cd_png;

typedef struct cd_sim {
  char id[CD_ID_HEX + 1];
  atomic_int refs;
  pthread_mutex_t mu;      /* guards the fields marked (mu) */
  cd_sim_state state;      /* (mu) */
  _Atomic double progress; /* fraction of the run done, 0..1 */
  cd_spec spec;
  cd_model *model;  /* compiled, immutable */
  cd_result res;    /* filled by the worker before state DONE/FAILED */
  cd_status status; /* of cd_simulate */
  char *json;       /* engine's result JSON (with series) */
  size_t json_len;
  char *csv; /* (mu) made from json when first asked for (cd_sim_csv) */
  size_t csv_len;
  int render_all;                    /* render every image at the end of the run */
  cd_png png[CD_SIM_MAX_IMAGES];     /* (mu), indexed like cd_render_names */
  cd_waiter *waiters;                /* (mu) */
  double engine_s, json_s, render_s; /* timings */
  _Atomic double deadline;           /* monotonic s: end of the job's --max-wall (0 = none) */
  struct cd_sim *lru_prev, *lru_next, *hnext; /* owned by the store */
  cd_entry_kind kind;                         /* immutable once the entry is shared */
  /* What the studies, modes and reports routes hang on an entry (a study
   * run, a sim's modes, a report being made); freed with the entry by
   * ext_free. (mu) */
  void *ext;
  void (*ext_free)(void *ext);
  /* The videos drawn of a run (media.c), freed with the entry. (mu) */
  void *media;
  void (*media_free)(void *media);
  /* The durable store's side (store_persist.c). */
  int persist;            /* the entry is a job of the durable store */
  int attempt;            /* its lease: the attempt this process runs */
  int start_unsaved;      /* the store could not record its start (a full disk) */
  int samples;            /* samples of the run, also when res is not loaded */
  int remote;             /* (mu) a job of a shared queue not run here (yet) */
  int claimed;            /* this process claimed it (the claim was its start) */
  int ending;             /* (mu) its run ended here, the end not yet committed */
  int res_missing;        /* (res_mu) loaded from the store without its series */
  pthread_mutex_t res_mu; /* guards reloading res */
  /* (mu) the job left the store (retention, a removal by hand) before this
   * process saw it end: the requests waiting on it answer 410 */
  int gone;
  double gone_at; /* Unix s */
  char gone_why[160];
} cd_sim;

/* New entry (kind CD_ENTRY_SIM) with a random id, state QUEUED, one
 * reference; takes over spec and model. NULL when out of memory or no
 * random bytes. */
cd_sim *cd_sim_new(cd_spec *spec, cd_model *model);
/* "queued", "running", "done" or "failed" (the status field of the API). */
const char *cd_sim_state_name(cd_sim_state st);
void cd_sim_ref(cd_sim *s);
void cd_sim_unref(cd_sim *s);
/* Adds w to the waiters (caller holds s->mu). */
void cd_sim_wait_locked(cd_sim *s, cd_waiter *w);
/* Removes w if it is still waiting (caller holds s->mu). */
void cd_sim_unwait_locked(cd_sim *s, cd_waiter *w);
/* Wakes every waiter (takes s->mu). */
void cd_sim_notify(cd_sim *s);
/* Makes sure s->res holds the run's series: an entry loaded from the
 * durable store has only its JSON and pictures, and is run again
 * (deterministic: the same series) the first time a picture or report
 * needs it. 0 ok. */
int cd_sim_need_result(cd_sim *s, double max_wall);
/* The CSV of an ended run: made from its JSON when first asked for, then
 * kept with the entry. NULL without a result or out of memory. */
const char *cd_sim_csv(cd_sim *s, size_t *len);
/* Bytes an entry holds in memory (results, pictures, series). */
size_t cd_sim_bytes(cd_sim *s);
/* Random 128-bit id as 32 lower-case hex digits; 0 ok. */
int cd_random_id(char out[CD_ID_HEX + 1]);

typedef struct cd_metrics cd_metrics;

/* Estimated bytes of a spec's result: its series, and series + JSON + CSV
 * (limits.c). */
double cd_result_series_bytes(const cd_spec *s);
double cd_result_estimate(const cd_spec *s);
/* Estimated bytes of its times and tracked points' series alone (what a
 * spread study keeps of a rigid twin: study_fleet.c). */
double cd_result_points_bytes(const cd_spec *s);

/* ----------------------------------------------------------------- store */
typedef struct cd_store cd_store;

/* At most capacity entries and max_bytes bytes (cd_sim_bytes; 0 = no
 * bound) of finished ones; queued and running entries are never evicted. */
cd_store *cd_store_new(int capacity, size_t max_bytes);
void cd_store_free(cd_store *st);
/* Lists s (takes a reference); evicts finished entries beyond capacity. */
void cd_store_put(cd_store *st, cd_sim *s);
/* Entry with this id, with a new reference for the caller, or NULL. */
cd_sim *cd_store_get(cd_store *st, const char *id);
/* Unlists s if present (drops the store's reference). */
void cd_store_remove(cd_store *st, cd_sim *s);
int cd_store_count(cd_store *st);
/* The entries for which want(s) is true (want is called under the store's
 * lock), each with a new reference, in a malloc'd array; their number. */
int cd_store_select(cd_store *st, int (*want)(cd_sim *s), cd_sim ***out);
/* Bytes the finished entries hold (as of the last put or trim). */
size_t cd_store_bytes(cd_store *st);
/* Evicts finished entries beyond the bounds (entries grow as they end). */
void cd_store_trim(cd_store *st);

/* ------------------------------------------------------------------ pool */
typedef struct cd_pool cd_pool;

typedef enum { CD_JOB_SIMULATE, CD_JOB_RENDER } cd_job_kind;

typedef struct cd_persist cd_persist;

typedef struct {
  double max_wall; /* s per run, 0 = none */
  int render_width, render_height;
  cd_persist *persist; /* the durable store, NULL = memory only */
} cd_pool_opts;

cd_pool *cd_pool_new(int workers, int queue, const cd_pool_opts *o, cd_metrics *metrics);
/* Queues a job on s (takes a reference). 0 ok, -1 queue full or closed. */
int cd_pool_submit(cd_pool *p, cd_job_kind kind, cd_sim *s, int image);
int cd_pool_queued(cd_pool *p);  /* jobs waiting */
int cd_pool_running(cd_pool *p); /* jobs being run */
int cd_pool_workers(cd_pool *p);
int cd_pool_capacity(cd_pool *p);
/* Is the pool draining (the server stopping)? */
int cd_pool_closing(cd_pool *p);
/* Refuses new jobs, runs every queued one, joins the workers. */
void cd_pool_drain(cd_pool *p);
/* Simulation jobs accepted so far, and those that ran to an end. */
long cd_pool_accepted(cd_pool *p, long *finished);
void cd_pool_free(cd_pool *p);
/* A job that is a function: fn(arg, the worker's renderer (may still be
 * NULL; create it on first use), the worker's picture size). fn owns arg. */
typedef void (*cd_job_fn)(void *arg, cd_renderer **r, const int size[2]);
/* Queues fn(arg). 0 ok, -1 queue full or closed (arg stays the caller's). */
int cd_pool_call(cd_pool *p, cd_job_fn fn, void *arg);
/* Runs one simulation job in the calling thread (the worker's body) and
 * returns the state its end is to publish (done or failed); the entry
 * still shows it running. ready(ctx, s), if not NULL, once the run has its
 * result and before its JSON is written, when the run succeeded and all
 * pictures are asked for (the pool queues them there). */
cd_sim_state cd_job_run(cd_sim *s, double max_wall, void (*ready)(void *ctx, cd_sim *s), void *ctx);
/* Publishes that end (the state, progress 1 when done) and wakes the
 * waiters; with owe_pictures the pictures of a render_all run not drawn
 * yet (nor failed) are marked owed first (the caller draws them). */
void cd_job_publish(cd_sim *s, cd_sim_state st, int owe_pictures);
/* Renders image k of s into s->png[k] (the worker's body). */
void cd_job_render(cd_sim *s, cd_renderer **renderer, int k, const int size[2]);

/* -------------------------------------------------- durable store (glue) */
/* What the workers tell the durable store (store_persist.c); each does
 * nothing for an entry that is not a durable job. */
void cd_persist_started(cd_persist *p, cd_sim *s);
/* The end of the run of s (state end, of cd_job_run): published at once
 * when s is not a durable job; else written to the store first, and
 * published once committed (a write that fails for good on a single
 * process's store, or while the server stops, publishes it anyway). On a
 * shared queue a fenced write (a newer attempt won) drops this run's
 * result and the entry follows the store's, and a write the database does
 * not take is tried again by the janitor until it lands or is fenced, the
 * entry showing the run as running meanwhile. 1 when this run's end was
 * published (its owed pictures are the caller's to draw), 0 if not. */
int cd_persist_ended(cd_persist *p, cd_sim *s, cd_sim_state end);
/* Whether p is a store that a fleet shares (PostgreSQL): there a fenced
 * end drops the run's own result, so nothing may read it before its end is
 * published. 0 for NULL (memory only). */
int cd_persist_shared(const cd_persist *p);
void cd_persist_png(cd_persist *p, cd_sim *s, int k);
/* Queues the simulation job s: on the pool, or for a shared queue in the
 * database (any instance's worker claims it). 0 ok, -1 queue full. */
int cd_persist_submit(cd_persist *p, cd_pool *pool, cd_sim *s);

/* --------------------------------------------------------------- metrics */
enum {
  CD_ROUTE_HEALTH,
  CD_ROUTE_EXAMPLES,
  CD_ROUTE_EXAMPLE,
  CD_ROUTE_VALIDATE,
  CD_ROUTE_SIMULATIONS,
  CD_ROUTE_SIMULATION,
  CD_ROUTE_IMAGE,
  CD_ROUTE_CSV,
  CD_ROUTE_OPENAPI,
  CD_ROUTE_METRICS,
  CD_ROUTE_STATIC,
  CD_ROUTE_STUDIES,
  CD_ROUTE_STUDY,
  CD_ROUTE_STUDY_IMAGE,
  CD_ROUTE_STUDY_VARIANT,
  CD_ROUTE_STUDY_CSV,
  CD_ROUTE_MODES,
  CD_ROUTE_MODE_IMAGE,
  CD_ROUTE_REPORTS,
  CD_ROUTE_ANIMATION,
  CD_ROUTE_MODE_VIDEO,
  CD_ROUTE_SCENE,
  CD_ROUTE_SCHEMA,
  CD_ROUTE_NONE,
  CD_NROUTE
};

/* Kinds of function jobs, for the metrics. */
enum {
  CD_WORK_STUDY_RUN,
  CD_WORK_CHART,
  CD_WORK_VARIANT_JSON,
  CD_WORK_MODES,
  CD_WORK_MODE_PICTURE,
  CD_WORK_REPORT,
  CD_WORK_VIDEO,
  CD_NWORK
};

/* What the connection guard (guard.c) refused or cut off, for the metrics. */
enum {
  CD_GUARD_PER_CLIENT,
  CD_GUARD_GLOBAL,
  CD_GUARD_IDLE_EVICTED,
  CD_GUARD_HEADER_DEADLINE,
  CD_GUARD_KEEPALIVE,
  CD_GUARD_BODY_DEADLINE,
  CD_GUARD_FRAMING,
  CD_NGUARD
};

cd_metrics *cd_metrics_new(void);
void cd_metrics_free(cd_metrics *m);
void cd_metrics_request(cd_metrics *m, int route, int status);
/* ok: 1 for a finished run, 0 for a failed one. */
void cd_metrics_simulation(cd_metrics *m, int ok, double engine_s, double json_s);
void cd_metrics_render(cd_metrics *m, double render_s);
/* Counts one function job of kind CD_WORK_* and its wall time. */
void cd_metrics_work(cd_metrics *m, int kind, double seconds);
/* Counts running out of memory: in a job (1) or in answering (0). */
void cd_metrics_oom(cd_metrics *m, int in_job);
/* Did memory run out in the last 30 s with no run finished since? */
int cd_metrics_degraded(cd_metrics *m);
/* Counts one connection or request the guard refused or cut (CD_GUARD_*). */
void cd_metrics_guard(cd_metrics *m, int kind);
/* Prometheus text exposition (malloc'd). */
char *cd_metrics_text(cd_metrics *m, int queue_len, int running, int store, size_t *len);

/* ---------------------------------------------------------------- errors */
/* RFC 9457 problem document (malloc'd JSON). slug names the problem type;
 * errs (may be NULL) becomes "errors": [{path, rule}]; extra (may be NULL)
 * is a JSON object text whose members are added. */
char *cd_problem_json(int status, const char *slug, const char *title, const char *detail,
                      const cd_errors *errs, const char *extra, size_t *len);

/* --------------------------------------------------------------- content */
/* Names and spec JSON text of the built-in examples (static storage). */
int cd_examples_count(void);
const char *cd_example_name(int i);
const char *cd_example_title(int i);
/* malloc'd JSON of example name, NULL if unknown. */
char *cd_example_json(const char *name, size_t *len);

/* The OpenAPI 3 document (static storage, NUL terminated). */
const char *cd_openapi_json(size_t *len);
/* The JSON Schemas of schemas/ by name ("spec", "result", "study",
 * "study-result", "modes", "problem"; static storage), NULL if unknown. */
const char *cd_schema_json(const char *name, size_t *len);
int cd_schema_count(void);
const char *cd_schema_name(int i);

/* Static files: path of the file for the URL path under root (malloc'd),
 * or NULL with *status 404 (absent, outside the root, not a regular file)
 * or 400 (a '..' segment or a NUL). */
char *cd_static_resolve(const char *root, const char *url, int *status);
/* Content type for a file name (by extension). */
const char *cd_static_type(const char *path);

/* ----------------------------------------------------------------- route */
typedef struct {
  const char *pattern; /* OpenAPI path template, e.g. "/api/v1/simulations/{id}" */
  unsigned methods;    /* CD_M_* bits */
  int route;           /* CD_ROUTE_* */
  int auth;            /* needs the bearer token when one is set */
  int tail;            /* the last parameter takes the rest of the path */
} cd_route;

enum { CD_M_GET = 1, CD_M_POST = 2, CD_M_HEAD = 4, CD_M_OPTIONS = 8 };

/* The route table the dispatcher uses (and the OpenAPI test checks). */
const cd_route *cd_http_routes(int *n);
/* Route matching url, with up to 2 path parameters copied to par (each
 * at most parlen bytes), or NULL. */
const cd_route *cd_http_match(const char *url, char par[2][128]);
/* "GET, HEAD, OPTIONS" style list for the Allow header (static storage). */
const char *cd_http_allow(unsigned methods);

/* ---------------------------------------------------------------- server */
typedef struct cd_server cd_server;

/* Starts the daemon and the pool. NULL with a message in err on failure. */
cd_server *cd_server_start(const cd_server_config *c, char *err, size_t errlen);
int cd_server_port(cd_server *s);
/* Graceful stop: no new connections, every accepted job finished and its
 * response sent (up to grace_s), then everything freed. Returns the number
 * of jobs that were accepted, and in *finished those that ran to an end. */
long cd_server_stop(cd_server *s, double grace_s, long *finished);

/* A pure worker of a fleet (cranesim worker): claims jobs from the shared
 * store c->database with c->workers threads until SIGINT/SIGTERM or, with
 * exit_when_idle, until the queue is empty; *ran: the simulations it ran.
 * 0 ok, -1 with the message in err. */
int cd_worker_main(const cd_server_config *c, int exit_when_idle, long *ran, char *err,
                   size_t errlen);

#endif
