/* The durable store's glue: between the routes, the worker pool and the
 * in-memory cache on one side and a cd_db backend on the other. It
 * commits a job before its 201/202, records every start (the attempt is
 * the lease the end is fenced on), the progress of a running simulation
 * (throttled: write_progress) and the end with the result's bytes (the
 * run published only once that end is committed: cd_persist_ended), keeps
 * the pictures once drawn, loads what the cache no longer holds, takes the
 * unfinished jobs up again at start (failing those that used up
 * --max-attempts), and removes old results (--keep-days, --keep-bytes)
 * so that their ids answer 410 Gone. */
#include "http_internal.h"
#include "store_db.h"

#include <cJSON.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

/* A simulation this process runs, with the progress last written of it. */
typedef struct {
  cd_sim *s; /* a reference */
  double saved;
} live_job;

/* The end of a run the database did not take (a shared queue's, away)
 * for a minute: the janitor writes it again until it lands or is fenced
 * (write_owed). */
typedef struct {
  cd_sim *s; /* a reference */
  cd_sim_state end;
} owed_end;

/* How often and how much: the janitor writes the progress of the running
 * simulations at most every PROGRESS_EVERY s; on a shared queue every
 * change (other instances read it), on a store of one process each 5 %
 * (what a restart shows: cheap, as each write is a commit on disk). */
#define PROGRESS_EVERY 0.25
#define PROGRESS_STEP_SHARED 0.001
#define PROGRESS_STEP_LOCAL 0.05
/* How often the janitor writes an owed end again (write_owed). */
#define OWED_EVERY 0.5

struct cd_persist {
  cd_db *db;
  int max_attempts;
  double keep_days, keep_grace;
  long long keep_bytes;
  cd_store *cache, *studies;
  cd_pool *pool;
  cd_metrics *metrics;
  cd_server_config cfg; /* the limits of the runs it takes up (studies) */
  pthread_t janitor, dispatcher;
  int running;        /* the janitor thread was started */
  int dispatching;    /* the dispatcher thread was started (a shared queue) */
  int shared;         /* the backend is a shared queue: jobs are claimed */
  int wake_fd[2];     /* wakes the dispatcher: a worker is free */
  pthread_mutex_t mu; /* guards stopping and pending */
  pthread_cond_t wake;
  int stopping;
  cd_sim **pending; /* taken up at start, waiting for room in the queue */
  int npending;
  live_job *live; /* the simulations this process runs (mu) */
  int nlive, live_cap;
  double progress_at; /* cd_clock_s of the last progress write (janitor) */
  owed_end *owed;     /* ends the janitor writes again (mu) */
  int nowed;
  atomic_int unsaved; /* ends of runs done here that the database has not taken yet */
  atomic_long attempts, recovered, given_up, write_errors, stale, removed, hits, progress_writes;
  atomic_long runs; /* runs of spread studies this process ran */
};

/* The durable store of the flags (NULL with err[0] == 0 when there is none). */
cd_persist *cd_persist_open(const cd_server_config *c, char *err, size_t errlen) {
  err[0] = 0;
  if (!c->data_dir && !c->database) return NULL;
  cd_db *db = c->database ? cd_db_open_pg(c->database, err, errlen)
                          : cd_db_open_sqlite(c->data_dir, err, errlen);
  if (!db) return NULL;
  db->lease_s = c->lease_s > 0 ? c->lease_s : 10;
  cd_persist *p = calloc(1, sizeof *p);
  if (!p) {
    db->ops->close(db);
    snprintf(err, errlen, "out of memory");
    return NULL;
  }
  p->db = db;
  p->max_attempts = c->max_attempts > 0 ? c->max_attempts : 3;
  p->keep_days = c->keep_days;
  p->keep_bytes = c->keep_bytes;
  p->keep_grace = c->keep_grace;
  p->cfg = *c;
  p->shared = db->ops->claim != NULL;
  p->wake_fd[0] = p->wake_fd[1] = -1;
  if (p->shared && pipe2(p->wake_fd, O_NONBLOCK | O_CLOEXEC) != 0) {
    db->ops->close(db);
    free(p);
    snprintf(err, errlen, "cannot make the dispatcher's pipe");
    return NULL;
  }
  pthread_mutex_init(&p->mu, NULL);
  pthread_cond_init(&p->wake, NULL);
  return p;
}

const char *cd_persist_backend(const cd_persist *p) { return p ? p->db->ops->name : "memory"; }

/* Logs a failed write of the store (the job stays in memory; a restart runs
 * it again: nothing accepted is lost). */
static void write_failed(cd_persist *p, const char *what, const char *id, int rc) {
  atomic_fetch_add(&p->write_errors, 1);
  fprintf(stderr, "crane-server: store: %s of %s failed (%s): %s\n", what, id,
          rc == CD_DB_FULL ? "disk full" : "error", p->db->err);
}

/* The queued job of entry s with its text (the spec or study as posted). */
static void job_of(cd_db_job *j, const cd_sim *s, int kind, const char *text, size_t len) {
  memset(j, 0, sizeof *j);
  memcpy(j->id, s->id, sizeof j->id);
  j->kind = kind;
  j->spec = (char *)text;
  j->spec_len = len;
  snprintf(j->hash, sizeof j->hash, "%s", kind == CD_DB_SIM ? s->spec.hash_hex : "");
  snprintf(j->build, sizeof j->build, "%s", cd_engine_build());
  j->render_all = s->render_all;
}

/* Commits s as a queued job with its text. */
static int cd_persist_add(cd_persist *p, cd_sim *s, int kind, const char *text, size_t len) {
  cd_db_job j;
  job_of(&j, s, kind, text, len);
  int rc = p->db->ops->job_add(p->db, &j);
  if (rc == CD_DB_OK) s->persist = 1;
  return rc;
}

/* Forgets a job that was refused after it was committed (queue full). */
void cd_persist_drop(cd_persist *p, cd_sim *s) {
  if (p && s->persist) p->db->ops->job_drop(p->db, s->id);
  s->persist = 0;
}

/* Wakes the dispatcher (a worker became free). */
static void wake_dispatcher(cd_persist *p) {
  if (p->shared && write(p->wake_fd[1], "w", 1) < 0) {
    /* full pipe: it is awake already */
  }
}

int cd_persist_submit(cd_persist *p, cd_pool *pool, cd_sim *s) {
  if (!p || !p->shared || !s->persist) return cd_pool_submit(pool, CD_JOB_SIMULATE, s, -1);
  pthread_mutex_lock(&s->mu);
  s->remote = 1; /* in the shared queue: whichever instance has a free worker claims it */
  pthread_mutex_unlock(&s->mu);
  return 0;
}

/* Lists a simulation this process runs, for the janitor's progress writes. */
static void track(cd_persist *p, cd_sim *s) {
  pthread_mutex_lock(&p->mu);
  if (p->nlive == p->live_cap) {
    int cap = p->live_cap ? 2 * p->live_cap : 16;
    live_job *g = realloc(p->live, (size_t)cap * sizeof *g);
    if (g) {
      p->live = g;
      p->live_cap = cap;
    }
  }
  if (p->nlive < p->live_cap) {
    cd_sim_ref(s);
    p->live[p->nlive].s = s;
    p->live[p->nlive++].saved = atomic_load(&s->progress);
  }
  pthread_mutex_unlock(&p->mu);
}

