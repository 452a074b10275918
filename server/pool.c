/* Fixed pool of worker threads running simulation and render jobs from a
 * bounded queue. Each worker owns its renderer (one GL context a thread). */
#include "cdserver.h"
#include "trace.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef struct {
  cd_job_kind kind;
  cd_sim *sim;
  int image;
  cd_job_fn fn; /* a function job when set (sim is then NULL) */
  void *arg;
  int then; /* a render job's second picture, drawn right after image (-1: none) */
} job;

struct cd_pool {
  pthread_mutex_t mu;
  pthread_cond_t more; /* a job was queued, or closing */
  int nworker;
  pthread_t *thread;
  job *ring; /* (cap) queued jobs */
  int cap, head, count;
  int running;
  int closing;
  long accepted, finished; /* simulation jobs */
  cd_pool_opts opts;
  cd_metrics *metrics;
};

/* Engine progress hook: publishes the fraction; never cancels. */
static int on_progress(void *ctx, double f) {
  cd_sim *s = ctx;
  if (f > atomic_load(&s->progress)) atomic_store(&s->progress, f);
  return 0;
}

/* Renders image k of s with the worker's renderer (created on first use). */
void cd_job_render(cd_sim *s, cd_renderer **r, int k, const int size[2]) {
  int n = 0;
  const char *const *names = cd_render_names(&n);
  unsigned char *png = NULL;
  size_t len = 0;
  int rc = -3;
  double t0 = cd_clock_s();
  CD_TRACE_BEGIN(tr);
  /* a picture of a job past its wall time is not drawn */
  const double end = atomic_load(&s->deadline);
  int late = end > 0 && t0 >= end;
  if (!late && !*r) *r = cd_render_new();
  if (!late && *r && k >= 0 && k < n && cd_sim_need_result(s, 0) == 0) {
    cd_render_opts o = {size[0], size[1], NULL};
    rc = cd_render_png(*r, s->model, &s->res, names[k], &o, &png, &len);
  }
  /* the inline answer's text, made here: the workers encode in parallel
   * what the answering thread would encode one picture after the other */
  size_t blen = 0;
  char *b64 = rc == 0 && png && s->render_all ? cd_base64_json(png, len, &blen) : NULL;
  double dt = cd_clock_s() - t0;
  CD_TRACE_END(tr, s->id, k >= 0 && k < n ? names[k] : "?");
  pthread_mutex_lock(&s->mu);
  if (rc == 0 && png) {
    s->png[k].buf = png;
    s->png[k].len = len;
    free(s->png[k].b64);
    s->png[k].b64 = b64;
    s->png[k].b64_len = b64 ? blen : 0;
  } else {
    free(png);
    s->png[k].failed = 1;
  }
  s->png[k].pending = 0;
  s->render_s += dt;
  pthread_mutex_unlock(&s->mu);
}

/* Runs the simulation of s and writes its JSON (the CSV is made from it
 * when asked for: cd_sim_csv); returns the state its end is to publish
 * (done or failed), which cd_job_publish does: nobody sees the run as
 * ended before that. ready (may be NULL) is called with ctx once the run
 * has its result, before the JSON is written, if the run succeeded and all
 * its pictures are asked for: the pool queues them there, so that idle
 * workers draw while this one writes. */
