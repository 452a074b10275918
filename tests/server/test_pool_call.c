/* Function jobs of the worker pool (cd_pool_call): every queued one runs,
 * on a worker thread, also when the pool drains; a full or closed queue
 * refuses them and leaves the argument with the caller. */
#include <pthread.h>
#include <stdatomic.h>
#include <unistd.h>

#include "cdserver.h"
#include "test.h"

typedef struct {
  atomic_int ran;
  atomic_int gate; /* the first job waits until this is 1 */
  pthread_t caller;
  atomic_int on_caller; /* a job that ran on the submitting thread */
} counter;

/* Job: counts itself; waits on the gate so the queue can be filled. */
static void count_job(void *arg, cd_renderer **r, const int size[2]) {
  (void)r, (void)size;
  counter *c = arg;
  while (!atomic_load(&c->gate)) usleep(1000);
  if (pthread_equal(pthread_self(), c->caller)) atomic_fetch_add(&c->on_caller, 1);
  atomic_fetch_add(&c->ran, 1);
}

TEST(pool_call_runs_every_queued_job_and_refuses_when_full) {
  cd_pool_opts o = {0, 64, 64, NULL};
  cd_pool *p = cd_pool_new(1, 3, &o, NULL);
  CHECK(p != NULL);
  if (!p) return;
  counter c;
  atomic_init(&c.ran, 0);
  atomic_init(&c.gate, 0);
  atomic_init(&c.on_caller, 0);
  c.caller = pthread_self();
  /* one job taken by the worker (blocked on the gate), three queued */
  int accepted = cd_pool_call(p, count_job, &c) == 0;
  /* wait for the states, not for a time (bounded at 60 s only so that a
   * broken pool fails instead of hanging) */
  for (int i = 0; i < 60000 && cd_pool_running(p) != 1; i++) usleep(1000);
  CHECK(cd_pool_running(p) == 1);
  for (int i = 0; i < 3; i++) accepted += cd_pool_call(p, count_job, &c) == 0;
  for (int i = 0; i < 60000 && cd_pool_queued(p) != 3; i++) usleep(1000);
  CHECK(cd_pool_queued(p) == 3);
  CHECK(cd_pool_call(p, count_job, &c) == -1); /* the ring of 3 is full */
  atomic_store(&c.gate, 1);
  cd_pool_drain(p);
  CHECK(accepted == 4);
  CHECK(atomic_load(&c.ran) == 4);
  CHECK(atomic_load(&c.on_caller) == 0);
  CHECK(cd_pool_call(p, count_job, &c) == -1); /* drained: closed */
  long fin = 0;
  CHECK(cd_pool_accepted(p, &fin) == 0 && fin == 0); /* not simulations */
  cd_pool_free(p);
}