/* Unlists it (at its end). */
static void untrack(cd_persist *p, cd_sim *s) {
  cd_sim *found = NULL;
  pthread_mutex_lock(&p->mu);
  for (int i = 0; i < p->nlive; i++)
    if (p->live[i].s == s) {
      found = s;
      p->live[i] = p->live[--p->nlive];
      break;
    }
  pthread_mutex_unlock(&p->mu);
  if (found) cd_sim_unref(found);
}

/* Writes the progress of the running simulations that moved a step since
 * their last write (the janitor, every PROGRESS_EVERY s at most), or only
 * that of `only` if it moved at all (its end). */
static void write_progress(cd_persist *p, const cd_sim *only) {
  const double step = p->shared ? PROGRESS_STEP_SHARED : PROGRESS_STEP_LOCAL;
  pthread_mutex_lock(&p->mu);
  int n = 0, cap = p->nlive;
  char(*ids)[33] = cap ? malloc((size_t)cap * sizeof *ids) : NULL;
  int *att = cap ? malloc((size_t)cap * sizeof *att) : NULL;
  double *f = cap ? malloc((size_t)cap * sizeof *f) : NULL;
  cd_sim **who = cap ? malloc((size_t)cap * sizeof(cd_sim *)) : NULL;
  for (int i = 0; who && f && att && ids && i < p->nlive; i++) {
    live_job *l = &p->live[i];
    const double now = atomic_load(&l->s->progress);
    const int due = only        ? l->s == only && now > l->saved
                    : p->shared ? now - l->saved >= step
                                : (int)(now / step) > (int)(l->saved / step);
    if (!due) continue;
    memcpy(ids[n], l->s->id, sizeof ids[n]);
    att[n] = l->s->attempt;
    f[n] = now;
    who[n++] = l->s;
  }
  pthread_mutex_unlock(&p->mu);
  if (n > 0 && p->db->ops->progress(p->db, n, (const char(*)[33])ids, att, f) == CD_DB_OK) {
    atomic_fetch_add(&p->progress_writes, n);
    pthread_mutex_lock(&p->mu); /* written: the next write is due a step further */
    for (int k = 0; k < n; k++)
      for (int i = 0; i < p->nlive; i++)
        if (p->live[i].s == who[k] && p->live[i].saved < f[k]) p->live[i].saved = f[k];
    pthread_mutex_unlock(&p->mu);
  }
  /* a failed write (the database restarting) is tried again on the next
   * tick, and not logged: the job's end is, and it matters more */
  free(ids);
  free(att);
  free(f);
  free(who);
}

void cd_persist_started(cd_persist *p, cd_sim *s) {
  if (!p || !s->persist) return;
  if (!s->claimed) { /* a claim is the start */
    int a = 0, rc = p->db->ops->job_start(p->db, s->id, &a);
    atomic_fetch_add(&p->attempts, 1);
    if (rc == CD_DB_OK) {
      s->attempt = a;
    } else if (rc == CD_DB_STALE) {
      atomic_fetch_add(&p->stale, 1);
      return;
    } else {
      s->start_unsaved = 1;
      write_failed(p, "start", s->id, rc);
      return;
    }
  }
  if (s->kind == CD_ENTRY_SIM) track(p, s);
}

/* The meta blob: timings, sample count and the failure, as JSON. */
static char *meta_json(cd_sim *s) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "status", cd_status_name(s->status));
  cJSON_AddNumberToObject(o, "samples", s->samples);
  cJSON_AddNumberToObject(o, "engine_s", s->engine_s);
  cJSON_AddNumberToObject(o, "json_s", s->json_s);
  cJSON_AddNumberToObject(o, "t", s->res.failure.t);
  cJSON_AddNumberToObject(o, "coord", s->res.failure.coord);
  cJSON_AddStringToObject(o, "message", s->res.failure.message);
  char *t = cJSON_PrintUnformatted(o);
  cJSON_Delete(o);
  return t;
}

/* Publishes the end of job s with its blobs (fenced on its attempt). */
/* Publishes the end of job id's attempt (fenced on it); on a shared queue
 * the database may be restarting: it tries again for a minute (the lease
 * keeps the job ours meanwhile only while the renewals get through). */
int cd_persist_end_job(cd_persist *p, const char *id, int attempt, int state, const char *error,
                       const cd_db_blob *b, int nblob) {
  int rc;
  for (int t = 0;; t++) {
    rc = p->db->ops->job_end(p->db, id, attempt, state, error, b, nblob);
    if (rc != CD_DB_ERROR || !p->shared || t >= 240) break;
    usleep(250000);
  }
  return rc;
}

/* Writes the end of s's attempt `attempt` (cd_persist_end_job when patient, else
 * once). A job whose start the store could not record (a full disk) is
 * still queued there, so its end matches no running attempt: not a newer
 * attempt elsewhere but an unsaved one (CD_DB_ERROR then): this process
 * keeps its answer and the store runs the job again after a restart. */
static int end_attempt(cd_persist *p, cd_sim *s, int attempt, int state, const char *error,
                       const cd_db_blob *b, int nblob, int patient) {
  int rc = patient ? cd_persist_end_job(p, s->id, attempt, state, error, b, nblob)
                   : p->db->ops->job_end(p->db, s->id, attempt, state, error, b, nblob);
  if (rc == CD_DB_STALE && s->start_unsaved) rc = CD_DB_ERROR;
  return rc;
}

/* A newer attempt (elsewhere) owns the job of s: its bytes are the answer,
 * so this process forgets its own entry and reads the store's next time. */
static void forget(cd_persist *p, cd_sim *s) {
  if (!p->cache) return;
  cd_store *c = s->kind == CD_ENTRY_STUDY ? p->studies : p->cache;
  cd_sim *e = cd_store_get(c, s->id);
  if (e == s) cd_store_remove(c, s);
  cd_sim_unref(e);
}

void cd_persist_end(cd_persist *p, cd_sim *s, int done, const char *error, const cd_db_blob *b,
                    int nblob) {
  if (!p || !s->persist) return;
  int rc = end_attempt(p, s, s->attempt, done ? CD_DB_DONE : CD_DB_FAILED, done ? NULL : error, b,
                       nblob, 1);
  wake_dispatcher(p);
  if (rc == CD_DB_STALE) forget(p, s);
  if (rc == CD_DB_STALE)
    atomic_fetch_add(&p->stale, 1);
  else if (rc != CD_DB_OK)
    write_failed(p, "end", s->id, rc);
}

void cd_persist_png(cd_persist *p, cd_sim *s, int k) {
  if (!p || !s->persist) return;
  int n = 0;
  const char *const *names = cd_render_names(&n);
  pthread_mutex_lock(&s->mu);
  cd_png g = s->png[k]; /* the bytes stay until the entry is freed */
  pthread_mutex_unlock(&s->mu);
  if (!g.buf || k < 0 || k >= n) return;
  char name[64];
  snprintf(name, sizeof name, "png:%s", names[k]);
  cd_db_blob b = {name, g.buf, g.len};
  int rc = p->db->ops->blob_put(p->db, s->id, &b);
  if (rc != CD_DB_OK) write_failed(p, "picture", s->id, rc);
}

