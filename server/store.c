/* Bounded result store: hash by id, least recently used out, bounded in
 * entries and in bytes. With the durable store it is only a cache. */
#include "cdserver.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

struct cd_store {
  pthread_mutex_t mu;
  int capacity, count;
  size_t max_bytes, bytes; /* bytes: of every entry, as of the last put or trim */
  size_t nbucket;          /* power of two */
  cd_sim **bucket;
  cd_sim *head, *tail; /* most recently used first */
};

/* Bucket of an id: its first 16 hex digits are already uniform. */
static size_t bucket_of(const cd_store *st, const char *id) {
  uint64_t h = 0;
  for (int i = 0; i < 16 && id[i]; i++)
    h = h * 16 + (uint64_t)(id[i] <= '9' ? id[i] - '0' : id[i] - 'a' + 10);
  return (size_t)(h & (st->nbucket - 1));
}

/* Store for at most capacity entries and max_bytes bytes. */
cd_store *cd_store_new(int capacity, size_t max_bytes) {
  cd_store *st = calloc(1, sizeof *st);
  if (!st) return NULL;
  st->capacity = capacity > 0 ? capacity : 1;
  st->max_bytes = max_bytes;
  st->nbucket = 16;
  while (st->nbucket < (size_t)st->capacity * 2 && st->nbucket < ((size_t)1 << 16))
    st->nbucket *= 2;
  st->bucket = calloc(st->nbucket, sizeof(cd_sim *)); /* the same size, clear to the linter */
  if (!st->bucket) {
    free(st);
    return NULL;
  }
  pthread_mutex_init(&st->mu, NULL);
  return st;
}

/* Unlinks s from list and bucket (lock held). */
static void unlink_locked(cd_store *st, cd_sim *s) {
  if (s->lru_prev)
    s->lru_prev->lru_next = s->lru_next;
  else
    st->head = s->lru_next;
  if (s->lru_next)
    s->lru_next->lru_prev = s->lru_prev;
  else
    st->tail = s->lru_prev;
  s->lru_prev = s->lru_next = NULL;
  for (cd_sim **p = &st->bucket[bucket_of(st, s->id)]; *p; p = &(*p)->hnext)
    if (*p == s) {
      *p = s->hnext;
      break;
    }
  s->hnext = NULL;
  st->count--;
}

/* Puts s at the front of the list (lock held). */
static void push_front_locked(cd_store *st, cd_sim *s) {
  s->lru_prev = NULL;
  s->lru_next = st->head;
  if (st->head) st->head->lru_prev = s;
  st->head = s;
  if (!st->tail) st->tail = s;
}

/* Frees the store and drops its references. */
void cd_store_free(cd_store *st) {
  if (!st) return;
  cd_sim *s = st->head;
  while (s) {
    cd_sim *n = s->lru_next;
    cd_sim_unref(s);
    s = n;
  }
  pthread_mutex_destroy(&st->mu);
  free(st->bucket);
  free(st);
}

/* Is s finished (safe to evict)? Queued and running ones are kept: their
 * number is bounded by the pool's workers plus queue. */
static int finished(cd_sim *s) {
  pthread_mutex_lock(&s->mu);
  int f = s->state == CD_SIM_DONE || s->state == CD_SIM_FAILED;
  pthread_mutex_unlock(&s->mu);
  return f;
}

/* Evicts the least recently used finished entries while over a bound
 * (lock held); at most max of them go to out. */
static int evict_locked(cd_store *st, const cd_sim *keep, cd_sim **out, int max) {
  int nev = 0;
  if (st->max_bytes) {
    st->bytes = 0;
    for (cd_sim *v = st->head; v; v = v->lru_next) st->bytes += cd_sim_bytes(v);
  }
  cd_sim *prev;
  for (cd_sim *v = st->tail; v && nev < max; v = prev) {
    if (st->count <= st->capacity && !(st->max_bytes && st->bytes > st->max_bytes)) break;
    prev = v->lru_prev;
    if (v != keep && finished(v)) {
      if (st->max_bytes) st->bytes -= cd_sim_bytes(v);
      unlink_locked(st, v);
      out[nev++] = v;
    }
  }
  return nev;
}

