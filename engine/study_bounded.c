/* A study's runs in bounded memory (cd_study_runs, see cranedyn.h).
 *
 * Every run ends in a slot that keeps what the comparison and the report
 * need: status, message, the result without series (its JSON text and its
 * cd_result struct, series freed), the spec hash and, for a variant, its
 * deviation from the rigid twin. The deviation needs both series at once:
 * whichever of a variant and its twin ends second computes it (a variant
 * that ends first waits "parked" with its series). A twin keeps its series
 * until every variant of it has been compared. Runs start twin by twin
 * (each twin just before its variants), so few twins and parked variants
 * are alive at a time. The first keep variants that ran to the end (by
 * index) keep series and model for the overlaid charts: a small sorted set
 * where a later better candidate pushes out the highest index. */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cranedyn.h"

typedef struct {
  cd_model *m;
  cd_result r;
  cd_status status;
  int ran;       /* r holds a run (maybe failed) */
  char *message; /* malloc'd when there is one (most runs have none) */
  char *summary; /* result without series */
  char hash[65];
  char *devjson;
  size_t held; /* bytes of series it holds (mu) */
  double dev;
  double *devp;
  int done;        /* (mu) */
  int pending;     /* twin: its variants not yet compared (mu) */
  int parked;      /* twin: head of its parked variants + 1, 0 = none (mu) */
  int next_parked; /* variant: next in its twin's list + 1 (mu) */
} slot;

struct cd_study_runs {
  const cd_study *st;
  cd_run_opts opts;
  int nv, n, keep;
  pthread_mutex_t mu;
  slot *slot;
  int *order;
  int *kept; /* (keep) sorted variant indices holding their series (mu) */
  int nkept;
  size_t held; /* bytes of series held by all runs (mu) */
  cd_study_item *items;
};

cd_study_runs *cd_study_runs_new(const cd_study *st, int keep_series, const cd_run_opts *o) {
  cd_study_runs *rs = calloc(1, sizeof *rs);
  if (!rs) return NULL;
  rs->st = st;
  if (o) rs->opts = *o;
  rs->nv = st->nvariant;
  rs->n = st->nvariant + st->ntwin;
  rs->keep = keep_series > 0 ? keep_series : 0;
  const size_t n1 = (size_t)(rs->n ? rs->n : 1);
  rs->slot = calloc(n1, sizeof *rs->slot);
  rs->order = calloc(n1, sizeof *rs->order);
  rs->kept = calloc((size_t)rs->keep + 1, sizeof *rs->kept);
  rs->items = calloc(n1, sizeof *rs->items);
  if (!rs->slot || !rs->order || !rs->kept || !rs->items) {
    free(rs->slot);
    free(rs->order);
    free(rs->kept);
    free(rs->items);
    free(rs);
    return NULL;
  }
  pthread_mutex_init(&rs->mu, NULL);
  /* the order: each twin, then its variants; then the rigid variants.
   * first[t] counts, then places, the variants of twin t */
  int *first = calloc((size_t)st->ntwin + 1, sizeof *first);
  if (!first) {
    cd_study_runs_free(rs);
    return NULL;
  }
  for (int i = 0; i < rs->nv; i++)
    if (st->v[i].twin >= 0) first[st->v[i].twin]++;
  int k = 0;
  for (int t = 0; t < st->ntwin; t++) {
    rs->slot[rs->nv + t].pending = first[t];
    const int start = k + 1;
    rs->order[k] = rs->nv + t;
    k += 1 + first[t];
    first[t] = start;
  }
  for (int i = 0; i < rs->nv; i++)
    if (st->v[i].twin >= 0)
      rs->order[first[st->v[i].twin]++] = i;
    else
      rs->order[k++] = i;
  free(first);
  return rs;
}

void cd_study_runs_free(cd_study_runs *rs) {
  if (!rs) return;
  for (int i = 0; i < rs->n; i++) {
    slot *s = &rs->slot[i];
    cd_result_free(&s->r);
    cd_model_free(s->m);
    free(s->summary);
    free(s->message);
    free(s->devjson);
    free(s->devp);
  }
  pthread_mutex_destroy(&rs->mu);
  free(rs->slot);
  free(rs->order);
  free(rs->kept);
  free(rs->items);
  free(rs);
}