/* A malloc'd blob of id, or NULL. */
static char *blob(cd_persist *p, const char *id, const char *name, size_t *len) {
  char *b = NULL;
  *len = 0;
  return p->db->ops->blob_get(p->db, id, name, &b, len) == CD_DB_OK ? b : NULL;
}

/* The cd_status of its name (cd_status_name's inverse). */
cd_status cd_status_of(const char *name) {
  for (int i = CD_OK; i <= CD_ECANCEL; i++)
    if (!strcmp(cd_status_name((cd_status)i), name)) return (cd_status)i;
  return CD_ECANCEL;
}

/* Fills an ended entry from its blobs: result, meta, pictures (the CSV is
 * made from the result when asked for). -1, s untouched, when the result
 * or the meta could not be read (the database away: not read as absent,
 * which would make the run look failed or untimed for good). */
static int load_ended(cd_persist *p, cd_sim *s, const cd_db_job *j) {
  char *json = NULL, *meta = NULL;
  size_t jl = 0, ml = 0;
  if (p->db->ops->blob_get(p->db, s->id, "result", &json, &jl) == CD_DB_ERROR ||
      p->db->ops->blob_get(p->db, s->id, "meta", &meta, &ml) == CD_DB_ERROR) {
    free(json);
    free(meta);
    return -1;
  }
  s->json = json;
  s->json_len = jl;
  cJSON *o = meta ? cJSON_Parse(meta) : NULL;
  free(meta);
  if (o) {
    const cJSON *st = cJSON_GetObjectItemCaseSensitive(o, "status");
    s->status = cJSON_IsString(st) ? cd_status_of(st->valuestring) : CD_ECANCEL;
    s->samples = (int)cJSON_GetNumberValue(cJSON_GetObjectItemCaseSensitive(o, "samples"));
    s->engine_s = cJSON_GetNumberValue(cJSON_GetObjectItemCaseSensitive(o, "engine_s"));
    s->json_s = cJSON_GetNumberValue(cJSON_GetObjectItemCaseSensitive(o, "json_s"));
    s->res.failure.t = cJSON_GetNumberValue(cJSON_GetObjectItemCaseSensitive(o, "t"));
    s->res.failure.coord = (int)cJSON_GetNumberValue(cJSON_GetObjectItemCaseSensitive(o, "coord"));
    const cJSON *m = cJSON_GetObjectItemCaseSensitive(o, "message");
    if (cJSON_IsString(m))
      snprintf(s->res.failure.message, sizeof s->res.failure.message, "%s", m->valuestring);
    cJSON_Delete(o);
  } else {
    /* ended without a result: failed for good (attempts used up) */
    s->status = CD_ECANCEL;
    snprintf(s->res.failure.message, sizeof s->res.failure.message, "%.*s",
             (int)sizeof s->res.failure.message - 1, j->error);
  }
  s->res_missing = s->samples > 0;
  int n = 0;
  const char *const *names = cd_render_names(&n);
  for (int k = 0; k < n && k < CD_SIM_MAX_IMAGES; k++) {
    char name[64];
    snprintf(name, sizeof name, "png:%s", names[k]);
    s->png[k].buf = (unsigned char *)blob(p, s->id, name, &s->png[k].len);
  }
  if (s->state == CD_SIM_DONE && !s->json) s->state = CD_SIM_FAILED;
  return 0;
}

/* An entry for job j (a simulation), compiled from its spec text; ended
 * ones with their stored bytes. NULL if the spec no longer compiles (the
 * message in why), or with *unreadable set if those bytes could not be
 * read. */
static cd_sim *load_sim(cd_persist *p, const cd_db_job *j, char *why, size_t whylen,
                        int *unreadable) {
  cd_spec spec;
  cd_errors e;
  cd_errors_init(&e);
  cd_model *m = NULL;
  cd_status st = cd_spec_parse(j->spec, j->spec_len, NULL, &spec, &e);
  if (st == CD_OK && !(m = cd_model_new(&spec, &e))) cd_spec_free(&spec);
  cd_sim *s = m ? cd_sim_new(&spec, m) : NULL;
  if (!s) {
    snprintf(why, whylen, "the spec no longer compiles with this build: %s: %s",
             e.n ? e.e[0].path : "", e.n ? e.e[0].rule : cd_status_name(st));
    if (m) {
      cd_model_free(m);
      cd_spec_free(&spec);
    }
    cd_errors_free(&e);
    return NULL;
  }
  cd_errors_free(&e);
  memcpy(s->id, j->id, sizeof s->id);
  s->persist = 1;
  s->render_all = j->render_all;
  s->attempt = j->attempts;
  s->state = j->state == CD_DB_DONE     ? CD_SIM_DONE
             : j->state == CD_DB_FAILED ? CD_SIM_FAILED
                                        : CD_SIM_QUEUED;
  /* an unfinished job shows how far it got (also when it is queued again
   * after a restart) */
  atomic_store(&s->progress, j->state == CD_DB_DONE ? 1.0 : j->progress);
  if ((j->state == CD_DB_DONE || j->state == CD_DB_FAILED) && load_ended(p, s, j) != 0) {
    snprintf(why, whylen, "the store could not be read");
    *unreadable = 1;
    cd_sim_unref(s);
    return NULL;
  }
  return s;
}

/* The entry of job j from the store. */
static cd_sim *load(cd_persist *p, const cd_db_job *j, char *why, size_t whylen, int *unreadable) {
  if (j->kind == CD_DB_SIM) return load_sim(p, j, why, whylen, unreadable);
  return cd_study_from_store(p, j, p->pool, p->metrics, &p->cfg, why, whylen);
}

/* Raises the progress of s to f (a fraction never goes back). */
static void raise_progress(cd_sim *s, double f) {
  if (f > atomic_load(&s->progress)) atomic_store(&s->progress, f);
}

/* The job of s left the store (removed by retention, here or on another
 * instance, or by hand) before this process saw it end: the entry says
 * when and why (g's, when read as CD_DB_GONE; else now and "no longer in
 * the store") and the requests waiting on it are woken to answer 410. An
 * entry that has ended keeps what it holds: its waiters are answered from
 * it. */
static void mark_gone(cd_sim *s, const cd_db_job *g) {
  struct timespec now;
  clock_gettime(CLOCK_REALTIME, &now);
  pthread_mutex_lock(&s->mu);
  const int todo = !s->gone && s->state != CD_SIM_DONE && s->state != CD_SIM_FAILED;
  if (todo) {
    s->gone = 1;
    s->gone_at = g ? g->removed : (double)now.tv_sec;
    snprintf(s->gone_why, sizeof s->gone_why, "%s",
             g ? g->removed_why : "the job is no longer in the store");
  }
  pthread_mutex_unlock(&s->mu);
  if (todo) cd_sim_notify(s);
}

/* Brings an entry of a shared queue that runs elsewhere up to date: its
 * state, and once ended its bytes (filled in place, so that the requests
 * waiting on it are woken with them). */
