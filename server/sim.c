/* One simulation entry: reference counting, random ids, waiters. */
#include "cdserver.h"

#include <stdlib.h>
#include <string.h>
#include <sys/random.h>

/* Random 128-bit id from the kernel's CSPRNG as hex. */
int cd_random_id(char out[CD_ID_HEX + 1]) {
  unsigned char b[16];
  size_t got = 0;
  while (got < sizeof b) {
    ssize_t n = getrandom(b + got, sizeof b - got, 0);
    if (n <= 0) return -1;
    got += (size_t)n;
  }
  static const char hex[] = "0123456789abcdef";
  for (int i = 0; i < 16; i++) {
    out[2 * i] = hex[b[i] >> 4];
    out[2 * i + 1] = hex[b[i] & 15];
  }
  out[CD_ID_HEX] = 0;
  return 0;
}

/* New queued entry owning spec and model, one reference. */
cd_sim *cd_sim_new(cd_spec *spec, cd_model *model) {
  cd_sim *s = calloc(1, sizeof *s);
  if (!s) return NULL;
  if (cd_random_id(s->id) != 0) {
    free(s);
    return NULL;
  }
  atomic_init(&s->refs, 1);
  atomic_init(&s->progress, 0.0);
  pthread_mutex_init(&s->mu, NULL);
  pthread_mutex_init(&s->res_mu, NULL);
  s->state = CD_SIM_QUEUED;
  s->spec = *spec;
  memset(spec, 0, sizeof *spec);
  s->model = model;
  return s;
}

const char *cd_sim_state_name(cd_sim_state st) {
  static const char *const names[] = {"queued", "running", "done", "failed"};
  return st >= CD_SIM_QUEUED && st <= CD_SIM_FAILED ? names[st] : "unknown";
}

/* Takes a reference. */
void cd_sim_ref(cd_sim *s) { atomic_fetch_add(&s->refs, 1); }

/* Drops a reference; the last frees everything the entry owns. */
void cd_sim_unref(cd_sim *s) {
  if (!s || atomic_fetch_sub(&s->refs, 1) != 1) return;
  cd_result_free(&s->res);
  cd_model_free(s->model);
  cd_spec_free(&s->spec);
  free(s->json);
  free(s->csv);
  for (int i = 0; i < CD_SIM_MAX_IMAGES; i++) free(s->png[i].buf), free(s->png[i].b64);
  if (s->ext_free) s->ext_free(s->ext);
  if (s->media_free) s->media_free(s->media);
  pthread_mutex_destroy(&s->mu);
  pthread_mutex_destroy(&s->res_mu);
  free(s);
}

/* Runs the simulation again into s->res when it was loaded without it. */
int cd_sim_need_result(cd_sim *s, double max_wall) {
  pthread_mutex_lock(&s->res_mu);
  int rc = 0;
  if (s->res_missing) {
    cd_data *d = s->model ? cd_data_new(s->model) : NULL;
    cd_result r;
    memset(&r, 0, sizeof r);
    cd_run_opts o = {NULL, NULL, max_wall, 0};
    cd_status st = d ? cd_simulate(s->model, d, &r, &o) : CD_ENOMEM;
    cd_data_free(d);
    if (d && r.n == s->samples && (st == CD_OK || s->status != CD_OK)) {
      r.failure = s->res.failure; /* as stored (the same run: the same failure) */
      s->res = r;
      s->res_missing = 0;
    } else {
      cd_result_free(&r);
      rc = -1;
    }
  }
  pthread_mutex_unlock(&s->res_mu);
  return rc;
}

/* The CSV of an ended run, made from its result JSON the first time it is
 * asked for and kept with the entry (the same bytes as cd_result_csv of the
 * run: no run writes it, none is stored). NULL without a result or out of
 * memory. */
const char *cd_sim_csv(cd_sim *s, size_t *len) {
  pthread_mutex_lock(&s->mu);
  const char *csv = s->csv;
  *len = s->csv_len;
  pthread_mutex_unlock(&s->mu);
  if (csv || !s->json) return csv;
  size_t n = 0;
  char *made = cd_result_csv_of_json(s->model, s->json, s->json_len, &n);
  if (!made) return NULL;
  pthread_mutex_lock(&s->mu);
  if (!s->csv) { /* else another request made it meanwhile: the same bytes */
    s->csv = made, s->csv_len = n;
    made = NULL;
  }
  csv = s->csv;
  *len = s->csv_len;
  pthread_mutex_unlock(&s->mu);
  free(made);
  return csv;
}

/* Bytes of the entry's results, pictures and series. */
size_t cd_sim_bytes(cd_sim *s) {
  pthread_mutex_lock(&s->mu);
  size_t b = sizeof *s + s->json_len + s->csv_len;
  for (int i = 0; i < CD_SIM_MAX_IMAGES; i++) b += s->png[i].len + s->png[i].b64_len;
  const cd_result *r = &s->res;
  b += (size_t)r->n *
       (size_t)(1 + 2 * r->nfull + 3 * r->npoint + r->ndrive + 3 * r->nsde + CD_NENERGY) *
       sizeof(double);
  pthread_mutex_unlock(&s->mu);
  return b;
}

/* Adds w to the waiters; the caller holds s->mu. */
void cd_sim_wait_locked(cd_sim *s, cd_waiter *w) {
  w->next = s->waiters;
  s->waiters = w;
}

/* Removes w from the waiters if present; the caller holds s->mu. */
void cd_sim_unwait_locked(cd_sim *s, cd_waiter *w) {
  for (cd_waiter **p = &s->waiters; *p; p = &(*p)->next)
    if (*p == w) {
      *p = w->next;
      return;
    }
}

/* Wakes and unlists every waiter; they re-check the state themselves. */
void cd_sim_notify(cd_sim *s) {
  pthread_mutex_lock(&s->mu);
  cd_waiter *w = s->waiters;
  s->waiters = NULL;
  pthread_mutex_unlock(&s->mu);
  while (w) {
    cd_waiter *next = w->next; /* w may be gone once woken */
    w->wake(w);
    w = next;
  }
}