cd_sim_state cd_job_run(cd_sim *s, double max_wall, void (*ready)(void *ctx, cd_sim *s),
                        void *ctx) {
  pthread_mutex_lock(&s->mu);
  s->state = CD_SIM_RUNNING;
  pthread_mutex_unlock(&s->mu);
  cd_sim_notify(s);

  double t0 = cd_clock_s();
  /* the limit is the whole job's: the engine gets what the writers (at a
   * conservative 100 MB/s of estimated text) leave of it */
  double engine_wall = max_wall;
  if (max_wall > 0) {
    atomic_store(&s->deadline, t0 + max_wall);
    double write_s = (cd_result_estimate(&s->spec) - cd_result_series_bytes(&s->spec)) / 100e6;
    engine_wall = max_wall - (write_s < max_wall / 2 ? write_s : max_wall / 2);
  }
  CD_TRACE_BEGIN(tr_engine);
  cd_data *d = cd_data_new(s->model);
  cd_status st;
  if (d) {
    cd_run_opts o = {on_progress, s, engine_wall, 0};
    st = cd_simulate(s->model, d, &s->res, &o);
    cd_data_free(d);
  } else {
    st = CD_ENOMEM;
    s->res.failure.status = CD_ENOMEM;
    snprintf(s->res.failure.message, sizeof s->res.failure.message, "out of memory");
  }
  double t1 = cd_clock_s();
  CD_TRACE_END(tr_engine, s->id, "engine");
  if (st == CD_OK && s->render_all && ready) ready(ctx, s);
  CD_TRACE_BEGIN(tr_json);
  cd_json_opts jo = {0, 1};
  s->json = cd_result_json(s->model, &s->res, &jo, &s->json_len);
  double t2 = cd_clock_s();
  CD_TRACE_END(tr_json, s->id, "json");
  if (st == CD_OK && max_wall > 0 && cd_clock_s() > atomic_load(&s->deadline)) {
    st = CD_ELIMIT; /* the writers took the job over its wall time */
    s->res.failure.status = CD_ELIMIT;
    s->res.failure.t = s->spec.t_end;
    snprintf(s->res.failure.message, sizeof s->res.failure.message,
             "writing the result took the job over --max-wall (%.2f s)", cd_clock_s() - t0);
  }
  s->status = st;
  s->samples = s->res.n;
  s->engine_s = t1 - t0;
  s->json_s = t2 - t1;
  if (st == CD_OK && !s->json) {
    s->status = CD_ENOMEM;
    snprintf(s->res.failure.message, sizeof s->res.failure.message,
             "result writer ran out of memory");
  }
  return st == CD_OK && s->json ? CD_SIM_DONE : CD_SIM_FAILED;
}

/* Marks every picture of s not drawn yet (nor failed) owed, so that a
 * request for one waits for it instead of queuing it again (s->mu held). */
static void owe_locked(cd_sim *s) {
  int n = 0;
  cd_render_names(&n);
  for (int k = 0; k < n && k < CD_SIM_MAX_IMAGES; k++)
    s->png[k].pending = !s->png[k].buf && !s->png[k].failed;
}

/* Publishes the end of the run of s (state st, of cd_job_run) and wakes
 * the waiters; with owe_pictures every picture is first marked owed when
 * all are asked for (the caller draws them). */
void cd_job_publish(cd_sim *s, cd_sim_state st, int owe_pictures) {
  pthread_mutex_lock(&s->mu);
  s->state = st;
  s->ending = 0;
  if (st == CD_SIM_DONE) atomic_store(&s->progress, 1.0);
  /* the pictures are owed before anyone can see the run as done, so that a
   * request for one waits for it instead of queuing it again */
  if (st == CD_SIM_DONE && s->render_all && owe_pictures) owe_locked(s);
  pthread_mutex_unlock(&s->mu);
  cd_sim_notify(s);
}

static int submit_render(cd_pool *p, cd_sim *s, int k, int then);

/* Draws picture k of s with the worker's renderer, counts it, keeps it
 * and wakes the waiters. */
static void draw_one(cd_pool *p, cd_sim *s, cd_renderer **r, int k, const int size[2]) {
  double t0 = cd_clock_s();
  cd_job_render(s, r, k, size);
  if (p->metrics) cd_metrics_render(p->metrics, cd_clock_s() - t0);
  cd_persist_png(p->opts.persist, s, k);
  cd_sim_notify(s);
}

/* Index of picture `name` (-1 if none). */
static int image_index(const char *name) {
  int n = 0;
  const char *const *names = cd_render_names(&n);
  for (int k = 0; k < n && k < CD_SIM_MAX_IMAGES; k++)
    if (!strcmp(names[k], name)) return k;
  return -1;
}

/* cd_job_run's ready hook's context: the pool, and the pictures of
 * the run that the queue had no room for (the worker that ran it draws
 * them after writing its JSON). */
typedef struct {
  cd_pool *pool;
  int n, k[CD_SIM_MAX_IMAGES];
} owed;

/* Queues every picture of s, the run's result just made (cd_job_run's
 * ready hook, ctx an owed): each is marked owed first, so that a request
 * for one waits for it instead of queuing it again, and the POST waits for
 * them all. Idle workers start on them while the run's worker writes the
 * JSON, then it takes the queue's next jobs too. The longest first, so that
 * no worker is left with a long picture while the others idle: the 3D
 * pictures (~20-30 ms of CPU each, with llvmpipe's) before the charts
 * (~7-15 ms), `supports` the longest chart. `final` and `configurations`
 * are one job: drawn one after the other by one renderer, the second
 * reuses the first's solids (render/README.md). */