static void refresh(cd_persist *p, cd_sim *s) {
  pthread_mutex_lock(&s->mu);
  int todo = s->remote && s->state != CD_SIM_DONE && s->state != CD_SIM_FAILED;
  pthread_mutex_unlock(&s->mu);
  if (!todo) return;
  pthread_mutex_lock(&s->res_mu); /* one refresh at a time */
  cd_db_job j;
  int rc = p->db->ops->job_get(p->db, s->id, &j);
  if (rc == CD_DB_OK) {
    pthread_mutex_lock(&s->mu);
    todo = s->remote && s->state != CD_SIM_DONE && s->state != CD_SIM_FAILED;
    pthread_mutex_unlock(&s->mu);
    const int ended = j.state == CD_DB_DONE || j.state == CD_DB_FAILED;
    if (todo && ended && s->kind == CD_ENTRY_STUDY) {
      cd_study_fill(p, s, &j);
    } else if (todo && ended && load_ended(p, s, &j) == 0) { /* else: the next refresh */
      atomic_store(&s->progress, j.state == CD_DB_DONE ? 1.0 : j.progress);
      pthread_mutex_lock(&s->mu);
      s->state = s->json && j.state == CD_DB_DONE ? CD_SIM_DONE : CD_SIM_FAILED;
      pthread_mutex_unlock(&s->mu);
    } else if (todo && j.kind == CD_DB_STUDY && j.parts > 0) {
      /* spread over the fleet: its progress is its runs' */
      int n_end = 0, n_failed = 0, n_running = 0;
      if (p->db->ops->study_parts(p->db, s->id, &n_end, &n_failed, &n_running, NULL, NULL) ==
          CD_DB_OK)
        cd_study_progress(s, n_end, n_failed, j.state == CD_DB_RUNNING || n_end + n_running > 0);
    } else if (todo && j.state == CD_DB_RUNNING) {
      raise_progress(s, j.progress);
      pthread_mutex_lock(&s->mu);
      s->state = CD_SIM_RUNNING;
      pthread_mutex_unlock(&s->mu);
    }
    cd_db_job_free(&j);
    pthread_mutex_unlock(&s->res_mu);
    if (todo) cd_sim_notify(s);
    return;
  }
  pthread_mutex_unlock(&s->res_mu);
  /* gone before this process saw it end: never left waiting, and no
   * longer served from the cache (the store's 410 or 404 next time) */
  if (rc == CD_DB_GONE || rc == CD_DB_ABSENT) {
    mark_gone(s, rc == CD_DB_GONE ? &j : NULL);
    forget(p, s);
  }
}

/* The entry id of this kind from its cache or the store (a new reference),
 * or NULL with *status 404 (never existed) or 410 (removed: *gone says
 * when and why), or 503 (the store cannot be read). */
static cd_sim *lookup_kind(cd_persist *p, int kind, cd_store *cache, const char *id, int *status,
                           cd_db_job *gone) {
  *status = 404;
  cd_sim *s = cd_store_get(cache, id);
  if (s && p && p->shared) {
    refresh(p, s);
    pthread_mutex_lock(&s->mu);
    const int left = s->gone;
    pthread_mutex_unlock(&s->mu);
    if (left) { /* read gone just now: the store says when and why */
      cd_sim_unref(s);
      s = NULL;
    }
  }
  if (s || !p || strlen(id) != CD_ID_HEX) return s;
  cd_db_job j;
  int rc = p->db->ops->job_get(p->db, id, &j);
  if (rc == CD_DB_GONE) {
    *status = 410;
    *gone = j;
    return NULL;
  }
  if (rc != CD_DB_OK) {
    *status = rc == CD_DB_ABSENT ? 404 : 503;
    return NULL;
  }
  char why[256];
  int unreadable = 0;
  s = j.kind == kind ? load(p, &j, why, sizeof why, &unreadable) : NULL;
  cd_db_job_free(&j);
  if (!s && unreadable) *status = 503;
  if (!s) return NULL;
  atomic_fetch_add(&p->hits, 1);
  if (p->shared && s->state != CD_SIM_DONE && s->state != CD_SIM_FAILED) {
    s->remote = 1; /* running elsewhere, as the store says */
    if (j.state == CD_DB_RUNNING && s->kind == CD_ENTRY_SIM) s->state = CD_SIM_RUNNING;
  }
  cd_sim *again = cd_store_get(cache, id); /* loaded meanwhile by another request */
  if (again) {
    cd_sim_unref(s);
    return again;
  }
  cd_store_put(cache, s);
  if (s->remote) refresh(p, s);
  return s;
}

static cd_sim *cd_persist_lookup(cd_persist *p, cd_store *cache, const char *id, int *status,
                                 cd_db_job *gone) {
  return lookup_kind(p, CD_DB_SIM, cache, id, status, gone);
}

/* A finished simulation of the same spec and engine build (a new
 * reference), or NULL. */
cd_sim *cd_persist_same(cd_persist *p, cd_store *cache, const cd_spec *spec) {
  char id[33];
  if (!p || p->db->ops->job_find(p->db, CD_DB_SIM, spec->hash_hex, cd_engine_build(), id))
    return NULL;
  int status;
  cd_db_job gone;
  return cd_persist_lookup(p, cache, id, &status, &gone);
}

/* Queues s, or keeps it for the janitor when the queue is full. */
static void feed(cd_persist *p, cd_sim *s) {
  if (cd_pool_submit(p->pool, CD_JOB_SIMULATE, s, -1) == 0) {
    cd_sim_unref(s);
    return;
  }
  pthread_mutex_lock(&p->mu);
  cd_sim **g = realloc(p->pending, (size_t)(p->npending + 1) * sizeof(cd_sim *));
  if (g) {
    p->pending = g;
    p->pending[p->npending++] = s;
  }
  pthread_mutex_unlock(&p->mu);
  if (!g) cd_sim_unref(s); /* stays queued in the store: the next start takes it */
}

/* Takes up the unfinished jobs: those that used up their attempts fail
 * with the reason, the others are queued again. */
static int recover(cd_persist *p, char *err, size_t errlen) {
  cd_db_job *jobs = NULL;
  int n = 0;
  if (p->db->ops->unfinished(p->db, &jobs, &n) != CD_DB_OK) {
    snprintf(err, errlen, "reading the unfinished jobs: %s", p->db->err);
    return -1;
  }
  int again = 0, failed = 0;
  for (int i = 0; i < n; i++) {
    cd_db_job *j = &jobs[i];
    char why[600] = "";
    if (j->state == CD_DB_RUNNING) atomic_fetch_add(&p->recovered, 1);
    cd_sim *s = NULL;
    int unreadable = 0; /* unfinished: no stored bytes to read */
    if (j->attempts >= p->max_attempts)
      snprintf(why, sizeof why,
               "gave up after %d attempts (--max-attempts %d): each time the process running "
               "it stopped before the run ended",
               j->attempts, p->max_attempts);
    else
      s = load(p, j, why, sizeof why, &unreadable);
    if (s && j->kind == CD_DB_STUDY) {
      cd_store_put(p->studies, s);
      if (cd_study_resume(s) != 0) {
        snprintf(why, sizeof why, "the job queue had no room for the study at start");
        cd_sim_unref(s);
        s = NULL;
      } else {
        again++;
      }
    } else if (s) {
      cd_store_put(p->cache, s);
      feed(p, s);
      again++;
    }
    if (!s) {
      p->db->ops->job_fail(p->db, j->id, why);
      atomic_fetch_add(&p->given_up, 1);
      failed++;
    }
    cd_db_job_free(j);
  }
  free(jobs);
  if (n)
    fprintf(stderr, "crane-server: store: %d unfinished jobs taken up again, %d failed for good\n",
            again, failed);
  return 0;
}

