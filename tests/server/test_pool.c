/* Worker pool with the real engine: every accepted job runs to its end,
 * also when the pool drains; a drained pool refuses new jobs. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cJSON.h>

#include "cdrender.h"
#include "cdserver.h"
#include "test.h"

/* Entry of the reference crane over t_end seconds. */
static cd_sim *reference_sim(double t_end) {
  cJSON *root = cJSON_Parse(cd_reference_spec_json());
  cJSON *sim = cJSON_GetObjectItem(root, "simulation");
  cJSON_ReplaceItemInObject(sim, "t_end", cJSON_CreateNumber(t_end));
  char *text = cJSON_PrintUnformatted(root);
  cJSON_Delete(root);
  cd_spec spec;
  cd_errors e;
  cd_errors_init(&e);
  cd_status st = cd_spec_parse(text, strlen(text), NULL, &spec, &e);
  free(text);
  cd_model *m = st == CD_OK ? cd_model_new(&spec, &e) : NULL;
  cd_errors_free(&e);
  if (!m) {
    if (st == CD_OK) cd_spec_free(&spec);
    return NULL;
  }
  return cd_sim_new(&spec, m);
}

TEST(pool_drain_runs_every_accepted_job) {
  cd_pool_opts o = {0, 0, 0, NULL};
  cd_pool *p = cd_pool_new(2, 8, &o, NULL);
  CHECK(p && cd_pool_workers(p) == 2 && cd_pool_capacity(p) == 8);
  cd_sim *s[6];
  for (int i = 0; i < 6; i++) {
    s[i] = reference_sim(0.1);
    CHECK(s[i] != NULL);
    if (s[i]) CHECK(cd_pool_submit(p, CD_JOB_SIMULATE, s[i], -1) == 0);
  }
  cd_pool_drain(p);
  long fin = 0;
  CHECK(cd_pool_accepted(p, &fin) == 6 && fin == 6);
  for (int i = 0; i < 6; i++) {
    if (!s[i]) continue;
    CHECK(s[i]->state == CD_SIM_DONE && s[i]->status == CD_OK);
    CHECK(atomic_load(&s[i]->progress) == 1.0);
    CHECK(s[i]->json && s[i]->json_len > 100);
    /* no CSV written by the run: made from the JSON when asked for, the
     * run's own CSV byte for byte, then kept */
    CHECK(s[i]->csv == NULL);
    size_t cl = 0, rl = 0;
    const char *csv = cd_sim_csv(s[i], &cl);
    char *run = cd_result_csv(s[i]->model, &s[i]->res, &rl);
    CHECK(csv && run && cl == rl && !memcmp(csv, run, rl));
    CHECK(cd_sim_csv(s[i], &rl) == csv && s[i]->csv == csv);
    free(run);
    cd_json_opts jo = {0, 1};
    size_t jl = 0;
    char *whole = cd_result_json(s[i]->model, &s[i]->res, &jo, &jl);
    CHECK(whole && jl == s[i]->json_len && !memcmp(whole, s[i]->json, jl));
    free(whole);
    CHECK(s[i]->res.n == 11); /* 0.1 s / 0.01 s + 1 samples */
    /* the job's reference is gone: only ours is left */
    CHECK(atomic_load(&s[i]->refs) == 1);
  }
  if (s[0]) CHECK(cd_pool_submit(p, CD_JOB_SIMULATE, s[0], -1) == -1);
  CHECK(cd_pool_queued(p) == 0 && cd_pool_running(p) == 0);
  cd_pool_free(p);
  for (int i = 0; i < 6; i++) cd_sim_unref(s[i]);
}

/* A waiter that counts its wake-ups. */
typedef struct {
  cd_waiter w;
  int woken;
} counter;

static void count_wake(cd_waiter *w) { ((counter *)w)->woken++; }

TEST(sim_notify_wakes_each_waiter_once) {
  cd_sim *s = reference_sim(0.05);
  CHECK(s != NULL);
  if (!s) return;
  counter a = {{NULL, count_wake}, 0}, b = {{NULL, count_wake}, 0}, c = {{NULL, count_wake}, 0};
  pthread_mutex_lock(&s->mu);
  cd_sim_wait_locked(s, &a.w);
  cd_sim_wait_locked(s, &b.w);
  cd_sim_wait_locked(s, &c.w);
  cd_sim_unwait_locked(s, &b.w); /* b left (its request ended) */
  pthread_mutex_unlock(&s->mu);
  cd_job_publish(s, cd_job_run(s, 0, NULL, NULL), 1);
  CHECK(s->state == CD_SIM_DONE);
  /* the first change (running) wakes and unlists them; a woken request
   * waits again if it must, so the second change (done) finds nobody */
  CHECK(a.woken == 1 && b.woken == 0 && c.woken == 1);
  CHECK(s->waiters == NULL);
  cd_sim_unref(s);
}