int cd_study_runs_count(const cd_study_runs *rs) { return rs->n; }
int cd_study_runs_order(const cd_study_runs *rs, int k) { return rs->order[k]; }

/* The slot's message: a copy of text, none when it is empty (or out of
 * memory: the status still says what happened). */
static void set_message(slot *s, const char *text) {
  free(s->message);
  s->message = text && *text ? strdup(text) : NULL;
}

/* Compiles and runs run i (cd_study_run_item) into *m, *r, *ran (r holds
 * a run, maybe failed) and message; returns the item's status. */
static cd_status compile_run(const cd_study_runs *rs, int i, const cd_run_opts *o, cd_model **m,
                             cd_result *r, int *ran, char *message, size_t msize) {
  cd_study_run run;
  cd_study_run_item(rs->st, i, o ? o : &rs->opts, &run);
  *m = run.m;
  *r = run.r; /* the series move over */
  *ran = run.item.r != NULL;
  snprintf(message, msize, "%s", run.message);
  return run.item.status;
}

/* Drops the series and model of slot i; the rest of its result (summary,
 * counts) stays until cd_study_runs_free. */
static void drop(cd_study_runs *rs, int i) {
  slot *s = &rs->slot[i];
  pthread_mutex_lock(&rs->mu);
  rs->held -= s->held;
  s->held = 0;
  pthread_mutex_unlock(&rs->mu);
  cd_result_free_series(&s->r);
  cd_model_free(s->m);
  s->m = NULL;
}

/* Bytes of the series of a result (its samples x every series). */
static size_t series_bytes(const cd_result *r) {
  const size_t per = 1 + 2 * (size_t)r->nfull + 3 * (size_t)r->npoint + (size_t)r->ndrive +
                     3 * (size_t)r->nsde + CD_NENERGY;
  return (size_t)r->n * per * sizeof(double);
}

size_t cd_study_runs_held_bytes(cd_study_runs *rs) {
  pthread_mutex_lock(&rs->mu);
  const size_t b = rs->held;
  pthread_mutex_unlock(&rs->mu);
  return b;
}

/* Deviation of variant v from twin t (both with series); the text names
 * v's points. */
static void compare(cd_study_runs *rs, int v, int t) {
  slot *a = &rs->slot[v], *b = &rs->slot[t];
  if (!a->m || a->r.n == 0 || b->r.n == 0) return;
  const int np = a->r.npoint;
  double *per = calloc((size_t)(np ? np : 1), sizeof *per);
  if (!per) return;
  const double all = cd_result_deviation(&a->r, &b->r, per);
  char *text = NULL;
  if (all >= 0) text = cd_study_deviation_json(cd_model_spec(a->m), per, np, all);
  if (!text) {
    free(per);
    return;
  }
  a->devjson = text;
  a->dev = all;
  a->devp = per;
}

/* After variant v is compared (or cannot be): keeps its series if it is
 * among the first that ran, else drops them; the caller holds mu. Returns
 * the variant whose series to drop (-1 none). */
static int settle_locked(cd_study_runs *rs, int v) {
  slot *s = &rs->slot[v];
  const int ok = s->m && s->r.n > 0 && s->status == CD_OK;
  if (!ok || rs->keep == 0) return v;
  if (rs->nkept == rs->keep && v > rs->kept[rs->nkept - 1]) return v;
  int k = rs->nkept;
  while (k > 0 && rs->kept[k - 1] > v) {
    rs->kept[k] = rs->kept[k - 1];
    k--;
  }
  rs->kept[k] = v;
  if (rs->nkept < rs->keep) {
    rs->nkept++;
    return -1;
  }
  return rs->kept[rs->keep]; /* pushed out */
}

/* Variant v is finished with its twin t (compared or not): settles v and
 * counts it off t, dropping t's series after its last variant. */
static void finish_variant(cd_study_runs *rs, int v, int t) {
  pthread_mutex_lock(&rs->mu);
  const int out = settle_locked(rs, v);
  int drop_twin = 0;
  if (t >= 0) drop_twin = --rs->slot[t].pending == 0 && rs->slot[t].done;
  pthread_mutex_unlock(&rs->mu);
  if (out >= 0) drop(rs, out);
  if (drop_twin) drop(rs, t);
}

/* Run i has ended (run or skipped): its deviation and what it frees. */
static void reduce(cd_study_runs *rs, int i, cd_status st);