/* Is s followed from the store (a shared queue's entry not run here, not
 * ended) with requests waiting on it? */
static int followed_waited(cd_sim *s) {
  pthread_mutex_lock(&s->mu);
  const int w = s->remote && s->waiters && s->state != CD_SIM_DONE && s->state != CD_SIM_FAILED;
  pthread_mutex_unlock(&s->mu);
  return w;
}

/* Brings every entry that requests wait on and that runs elsewhere up to
 * date (the janitor, every 2 s): the news of its end may have been missed
 * (the database restarted, its NOTIFY lost) and a job removed without an
 * end (by hand) sends none; either way its waiters are answered. */
static void refresh_waited(cd_persist *p) {
  for (int c = 0; c < 2; c++) {
    cd_sim **v = NULL;
    const int n = cd_store_select(c ? p->studies : p->cache, followed_waited, &v);
    for (int i = 0; i < n; i++) {
      refresh(p, v[i]);
      cd_sim_unref(v[i]);
    }
    free(v);
  }
}

/* Removes what retention asks for and drops it from the cache. */
static void retain(cd_persist *p) {
  if (p->keep_days <= 0 && p->keep_bytes <= 0) return;
  struct timespec now;
  clock_gettime(CLOCK_REALTIME, &now);
  double before = p->keep_days > 0 ? (double)now.tv_sec - p->keep_days * 86400.0 : 0;
  char(*ids)[33] = NULL;
  int n = 0;
  if (p->db->ops->retain(p->db, before, p->keep_bytes, p->keep_grace, &ids, &n) != CD_DB_OK) return;
  for (int i = 0; i < n; i++) {
    for (int c = 0; c < 2; c++) {
      cd_store *st = c ? p->studies : p->cache;
      cd_sim *s = cd_store_get(st, ids[i]);
      if (s) {
        cd_store_remove(st, s);
        /* one this process had not seen end (its end's news not read yet,
         * past the grace): its waiters, no longer refreshed, answer 410 */
        cd_db_job g;
        if (!cd_http_ended(s) && p->db->ops->job_get(p->db, s->id, &g) == CD_DB_GONE)
          mark_gone(s, &g);
        cd_sim_unref(s);
      }
    }
  }
  atomic_fetch_add(&p->removed, n);
  free(ids);
}

/* This run's result, dropped unseen (the entry never showed it ended):
 * the entry follows the store from now on like one running elsewhere
 * (caller holds s->mu; nobody reads the result of a running entry). */
static void drop_own_locked(cd_sim *s) {
  free(s->json);
  s->json = NULL;
  s->json_len = 0;
  cd_result_free(&s->res);
  memset(&s->res, 0, sizeof s->res);
  s->remote = 1;
  s->claimed = 0;
  s->ending = 0;
}

/* Writes the end of the run of s (state end, of cd_job_run) with its
 * result and meta, fenced on its attempt (once). Fenced by a newer
 * attempt: if that attempt is this process's own (claim_work took the job
 * up again while its end was owed here), the run is that attempt's and
 * its end is written again under it; else (CD_DB_STALE) on a shared queue
 * this run's result is dropped (drop_own_locked), in the same step as the
 * check, so that a claim here after it runs the job again. */
static int write_end(cd_persist *p, cd_sim *s, cd_sim_state end) {
  char *meta = meta_json(s);
  if (!meta) return CD_DB_ERROR; /* out of memory: as a failed write */
  /* no CSV: it is made from the result when asked for (cd_sim_csv) */
  cd_db_blob b[2] = {{"result", s->json, s->json_len}, {"meta", meta, strlen(meta)}};
  char error[512] = "";
  const int done = end == CD_SIM_DONE;
  if (!done)
    snprintf(error, sizeof error, "%s at t = %g s: %s", cd_status_name(s->status), s->res.failure.t,
             s->res.failure.message);
  int rc, again;
  do {
    pthread_mutex_lock(&s->mu);
    const int attempt = s->attempt;
    pthread_mutex_unlock(&s->mu);
    rc = end_attempt(p, s, attempt, done ? CD_DB_DONE : CD_DB_FAILED, done ? NULL : error, b, 2, 0);
    pthread_mutex_lock(&s->mu);
    again = rc == CD_DB_STALE && s->attempt != attempt;
    if (rc == CD_DB_STALE && !again && p->shared) drop_own_locked(s);
    pthread_mutex_unlock(&s->mu);
  } while (again);
  free(meta);
  return rc;
}

/* Is the server stopping (its pool draining, or the store closing)? */
static int stopping(cd_persist *p) {
  pthread_mutex_lock(&p->mu);
  int st = p->stopping;
  pthread_mutex_unlock(&p->mu);
  return st || (p->pool && cd_pool_closing(p->pool));
}

/* Keeps the end of s for the janitor to write again (write_owed); -1
 * when out of memory (then published as a write that failed for good). */
static int owe(cd_persist *p, cd_sim *s, cd_sim_state end) {
  pthread_mutex_lock(&p->mu);
  owed_end *g = realloc(p->owed, (size_t)(p->nowed + 1) * sizeof *g);
  if (g) {
    cd_sim_ref(s);
    p->owed = g;
    p->owed[p->nowed++] = (owed_end){s, end};
  }
  pthread_mutex_unlock(&p->mu);
  return g ? 0 : -1;
}

/* What the written end of s (rc of write_end) makes of the entry: this
 * run's end published (1), or not (0): the store's followed instead (a
 * newer attempt won), or kept for the janitor to write again (a shared
 * queue's database did not take it; not while the server stops, which
 * publishes this run's end as the answer, as before). A write that fails
 * for good on a single process's store publishes this run's end too: no
 * other process can answer the id, and a restart runs the job again. From
 * the worker (first), the owed pictures are its own to draw, and a failed
 * write is logged; from the janitor only what finally comes of it.
 * counted: the end is counted in unsaved (a write of it failed). */
static int settle(cd_persist *p, cd_sim *s, cd_sim_state end, int rc, int first, int counted) {
  wake_dispatcher(p);
  if (rc == CD_DB_ERROR && p->shared && !stopping(p)) {
    if (first) {
      write_failed(p, "end", s->id, rc);
      fprintf(stderr,
              "crane-server: store: the end of %s is tried again until the database "
              "takes it; the run shows running meanwhile\n",
              s->id);
    }
    if (owe(p, s, end) == 0) return 0;
  }
  if (counted) atomic_fetch_sub(&p->unsaved, 1); /* settled, one way or the other */
  if (rc == CD_DB_STALE) atomic_fetch_add(&p->stale, 1);
  if (rc == CD_DB_STALE && p->shared) {
    refresh(p, s); /* its result dropped (write_end): the store's now */
    return 0;
  }
  if (rc == CD_DB_STALE)
    forget(p, s); /* not shared: the store's bytes are the answer next time */
  else if (rc != CD_DB_OK)
    write_failed(p, "end", s->id, rc);
  cd_job_publish(s, end, first);
  return 1;
}