static void owe_pictures(void *ctx, cd_sim *s) {
  static const char *const order[] = {"final", "trajectory", "initial", "supports",
                                      "base",  "z",          "drives",  "profiles"};
  owed *o = ctx;
  int n = 0, done[CD_SIM_MAX_IMAGES] = {0};
  cd_render_names(&n);
  if (n > CD_SIM_MAX_IMAGES) n = CD_SIM_MAX_IMAGES;
  pthread_mutex_lock(&s->mu);
  owe_locked(s);
  pthread_mutex_unlock(&s->mu);
  const int fin = image_index("final"), conf = image_index("configurations");
  const int norder = (int)(sizeof order / sizeof order[0]);
  for (int i = 0; i < norder + n; i++) { /* the order's names, then any other in names' order */
    const int k = i < norder ? image_index(order[i]) : i - norder;
    if (k < 0 || done[k] || (k == conf && fin >= 0)) continue;
    const int then = k == fin ? conf : -1;
    done[k] = 1;
    if (then >= 0) done[then] = 1;
    if (submit_render(o->pool, s, k, then) == 0) continue;
    o->k[o->n++] = k;
    if (then >= 0) o->k[o->n++] = then;
  }
}

/* Worker: takes jobs until the pool closes and the queue is empty. */
static void *worker(void *arg) {
  cd_pool *p = arg;
  cd_renderer *r = NULL;
  int size[2] = {p->opts.render_width, p->opts.render_height};
  pthread_mutex_lock(&p->mu);
  for (;;) {
    while (p->count == 0 && !p->closing) pthread_cond_wait(&p->more, &p->mu);
    if (p->count == 0) break;
    job j = p->ring[p->head];
    p->head = (p->head + 1) % p->cap;
    p->count--;
    p->running++;
    pthread_mutex_unlock(&p->mu);
    if (j.fn) {
      j.fn(j.arg, &r, size);
    } else if (j.kind == CD_JOB_SIMULATE) {
      cd_persist_started(p->opts.persist, j.sim);
      /* the pictures are queued as soon as the run has its result, before
       * its JSON is written (owe_pictures), unless the store is shared: there
       * a fenced end drops this run's result (cd_persist_ended), so nothing
       * may read it before its end is published */
      owed left = {p, 0, {0}};
      const int early = !cd_persist_shared(p->opts.persist);
      const cd_sim_state end =
          cd_job_run(j.sim, p->opts.max_wall, early ? owe_pictures : NULL, &left);
      /* published at once in memory; a durable job once its end is
       * committed, or replaced by the store's (cd_persist_ended) */
      const int published = cd_persist_ended(p->opts.persist, j.sim, end);
      if (p->metrics)
        cd_metrics_simulation(p->metrics, end == CD_SIM_DONE, j.sim->engine_s, j.sim->json_s);
      if (p->metrics && j.sim->status == CD_ENOMEM) cd_metrics_oom(p->metrics, 1);
      if (!early && published && end == CD_SIM_DONE && j.sim->render_all)
        owe_pictures(&left, j.sim);
      for (int i = 0; i < left.n; i++) draw_one(p, j.sim, &r, left.k[i], size);
    } else {
      draw_one(p, j.sim, &r, j.image, size);
      if (j.then >= 0) draw_one(p, j.sim, &r, j.then, size);
    }
    cd_sim_unref(j.sim);
    pthread_mutex_lock(&p->mu);
    p->running--;
    if (j.kind == CD_JOB_SIMULATE) p->finished++;
  }
  pthread_mutex_unlock(&p->mu);
  if (r) cd_render_free(r);
  return NULL;
}