/* A run's end is not seen before it is published: cd_job_run leaves the
 * entry running (its result written, nobody woken for it); without a
 * durable store cd_persist_ended publishes it at once. */
TEST(job_run_publishes_nothing_until_its_end_is_published) {
  cd_sim *s = reference_sim(0.05);
  CHECK(s != NULL);
  if (!s) return;
  const cd_sim_state end = cd_job_run(s, 0, NULL, NULL);
  counter a = {{NULL, count_wake}, 0};
  pthread_mutex_lock(&s->mu);
  CHECK(end == CD_SIM_DONE && s->state == CD_SIM_RUNNING && s->json != NULL);
  cd_sim_wait_locked(s, &a.w);
  pthread_mutex_unlock(&s->mu);
  CHECK(a.woken == 0);
  CHECK(cd_persist_ended(NULL, s, end) == 1);
  CHECK(s->state == CD_SIM_DONE && atomic_load(&s->progress) == 1.0 && a.woken == 1);
  cd_sim_unref(s);
}

/* A waiter that checks, at each wake-up, that a run seen done owes or has
 * every picture (the POST that asked for them inline must wait for them,
 * not queue them again), and counts the wake-ups after the run's end. */
typedef struct {
  cd_waiter w;
  cd_sim *s;
  int done_seen, bad;
} owing;

static void check_owed(cd_waiter *w) {
  owing *o = (owing *)w;
  int n = 0;
  cd_render_names(&n);
  pthread_mutex_lock(&o->s->mu);
  if (o->s->state == CD_SIM_DONE) {
    o->done_seen++;
    for (int k = 0; k < n; k++) o->bad += !o->s->png[k].buf && !o->s->png[k].pending;
  }
  cd_sim_wait_locked(o->s, w); /* listen on */
  pthread_mutex_unlock(&o->s->mu);
}

/* All nine pictures asked for: queued for the pool once the run has its
 * result (while its worker writes the JSON), and the ones the queue has no
 * room for drawn by that worker; each drawn once, each the picture a
 * renderer of its own draws of the same run, none left owed. With a queue
 * of 1 (most drawn by the run's worker) and of 16 (all queued). */
TEST(pool_draws_every_picture_of_an_inline_run) {
  int n = 0;
  const char *const *names = cd_render_names(&n);
  cd_renderer *r = cd_render_new();
  CHECK(r != NULL);
  const int queues[2] = {1, 16};
  for (int qi = 0; r && qi < 2; qi++) {
    cd_pool_opts o = {0, 0, 0, NULL};
    cd_metrics *mt = cd_metrics_new();
    cd_pool *p = cd_pool_new(2, queues[qi], &o, mt);
    cd_sim *s = reference_sim(1.0);
    CHECK(p && s);
    if (!p || !s) {
      cd_pool_free(p);
      cd_sim_unref(s);
      cd_metrics_free(mt);
      continue;
    }
    s->render_all = 1;
    owing w = {{NULL, check_owed}, s, 0, 0};
    pthread_mutex_lock(&s->mu);
    cd_sim_wait_locked(s, &w.w);
    pthread_mutex_unlock(&s->mu);
    CHECK(cd_pool_submit(p, CD_JOB_SIMULATE, s, -1) == 0);
    cd_pool_drain(p); /* every job run, pictures included */
    pthread_mutex_lock(&s->mu);
    cd_sim_unwait_locked(s, &w.w);
    pthread_mutex_unlock(&s->mu);
    CHECK(s->state == CD_SIM_DONE);
    CHECK_MSG(w.done_seen > 0 && w.bad == 0, "queue %d: a done run owed no picture %d times",
              queues[qi], w.bad);
    size_t tl = 0; /* each picture drawn once: as many render jobs as pictures */
    char *text = cd_metrics_text(mt, 0, 0, 0, &tl), want[64];
    snprintf(want, sizeof want, "\ncranedyn_renders_total %d\n", n);
    CHECK_MSG(text && strstr(text, want), "queue %d: not %s", queues[qi], want + 1);
    free(text);
    for (int k = 0; k < n; k++) {
      unsigned char *png = NULL;
      size_t len = 0;
      CHECK(cd_render_png(r, s->model, &s->res, names[k], NULL, &png, &len) == 0);
      CHECK_MSG(s->png[k].buf && !s->png[k].pending && !s->png[k].failed && s->png[k].len == len &&
                    !memcmp(s->png[k].buf, png, len),
                "queue %d: %s not drawn, or not the picture of the run", queues[qi], names[k]);
      free(png);
    }
    cd_pool_free(p);
    cd_sim_unref(s);
    cd_metrics_free(mt);
  }
  cd_render_free(r);
}