int cd_persist_ended(cd_persist *p, cd_sim *s, cd_sim_state end) {
  if (!p || !s->persist) { /* memory only: published at once */
    cd_job_publish(s, end, 1);
    return 1;
  }
  /* a failed run keeps the fraction it reached: written first, so that
   * every instance shows the one this one does */
  if (end != CD_SIM_DONE) write_progress(p, s);
  untrack(p, s);
  pthread_mutex_lock(&s->mu);
  s->ending = 1;
  pthread_mutex_unlock(&s->mu);
  int rc = write_end(p, s, end), counted = 0;
  if (rc == CD_DB_ERROR && p->shared) {
    /* the database may be restarting: tried again here for a minute (so
     * that the worker still draws the run's owed pictures), then by the
     * janitor; the run shows running meanwhile */
    counted = 1;
    atomic_fetch_add(&p->unsaved, 1);
    for (int t = 0; rc == CD_DB_ERROR && t < 240; t++) {
      usleep(250000);
      rc = write_end(p, s, end);
    }
  }
  const int mine = settle(p, s, end, rc, 1, counted);
  cd_store_trim(p->cache);
  return mine;
}

/* The janitor's turn at the owed ends: each written once more; what the
 * database takes (or fences) is settled, the rest stays owed (published
 * as this run's once the server stops). */
static void write_owed(cd_persist *p) {
  pthread_mutex_lock(&p->mu);
  owed_end *o = p->owed;
  int n = p->nowed;
  p->owed = NULL;
  p->nowed = 0;
  pthread_mutex_unlock(&p->mu);
  for (int i = 0; i < n; i++) {
    settle(p, o[i].s, o[i].end, write_end(p, o[i].s, o[i].end), 0, 1);
    cd_sim_unref(o[i].s);
  }
  free(o);
}

/* The janitor: feeds the jobs taken up at start as the queue makes room,
 * writes the progress of the running simulations (write_progress) and the
 * owed ends (write_owed, every OWED_EVERY s), and every 2 s refreshes the
 * entries requests wait on that run elsewhere (refresh_waited) and applies
 * retention. */
static void *janitor(void *arg) {
  cd_persist *p = arg;
  double retained = cd_clock_s(), owed_at = 0;
  pthread_mutex_lock(&p->mu);
  while (!p->stopping) {
    /* 200 ms, or less when a progress write is due sooner */
    double wait = 0.2, due = p->progress_at + PROGRESS_EVERY - cd_clock_s();
    if (p->nlive > 0 && due < wait) wait = due > 0.01 ? due : 0.01;
    struct timespec t;
    clock_gettime(CLOCK_REALTIME, &t);
    t.tv_nsec += (long)(wait * 1e9);
    if (t.tv_nsec >= 1000000000L) {
      t.tv_sec++;
      t.tv_nsec -= 1000000000L;
    }
    pthread_cond_timedwait(&p->wake, &p->mu, &t);
    while (p->npending > 0 && !p->stopping &&
           cd_pool_submit(p->pool, CD_JOB_SIMULATE, p->pending[0], -1) == 0) {
      cd_sim_unref(p->pending[0]);
      memmove(p->pending, p->pending + 1, (size_t)--p->npending * sizeof(cd_sim *));
    }
    const double now = cd_clock_s();
    if (p->nlive > 0 && now - p->progress_at >= PROGRESS_EVERY) {
      p->progress_at = now;
      pthread_mutex_unlock(&p->mu);
      write_progress(p, NULL);
      pthread_mutex_lock(&p->mu);
    }
    if (p->nowed > 0 && now - owed_at >= OWED_EVERY) {
      owed_at = now;
      pthread_mutex_unlock(&p->mu);
      write_owed(p);
      pthread_mutex_lock(&p->mu);
    }
    if (now - retained >= 2.0) {
      retained = now;
      pthread_mutex_unlock(&p->mu);
      if (p->shared) refresh_waited(p);
      retain(p);
      pthread_mutex_lock(&p->mu);
    }
  }
  pthread_mutex_unlock(&p->mu);
  return NULL;
}

/* Claims jobs while this process has a free worker: the claimed entry
 * (accepted here, so with its waiters, or loaded) goes to the pool. */
static void claim_work(cd_persist *p) {
  while (cd_pool_running(p->pool) + cd_pool_queued(p->pool) < cd_pool_workers(p->pool)) {
    cd_db_job j;
    int expired = 0;
    if (p->db->ops->claim(p->db, p->db->lease_s, &j, &expired) != CD_DB_OK) return;
    atomic_fetch_add(&p->attempts, 1);
    if (expired) atomic_fetch_add(&p->recovered, 1);
    cd_store *cache = j.kind == CD_DB_STUDY ? p->studies : p->cache;
    char why[600] = "";
    cd_sim *s = NULL;
    int unreadable = 0; /* claimed, so unfinished: no stored bytes to read */
    const int part = j.kind == CD_DB_RUN || (j.kind == CD_DB_STUDY && j.parts > 0);
    if (j.attempts > p->max_attempts)
      snprintf(why, sizeof why,
               "gave up after %d attempts (--max-attempts %d): each time the instance running "
               "it stopped before the run ended",
               j.attempts - 1, p->max_attempts);
    else if (part) {
      /* a run of a spread study, or its comparison: the job takes j */
      if (cd_fleet_submit(p, p->pool, &j) != 0)
        fprintf(stderr, "crane-server: store: no room for the claimed job %s\n", j.id);
      cd_db_job_free(&j);
      continue;
    } else if (!(s = cd_store_get(cache, j.id)) && (s = load(p, &j, why, sizeof why, &unreadable)))
      cd_store_put(cache, s);
    if (s) {
      raise_progress(s, j.progress); /* as far as an earlier attempt got */
      pthread_mutex_lock(&s->mu);
      /* its lease ran out here while its end was owed (the database
       * away): that end, a whole run of this process, is the new
       * attempt's, written by whoever retries it; not run again */
      const int owed = s->ending;
      if (!owed) {
        s->remote = 0;
        s->claimed = 1;
      }
      s->attempt = j.attempts;
      pthread_mutex_unlock(&s->mu);
      int rc = owed                    ? 0
               : j.kind == CD_DB_STUDY ? cd_study_resume(s)
                                       : cd_pool_submit(p->pool, CD_JOB_SIMULATE, s, -1);
      if (rc != 0) /* no room after all: its lease runs out, then it is claimed again */
        fprintf(stderr, "crane-server: store: no room for the claimed job %s\n", j.id);
      cd_sim_unref(s);
    } else {
      p->db->ops->job_fail(p->db, j.id, why);
      atomic_fetch_add(&p->given_up, 1);
      cd_sim *c = cd_store_get(cache, j.id);
      if (c) {
        refresh(p, c);
        cd_sim_unref(c);
      }
    }
    cd_db_job_free(&j);
  }
}

/* The dispatcher of a shared queue: claims work while workers are free,
 * renews this process's leases, and waits for the database's news (a job
 * queued, jobs ended elsewhere: those entries are brought up to date). */