cd_status cd_study_runs_run(cd_study_runs *rs, int i) {
  return cd_study_runs_run_with(rs, i, NULL);
}

cd_status cd_study_runs_run_with(cd_study_runs *rs, int i, const cd_run_opts *o) {
  slot *s = &rs->slot[i];
  char message[400];
  const cd_status st = compile_run(rs, i, o, &s->m, &s->r, &s->ran, message, sizeof message);
  set_message(s, message);
  s->status = st;
  pthread_mutex_lock(&rs->mu);
  s->held = series_bytes(&s->r);
  rs->held += s->held;
  pthread_mutex_unlock(&rs->mu);
  if (s->m) {
    snprintf(s->hash, sizeof s->hash, "%s", cd_model_spec(s->m)->hash_hex);
    if (s->ran) {
      cd_json_opts jo = {0, 0};
      s->summary = cd_result_json(s->m, &s->r, &jo, NULL);
    }
  }
  reduce(rs, i, st);
  return st;
}

cd_status cd_study_runs_skip(cd_study_runs *rs, int i, cd_status status, const char *message) {
  slot *s = &rs->slot[i];
  s->status = status;
  set_message(s, message);
  reduce(rs, i, status);
  return status;
}

static void reduce(cd_study_runs *rs, int i, cd_status st) {
  slot *s = &rs->slot[i];
  if (i < rs->nv) {
    const int t = rs->st->v[i].twin >= 0 ? rs->nv + rs->st->v[i].twin : -1;
    int now = 1;
    if (t >= 0) {
      pthread_mutex_lock(&rs->mu);
      s->done = 1;
      if (!rs->slot[t].done && st == CD_OK) { /* park until the twin ends */
        s->next_parked = rs->slot[t].parked;
        rs->slot[t].parked = i + 1;
        now = 0;
      }
      pthread_mutex_unlock(&rs->mu);
      if (now && st == CD_OK) compare(rs, i, t);
    }
    if (now) finish_variant(rs, i, t);
  } else {
    pthread_mutex_lock(&rs->mu);
    s->done = 1;
    int list = s->parked;
    s->parked = 0;
    const int unused = s->pending == 0;
    pthread_mutex_unlock(&rs->mu);
    /* the parked variants cannot change any more: only this run sees them */
    while (list) {
      const int v = list - 1;
      list = rs->slot[v].next_parked;
      compare(rs, v, i);
      finish_variant(rs, v, i);
    }
    if (unused) drop(rs, i);
  }
}

const cd_study_item *cd_study_runs_items(cd_study_runs *rs) {
  for (int i = 0; i < rs->n; i++) {
    slot *s = &rs->slot[i];
    rs->items[i] = (cd_study_item){.m = s->m,
                                   .r = s->ran ? &s->r : NULL,
                                   .status = s->status,
                                   .message = s->message ? s->message : "",
                                   .summary_json = s->summary,
                                   .hash_hex = s->m || s->hash[0] ? s->hash : NULL,
                                   .deviation_json = s->devjson,
                                   .deviation = s->devjson ? s->dev : -1,
                                   .deviation_point = s->devp};
  }
  return rs->items;
}

char *cd_study_runs_json(cd_study_runs *rs, size_t *len) {
  const cd_study_item *it = cd_study_runs_items(rs);
  char *json = cd_study_json(rs->st, it, it + rs->nv, len);
  for (int i = 0; i < rs->n; i++) { /* in the comparison now */
    free(rs->slot[i].summary);
    rs->slot[i].summary = NULL;
    rs->items[i].summary_json = NULL;
  }
  return json;
}

char *cd_study_runs_result_json(const cd_study_runs *rs, int i, size_t *len) {
  const slot *s = &rs->slot[i];
  cd_json_opts jo = {0, 1};
  if (s->m && s->r.n > 0) return cd_result_json(s->m, &s->r, &jo, len);
  if (!s->ran || !s->hash[0]) return NULL;
  cd_model *m;
  cd_result r;
  int ran;
  char message[400];
  compile_run(rs, i, NULL, &m, &r, &ran, message, sizeof message);
  char *json = m && ran && r.n > 0 ? cd_result_json(m, &r, &jo, len) : NULL;
  cd_result_free(&r);
  cd_model_free(m);
  return json;
}