/* Pool of workers threads with room for queue pending jobs. */
cd_pool *cd_pool_new(int workers, int queue, const cd_pool_opts *o, cd_metrics *metrics) {
  cd_pool *p = calloc(1, sizeof *p);
  if (!p) return NULL;
  p->cap = queue > 0 ? queue : 1;
  p->ring = calloc((size_t)p->cap, sizeof *p->ring);
  p->thread = calloc((size_t)(workers > 0 ? workers : 1), sizeof *p->thread);
  if (!p->ring || !p->thread) {
    free(p->ring);
    free(p->thread);
    free(p);
    return NULL;
  }
  p->opts = *o;
  p->metrics = metrics;
  pthread_mutex_init(&p->mu, NULL);
  pthread_cond_init(&p->more, NULL);
  for (int i = 0; i < (workers > 0 ? workers : 1); i++) {
    if (pthread_create(&p->thread[i], NULL, worker, p) != 0) break;
    p->nworker++;
  }
  if (p->nworker == 0) {
    cd_pool_free(p);
    return NULL;
  }
  return p;
}

/* Queues a render job of an owed picture (its pending flag already set);
 * unlike cd_pool_submit, it is accepted while the pool drains, since the
 * workers run the queue dry before they stop. */
static int submit_render(cd_pool *p, cd_sim *s, int k, int then) {
  pthread_mutex_lock(&p->mu);
  if (p->count >= p->cap) {
    pthread_mutex_unlock(&p->mu);
    return -1;
  }
  cd_sim_ref(s);
  p->ring[(p->head + p->count) % p->cap] = (job){CD_JOB_RENDER, s, k, NULL, NULL, then};
  p->count++;
  pthread_cond_signal(&p->more);
  pthread_mutex_unlock(&p->mu);
  return 0;
}

/* Queues a job; refuses it when the queue is full or the pool closing. */
int cd_pool_submit(cd_pool *p, cd_job_kind kind, cd_sim *s, int image) {
  pthread_mutex_lock(&p->mu);
  if (p->closing || p->count >= p->cap) {
    pthread_mutex_unlock(&p->mu);
    return -1;
  }
  cd_sim_ref(s);
  p->ring[(p->head + p->count) % p->cap] = (job){kind, s, image, NULL, NULL, -1};
  p->count++;
  if (kind == CD_JOB_SIMULATE) p->accepted++;
  pthread_cond_signal(&p->more);
  pthread_mutex_unlock(&p->mu);
  return 0;
}

/* Queues a function job; refused like cd_pool_submit. */
int cd_pool_call(cd_pool *p, cd_job_fn fn, void *arg) {
  pthread_mutex_lock(&p->mu);
  if (p->closing || p->count >= p->cap) {
    pthread_mutex_unlock(&p->mu);
    return -1;
  }
  p->ring[(p->head + p->count) % p->cap] = (job){CD_JOB_RENDER, NULL, -1, fn, arg, -1};
  p->count++;
  pthread_cond_signal(&p->more);
  pthread_mutex_unlock(&p->mu);
  return 0;
}

/* Reads one counter under the lock. */
static int read_locked(cd_pool *p, const int *field) {
  pthread_mutex_lock(&p->mu);
  int v = *field;
  pthread_mutex_unlock(&p->mu);
  return v;
}

/* Jobs waiting in the queue. */
int cd_pool_queued(cd_pool *p) { return read_locked(p, &p->count); }
/* Jobs being run. */
int cd_pool_running(cd_pool *p) { return read_locked(p, &p->running); }
/* Worker threads. */
int cd_pool_workers(cd_pool *p) { return p->nworker; }
/* Room of the queue. */
int cd_pool_capacity(cd_pool *p) { return p->cap; }
/* Is it draining? */
int cd_pool_closing(cd_pool *p) { return read_locked(p, &p->closing); }

/* Simulation jobs accepted and finished. */
long cd_pool_accepted(cd_pool *p, long *finished) {
  pthread_mutex_lock(&p->mu);
  long a = p->accepted;
  if (finished) *finished = p->finished;
  pthread_mutex_unlock(&p->mu);
  return a;
}

/* Closes the queue, lets the workers finish it and joins them. */
void cd_pool_drain(cd_pool *p) {
  pthread_mutex_lock(&p->mu);
  int was = p->closing;
  p->closing = 1;
  pthread_cond_broadcast(&p->more);
  pthread_mutex_unlock(&p->mu);
  if (was) return;
  for (int i = 0; i < p->nworker; i++) pthread_join(p->thread[i], NULL);
}

/* Drains and frees the pool. */
void cd_pool_free(cd_pool *p) {
  if (!p) return;
  cd_pool_drain(p);
  pthread_cond_destroy(&p->more);
  pthread_mutex_destroy(&p->mu);
  free(p->ring);
  free(p->thread);
  free(p);
}