static void *dispatcher(void *arg) {
  cd_persist *p = arg;
  const double lease = p->db->lease_s;
  double last_renew = 0;
  for (;;) {
    pthread_mutex_lock(&p->mu);
    int stop = p->stopping;
    pthread_mutex_unlock(&p->mu);
    if (stop) break;
    claim_work(p);
    double now = cd_clock_s();
    if (now - last_renew >= lease / 3) {
      p->db->ops->renew(p->db, lease);
      last_renew = now;
    }
    int work = 0, nids = 0;
    char ids[64][33];
    double wait = lease / 3 - (cd_clock_s() - last_renew);
    p->db->ops->wait(p->db, wait > 0.05 ? wait : 0.05, p->wake_fd[0], &work, ids, 64, &nids);
    for (int i = 0; i < nids; i++)
      for (int c = 0; c < 2; c++) {
        cd_sim *s = cd_store_get(c ? p->studies : p->cache, ids[i]);
        if (s) {
          refresh(p, s);
          cd_sim_unref(s);
        }
      }
  }
  return NULL;
}

/* Takes the unfinished jobs up again and starts the janitor. 0 ok. */
int cd_persist_attach(cd_persist *p, cd_pool *pool, cd_store *cache, cd_store *studies,
                      cd_metrics *metrics, char *err, size_t errlen) {
  p->pool = pool;
  p->cache = cache;
  p->studies = studies;
  p->metrics = metrics;
  retain(p);
  if (recover(p, err, errlen) != 0) return -1;
  if (pthread_create(&p->janitor, NULL, janitor, p) != 0) {
    snprintf(err, errlen, "cannot start the store's janitor thread");
    return -1;
  }
  p->running = 1;
  if (p->shared) {
    if (pthread_create(&p->dispatcher, NULL, dispatcher, p) != 0) {
      snprintf(err, errlen, "cannot start the store's dispatcher thread");
      return -1;
    }
    p->dispatching = 1;
  }
  return 0;
}

/* Stops the janitor. */
void cd_persist_quiesce(cd_persist *p) {
  if (!p) return;
  pthread_mutex_lock(&p->mu);
  p->stopping = 1;
  pthread_cond_signal(&p->wake);
  pthread_mutex_unlock(&p->mu);
  if (p->running) pthread_join(p->janitor, NULL);
  p->running = 0;
  write_owed(p); /* a last try; what the database does not take is published as this run's */
  wake_dispatcher(p);
  if (p->dispatching) pthread_join(p->dispatcher, NULL);
  p->dispatching = 0;
}

/* Stops the janitor and closes the store (the jobs still pending stay
 * queued in it: the next start takes them up). */
void cd_persist_close(cd_persist *p) {
  if (!p) return;
  cd_persist_quiesce(p);
  write_owed(p); /* those a worker owed during the quiesce */
  for (int i = 0; i < p->npending; i++) cd_sim_unref(p->pending[i]);
  free(p->pending);
  for (int i = 0; i < p->nlive; i++) cd_sim_unref(p->live[i].s);
  free(p->live);
  p->db->ops->close(p->db);
  for (int i = 0; i < 2; i++)
    if (p->wake_fd[i] >= 0) close(p->wake_fd[i]);
  pthread_cond_destroy(&p->wake);
  pthread_mutex_destroy(&p->mu);
  free(p);
}

/* A kept blob of an entry (malloc'd) or NULL. */
char *cd_persist_blob(cd_persist *p, const char *id, const char *name, size_t *len) {
  return p ? blob(p, id, name, len) : NULL;
}

/* Keeps a blob of an entry (when it is a durable job). */
void cd_persist_put_blob(cd_persist *p, cd_sim *s, const char *name, const void *buf, size_t len) {
  if (!p || !s->persist) return;
  cd_db_blob b = {name, buf, len};
  int rc = p->db->ops->blob_put(p->db, s->id, &b);
  if (rc != CD_DB_OK) write_failed(p, name, s->id, rc);
}

/* Bytes kept and jobs queued or running in the store; 0 ok. */
int cd_persist_stats(cd_persist *p, long long *bytes, long *unfinished) {
  long running = 0;
  return p->db->ops->stats(p->db, bytes, unfinished, &running);
}

/* The store's part of the health document; -1 when the database did not
 * answer. */
int cd_persist_health(cd_persist *p, void *cjson_obj) {
  cJSON *st = cjson_obj;
  cJSON_AddStringToObject(st, "backend", cd_persist_backend(p));
  if (!p) {
    cJSON_AddBoolToObject(st, "durable", 0);
    return 0;
  }
  cJSON_AddBoolToObject(st, "durable", 1);
  cJSON_AddStringToObject(st, "where", p->db->where);
  int ok = p->db->ops->ping(p->db) == CD_DB_OK;
  cJSON_AddBoolToObject(st, "reachable", ok);
  if (!ok) cJSON_AddStringToObject(st, "error", p->db->err);
  return ok ? 0 : -1;
}

/* The store's metrics in the Prometheus text format (malloc'd). */
char *cd_persist_metrics(cd_persist *p, size_t cache_bytes, size_t *len) {
  long long bytes = 0;
  long unfinished = 0, running = 0;
  if (p) p->db->ops->stats(p->db, &bytes, &unfinished, &running);
  char *t = NULL;
  size_t n = 0;
  FILE *f = open_memstream(&t, &n);
  if (!f) return NULL;
  fprintf(f,
          "# HELP cranedyn_cache_bytes Bytes of results held in memory.\n"
          "# TYPE cranedyn_cache_bytes gauge\ncranedyn_cache_bytes %zu\n",
          cache_bytes);
  if (p)
    fprintf(f,
            "# HELP cranedyn_store_bytes Bytes of spec texts and results in the durable store.\n"
            "# TYPE cranedyn_store_bytes gauge\ncranedyn_store_bytes %lld\n"
            "# HELP cranedyn_store_queue_depth Jobs waiting for a worker in the durable store "
            "(of every instance sharing it).\n"
            "# TYPE cranedyn_store_queue_depth gauge\ncranedyn_store_queue_depth %ld\n"
            "# HELP cranedyn_store_jobs_running Jobs marked running in the durable store (a "
            "dead worker's too, until they are taken up again).\n"
            "# TYPE cranedyn_store_jobs_running gauge\ncranedyn_store_jobs_running %ld\n"
            "# HELP cranedyn_job_attempts_total Job starts (a retried job counts again).\n"
            "# TYPE cranedyn_job_attempts_total counter\ncranedyn_job_attempts_total %ld\n"
            "# HELP cranedyn_lease_expiries_total Jobs found running with their worker gone.\n"
            "# TYPE cranedyn_lease_expiries_total counter\ncranedyn_lease_expiries_total %ld\n"
            "# HELP cranedyn_jobs_given_up_total Jobs failed for good (attempts used up).\n"
            "# TYPE cranedyn_jobs_given_up_total counter\ncranedyn_jobs_given_up_total %ld\n"
            "# HELP cranedyn_store_write_errors_total Writes of the store that failed.\n"
            "# TYPE cranedyn_store_write_errors_total counter\n"
            "cranedyn_store_write_errors_total %ld\n"
            "# HELP cranedyn_store_stale_writes_total Writes refused: a newer attempt owns "
            "the job.\n"
            "# TYPE cranedyn_store_stale_writes_total counter\n"
            "cranedyn_store_stale_writes_total %ld\n"
            "# HELP cranedyn_store_removed_total Finished jobs removed by retention.\n"
            "# TYPE cranedyn_store_removed_total counter\ncranedyn_store_removed_total %ld\n"
            "# HELP cranedyn_store_loads_total Entries loaded from the store into the cache.\n"
            "# TYPE cranedyn_store_loads_total counter\ncranedyn_store_loads_total %ld\n"
            "# HELP cranedyn_store_progress_writes_total Progress records of running "
            "simulations written to the store (throttled).\n"
            "# TYPE cranedyn_store_progress_writes_total counter\n"
            "cranedyn_store_progress_writes_total %ld\n"
            "# HELP cranedyn_store_ends_owed Ends of runs done here that the database has not "
            "taken yet (tried again; the runs show running meanwhile).\n"
            "# TYPE cranedyn_store_ends_owed gauge\ncranedyn_store_ends_owed %d\n",
            bytes, unfinished - running, running, atomic_load(&p->attempts),
            atomic_load(&p->recovered), atomic_load(&p->given_up), atomic_load(&p->write_errors),
            atomic_load(&p->stale), atomic_load(&p->removed), atomic_load(&p->hits),
            atomic_load(&p->progress_writes), atomic_load(&p->unsaved));
  fclose(f);
  *len = n;
  return t;
}