/* Lists s and evicts the least recently used finished entries over the bounds. */
void cd_store_put(cd_store *st, cd_sim *s) {
  cd_sim *evicted[8];
  cd_sim_ref(s);
  pthread_mutex_lock(&st->mu);
  push_front_locked(st, s);
  size_t b = bucket_of(st, s->id);
  s->hnext = st->bucket[b];
  st->bucket[b] = s;
  st->count++;
  int nev = evict_locked(st, s, evicted, 8);
  pthread_mutex_unlock(&st->mu);
  for (int i = 0; i < nev; i++) cd_sim_unref(evicted[i]);
}

/* Evicts what is over the bounds now. */
void cd_store_trim(cd_store *st) {
  cd_sim *evicted[8];
  int nev;
  do {
    pthread_mutex_lock(&st->mu);
    nev = evict_locked(st, NULL, evicted, 8);
    pthread_mutex_unlock(&st->mu);
    for (int i = 0; i < nev; i++) cd_sim_unref(evicted[i]);
  } while (nev == 8);
}

/* Bytes of the entries as last counted. */
size_t cd_store_bytes(cd_store *st) {
  pthread_mutex_lock(&st->mu);
  size_t b = st->bytes;
  pthread_mutex_unlock(&st->mu);
  return b;
}

/* Looks id up, marks it recently used and returns it with a reference. */
cd_sim *cd_store_get(cd_store *st, const char *id) {
  if (strlen(id) != CD_ID_HEX) return NULL;
  for (int i = 0; i < CD_ID_HEX; i++)
    if (!((id[i] >= '0' && id[i] <= '9') || (id[i] >= 'a' && id[i] <= 'f'))) return NULL;
  pthread_mutex_lock(&st->mu);
  cd_sim *s = st->bucket[bucket_of(st, id)];
  while (s && memcmp(s->id, id, CD_ID_HEX) != 0) s = s->hnext;
  if (s) {
    if (st->head != s) {
      /* move to front without touching the bucket chain */
      if (s->lru_prev) s->lru_prev->lru_next = s->lru_next;
      if (s->lru_next)
        s->lru_next->lru_prev = s->lru_prev;
      else
        st->tail = s->lru_prev;
      push_front_locked(st, s);
    }
    cd_sim_ref(s);
  }
  pthread_mutex_unlock(&st->mu);
  return s;
}

/* Unlists s if it is listed. */
void cd_store_remove(cd_store *st, cd_sim *s) {
  int found = 0;
  pthread_mutex_lock(&st->mu);
  for (cd_sim *v = st->bucket[bucket_of(st, s->id)]; v; v = v->hnext)
    if (v == s) found = 1;
  if (found) unlink_locked(st, s);
  pthread_mutex_unlock(&st->mu);
  if (found) cd_sim_unref(s);
}

int cd_store_select(cd_store *st, int (*want)(cd_sim *s), cd_sim ***out) {
  *out = NULL;
  pthread_mutex_lock(&st->mu);
  cd_sim **v = st->count ? malloc((size_t)st->count * sizeof(cd_sim *)) : NULL;
  int n = 0;
  for (cd_sim *s = st->head; v && s; s = s->lru_next)
    if (want(s)) {
      cd_sim_ref(s);
      v[n++] = s;
    }
  pthread_mutex_unlock(&st->mu);
  *out = v;
  return n;
}

/* Entries listed now. */
int cd_store_count(cd_store *st) {
  pthread_mutex_lock(&st->mu);
  int n = st->count;
  pthread_mutex_unlock(&st->mu);
  return n;
}