/* The backend of p (for study_fleet.c). */
cd_db *cd_persist_db(cd_persist *p) { return p->db; }
cd_metrics *cd_persist_metrics_of(cd_persist *p) { return p->metrics; }
const cd_server_config *cd_persist_config(cd_persist *p) { return &p->cfg; }

int cd_persist_shared(const cd_persist *p) { return p && p->shared; }

/* Does p spread a study's runs over a fleet (a shared queue)? */
int cd_persist_spreads(const cd_persist *p) { return p && p->shared && p->db->ops->study_add; }

/* A job of a spread study ended here (a run: counted): wakes the
 * dispatcher, a worker is free. */
void cd_persist_ran(cd_persist *p, int run) {
  if (run) atomic_fetch_add(&p->runs, 1);
  wake_dispatcher(p);
}

/* Runs of spread studies this process ran. */
long cd_persist_runs(cd_persist *p) { return p ? atomic_load(&p->runs) : 0; }

/* ------------------------------------------------------------ the routes */

/* The 410 of the `what` id removed from the store at removed (Unix s), why;
 * waited: a request that was waiting on it. */
static enum MHD_Result gone_problem(cd_req *rq, const char *what, const char *id, double removed,
                                    const char *why, int waited) {
  char d[480], when[64], extra[160];
  time_t t = (time_t)removed;
  struct tm tm;
  gmtime_r(&t, &tm);
  strftime(when, sizeof when, "%Y-%m-%dT%H:%M:%SZ", &tm);
  snprintf(d, sizeof d, "this %s was removed at %s%s: %s", what, when,
           waited ? " while this request waited for it" : "", why);
  snprintf(extra, sizeof extra, "{\"id\":\"%s\",\"removed_at\":\"%s\"}", id, when);
  return cd_http_problem(rq, 410, "gone", "Gone", d, NULL, extra);
}

int cd_http_answer_gone(cd_req *rq, cd_sim *s, enum MHD_Result *ret) {
  pthread_mutex_lock(&s->mu);
  const int gone = s->gone;
  const double at = s->gone_at;
  char why[sizeof s->gone_why];
  memcpy(why, s->gone_why, sizeof why);
  pthread_mutex_unlock(&s->mu);
  if (gone)
    *ret = gone_problem(rq, s->kind == CD_ENTRY_STUDY ? "study" : "simulation", s->id, at, why, 1);
  return gone;
}

/* The simulation {id} of a route (a new reference), or NULL with the 404,
 * 410 or 503 queued in *ret. */
static cd_sim *find(cd_req *rq, int kind, const char *id, enum MHD_Result *ret) {
  int status;
  cd_db_job gone;
  const char *what = kind == CD_DB_SIM ? "simulation" : "study";
  cd_sim *s =
      lookup_kind(rq->srv->persist, kind, kind == CD_DB_SIM ? rq->srv->store : rq->srv->studies, id,
                  &status, &gone);
  if (s) return s;
  if (status == 410) {
    *ret = gone_problem(rq, what, gone.id, gone.removed, gone.removed_why, 0);
  } else if (status == 503) {
    *ret = cd_http_problem(rq, 503, "store-unavailable", "Service Unavailable",
                           "the result store cannot be read; retry later", NULL, NULL);
  } else {
    char d[160];
    snprintf(d, sizeof d, "no %s with this id%s", what,
             rq->srv->persist ? ""
                              : " (it may have been evicted: this server keeps results in "
                                "memory only)");
    *ret = cd_http_problem(rq, 404, "not-found", "Not Found", d, NULL, NULL);
  }
  return NULL;
}

cd_sim *cd_http_find_sim(cd_req *rq, const char *id, enum MHD_Result *ret) {
  return find(rq, CD_DB_SIM, id, ret);
}

cd_sim *cd_http_find_study(cd_req *rq, const char *id, enum MHD_Result *ret) {
  return find(rq, CD_DB_STUDY, id, ret);
}

static int commit_answer(cd_req *rq, cd_sim *s, int rc, enum MHD_Result *ret);

/* Commits s before its 201/202; 0 ok, else the 507 (disk full) or 503 is
 * queued in *ret. */
int cd_http_commit(cd_req *rq, cd_sim *s, int kind, const char *text, size_t len,
                   enum MHD_Result *ret) {
  cd_persist *p = rq->srv->persist;
  if (!p) return 0;
  return commit_answer(rq, s, cd_persist_add(p, s, kind, text, len), ret);
}

/* Commits the study s spread over the fleet (its text, its n runs) before
 * its 202; as cd_http_commit. */
int cd_http_commit_spread(cd_req *rq, cd_sim *s, const char *text, size_t len,
                          const cd_db_job *runs, int n, const cd_db_blob *blobs, int nblob,
                          enum MHD_Result *ret) {
  cd_persist *p = rq->srv->persist;
  cd_db_job j;
  job_of(&j, s, CD_DB_STUDY, text, len);
  int rc = p->db->ops->study_add(p->db, &j, runs, n, blobs, nblob);
  if (rc == CD_DB_OK) {
    s->persist = 1;
    pthread_mutex_lock(&s->mu);
    s->remote = 1; /* its runs are claimed by whichever instance has a free worker */
    pthread_mutex_unlock(&s->mu);
  }
  return commit_answer(rq, s, rc, ret);
}

/* 0 when rc is CD_DB_OK, else the 507 (disk full) or 503 queued in *ret. */
static int commit_answer(cd_req *rq, cd_sim *s, int rc, enum MHD_Result *ret) {
  if (rc == CD_DB_OK) return 0;
  write_failed(rq->srv->persist, "accepting", s->id, rc);
  *ret = rc == CD_DB_FULL
             ? cd_http_problem(rq, 507, "insufficient-storage", "Insufficient Storage",
                               "the result store is full: the job was not accepted; retry "
                               "later",
                               NULL, NULL)
             : cd_http_problem(rq, 503, "store-unavailable", "Service Unavailable",
                               "the result store cannot take the job; retry later", NULL, NULL);
  return -1;
}
