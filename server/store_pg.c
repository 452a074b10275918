/* The PostgreSQL backend of the durable store, for a fleet: any number of
 * instances on one database share its queue. A simulation is claimed by
 * whichever instance has a free worker (FOR UPDATE SKIP LOCKED), with a
 * lease the instance renews while it runs; an instance that dies stops
 * renewing, and once its leases run out any live instance claims those
 * jobs (a new attempt; the dead one's late writes, fenced on the attempt,
 * match nothing). Instances are woken by LISTEN/NOTIFY on cranedyn_jobs
 * (a job queued) and cranedyn_done (a job ended), not by polling. Every
 * write is one statement (one transaction), so a connection lost in the
 * middle leaves nothing half done; the connection is reset and the
 * statement tried once more. Times are the database's clock. */
#include "store_db.h"

#include <libpq-fe.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/select.h>
#include <unistd.h>

#include "cdserver.h"

#define NOW "extract(epoch from clock_timestamp())"

typedef struct {
  cd_db base;
  char *url;
  PGconn *c;      /* operations (mu) */
  PGconn *listen; /* LISTEN: used by wait() only, from one thread */
  pthread_mutex_t mu;
  char owner[96]; /* this process, in the leases it holds */
} pg;

static const char *const migrations[] = {
    "CREATE TABLE jobs(id text PRIMARY KEY, kind int NOT NULL, spec bytea NOT NULL,"
    " hash text NOT NULL, build text NOT NULL, state int NOT NULL,"
    " progress double precision NOT NULL DEFAULT 0, attempts int NOT NULL DEFAULT 0,"
    " render_all int NOT NULL DEFAULT 0, created double precision NOT NULL,"
    " started double precision, finished double precision, error text,"
    " bytes bigint NOT NULL DEFAULT 0, owner text, lease_until double precision);"
    "CREATE INDEX jobs_state ON jobs(state, created);"
    "CREATE INDEX jobs_address ON jobs(kind, hash, build, state);"
    "CREATE INDEX jobs_finished ON jobs(finished);"
    "CREATE TABLE blobs(job text NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,"
    " name text NOT NULL, data bytea NOT NULL, PRIMARY KEY(job, name));"
    /* results are JSON and CSV of doubles: pglz gains little on them and
     * costs more CPU than the run that made them */
    "ALTER TABLE blobs ALTER COLUMN data SET STORAGE EXTERNAL;"
    "CREATE TABLE gone(id text PRIMARY KEY, removed double precision NOT NULL,"
    " reason text NOT NULL);",
    /* 2: a study's runs as jobs of their own, spread over the fleet */
    "ALTER TABLE jobs ADD COLUMN parent text REFERENCES jobs(id) ON DELETE CASCADE,"
    " ADD COLUMN part int NOT NULL DEFAULT 0, ADD COLUMN dep text,"
    " ADD COLUMN parts int NOT NULL DEFAULT 0;"
    "CREATE INDEX jobs_parent ON jobs(parent, state);",
};

enum { MAXP = 12 };

/* A statement's parameters: text ones, or bytes (binary). */
typedef struct {
  int n;
  const char *v[MAXP];
  int len[MAXP], fmt[MAXP];
  char num[MAXP][32];
} params;

static void ptext(params *p, const char *s) {
  p->v[p->n] = s;
  p->len[p->n] = 0;
  p->fmt[p->n++] = 0;
}
static void pint(params *p, long long x) {
  snprintf(p->num[p->n], sizeof p->num[0], "%lld", x);
  ptext(p, p->num[p->n]);
}
static void pdbl(params *p, double x) {
  snprintf(p->num[p->n], sizeof p->num[0], "%.17g", x);
  ptext(p, p->num[p->n]);
}
static void pbytes(params *p, const void *b, size_t n) {
  p->v[p->n] = b ? b : "";
  p->len[p->n] = (int)n;
  p->fmt[p->n++] = 1;
}

/* Runs one statement (the lock held); the result, or NULL with the message
 * kept. A broken connection is reset and the statement tried once more. */
static PGresult *q(pg *g, const char *sql, const params *p) {
  for (int attempt = 0; attempt < 2; attempt++) {
    if (PQstatus(g->c) != CONNECTION_OK) PQreset(g->c);
    PGresult *r = PQexecParams(g->c, sql, p ? p->n : 0, NULL, p ? p->v : NULL, p ? p->len : NULL,
                               p ? p->fmt : NULL, 0);
    ExecStatusType st = PQresultStatus(r);
    if (st == PGRES_COMMAND_OK || st == PGRES_TUPLES_OK) return r;
    snprintf(g->base.err, sizeof g->base.err, "%s: %s", g->base.where,
             r ? PQresultErrorMessage(r) : PQerrorMessage(g->c));
    g->base.err[strcspn(g->base.err, "\n")] = 0;
    PQclear(r);
    if (PQstatus(g->c) == CONNECTION_OK) return NULL; /* an error of the statement */
  }
  return NULL;
}

/* Runs a statement that returns no rows of interest. */
static int run(pg *g, const char *sql, const params *p) {
  pthread_mutex_lock(&g->mu);
  PGresult *r = q(g, sql, p);
  int rc = r ? CD_DB_OK : CD_DB_ERROR;
  PQclear(r);
  pthread_mutex_unlock(&g->mu);
  return rc;
}

static void pg_close(cd_db *db) {
  pg *g = (pg *)db;
  if (g->c) PQfinish(g->c);
  if (g->listen) PQfinish(g->listen);
  pthread_mutex_destroy(&g->mu);
  free(g->url);
  free(g);
}

static int pg_job_add(cd_db *db, const cd_db_job *j) {
  params p = {0};
  ptext(&p, j->id);
  pint(&p, j->kind);
  pbytes(&p, j->spec, j->spec_len);
  ptext(&p, j->hash);
  ptext(&p, j->build);
  pint(&p, j->render_all);
  pint(&p, (long long)j->spec_len);
  return run((pg *)db,
             "WITH i AS (INSERT INTO jobs(id, kind, spec, hash, build, state, render_all, created,"
             " bytes) VALUES($1, $2, $3, $4, $5, 0, $6, " NOW ", $7) RETURNING id)"
             " SELECT pg_notify('cranedyn_jobs', id) FROM i",
             &p);
}

static int pg_job_drop(cd_db *db, const char *id) {
  params p = {0};
  ptext(&p, id);
  return run((pg *)db, "DELETE FROM jobs WHERE id = $1 AND state = 0", &p);
}

static int pg_job_start(cd_db *db, const char *id, int *attempt) {
  pg *g = (pg *)db;
  params p = {0};
  ptext(&p, id);
  ptext(&p, g->owner);
  pdbl(&p, g->base.lease_s);
  pthread_mutex_lock(&g->mu);
  PGresult *r = q(g,
                  "UPDATE jobs SET state = 1, attempts = attempts + 1, started = " NOW
                  ", owner = $2, lease_until = " NOW " + $3 WHERE id = $1 AND state IN (0, 1)"
                  " RETURNING attempts",
                  &p);
  int rc = !r ? CD_DB_ERROR : PQntuples(r) == 1 ? CD_DB_OK : CD_DB_STALE;
  if (rc == CD_DB_OK) *attempt = atoi(PQgetvalue(r, 0, 0));
  PQclear(r);
  pthread_mutex_unlock(&g->mu);
  return rc;
}

static int pg_job_end(cd_db *db, const char *id, int attempt, int state, const char *error,
                      const cd_db_blob *blobs, int nblob) {
  pg *g = (pg *)db;
  if (nblob > 4) return CD_DB_ERROR;
  params p = {0};
  ptext(&p, id);
  pint(&p, state);
  ptext(&p, error);
  pint(&p, attempt);
  long long bytes = 0;
  char sql[1400], vals[400] = "";
  for (int i = 0; i < nblob; i++) {
    ptext(&p, blobs[i].name);
    pbytes(&p, blobs[i].buf, blobs[i].len);
    bytes += (long long)blobs[i].len;
    char v[48];
    snprintf(v, sizeof v, "%s($%d, $%d::bytea)", i ? ", " : "", p.n - 1, p.n);
    strncat(vals, v, sizeof vals - strlen(vals) - 1);
  }
  pint(&p, bytes);
  snprintf(sql, sizeof sql,
           "WITH u AS (UPDATE jobs SET state = $2, error = $3, finished = " NOW ","
           " progress = CASE WHEN $2::int = 2 THEN 1 ELSE progress END, owner = NULL,"
           " lease_until = NULL, bytes = length(spec) + $%d"
           " WHERE id = $1 AND attempts = $4 AND state = 1 RETURNING id)%s%s%s,"
           " n AS (SELECT pg_notify('cranedyn_done', id) FROM u)"
           " SELECT (SELECT count(*) FROM u), (SELECT count(*) FROM n)",
           p.n,
           nblob ? ", b AS (INSERT INTO blobs(job, name, data) SELECT u.id, x.name, x.data FROM u,"
                   " (VALUES "
                 : "",
           nblob ? vals : "",
           nblob ? ") AS x(name, data) ON CONFLICT (job, name) DO UPDATE SET data ="
                   " excluded.data)"
                 : "");
  pthread_mutex_lock(&g->mu);
  PGresult *r = q(g, sql, &p);
  int rc = !r ? CD_DB_ERROR : atoi(PQgetvalue(r, 0, 0)) == 1 ? CD_DB_OK : CD_DB_STALE;
  PQclear(r);
  pthread_mutex_unlock(&g->mu);
  return rc;
}

static int pg_job_fail(cd_db *db, const char *id, const char *error) {
  params p = {0};
  ptext(&p, id);
  ptext(&p, error);
  return run((pg *)db,
             "WITH u AS (UPDATE jobs SET state = 3, error = $2, finished = " NOW ", owner = NULL,"
             " lease_until = NULL WHERE id = $1 AND state IN (0, 1) RETURNING id)"
             " SELECT pg_notify('cranedyn_done', id) FROM u",
             &p);
}

#define JOB_COLS                                                                                   \
  "id, kind, spec, hash, build, state, progress, attempts, render_all, created,"                   \
  " coalesce(started, 0), coalesce(finished, 0), coalesce(error, ''), parts, part,"                \
  " coalesce(parent, ''), coalesce(dep, '')"

static void copy(char *dst, size_t cap, const char *s) { snprintf(dst, cap, "%s", s ? s : ""); }

/* Fills j from row i of a JOB_COLS result; 0 ok. */
static int row_job(PGresult *r, int i, cd_db_job *j) {
  memset(j, 0, sizeof *j);
  copy(j->id, sizeof j->id, PQgetvalue(r, i, 0));
  j->kind = atoi(PQgetvalue(r, i, 1));
  size_t n = 0;
  unsigned char *b = PQunescapeBytea((const unsigned char *)PQgetvalue(r, i, 2), &n);
  if (!b) return -1;
  j->spec = malloc(n + 1);
  if (j->spec) {
    memcpy(j->spec, b, n);
    j->spec[n] = 0;
    j->spec_len = n;
  }
  PQfreemem(b);
  if (!j->spec) return -1;
  copy(j->hash, sizeof j->hash, PQgetvalue(r, i, 3));
  copy(j->build, sizeof j->build, PQgetvalue(r, i, 4));
  j->state = atoi(PQgetvalue(r, i, 5));
  j->progress = atof(PQgetvalue(r, i, 6));
  j->attempts = atoi(PQgetvalue(r, i, 7));
  j->render_all = atoi(PQgetvalue(r, i, 8));
  j->created = atof(PQgetvalue(r, i, 9));
  j->started = atof(PQgetvalue(r, i, 10));
  j->finished = atof(PQgetvalue(r, i, 11));
  copy(j->error, sizeof j->error, PQgetvalue(r, i, 12));
  j->parts = atoi(PQgetvalue(r, i, 13));
  j->part = atoi(PQgetvalue(r, i, 14));
  copy(j->parent, sizeof j->parent, PQgetvalue(r, i, 15));
  copy(j->dep, sizeof j->dep, PQgetvalue(r, i, 16));
  return 0;
}

static int pg_job_get(cd_db *db, const char *id, cd_db_job *j) {
  pg *g = (pg *)db;
  params p = {0};
  ptext(&p, id);
  pthread_mutex_lock(&g->mu);
  int rc = CD_DB_ERROR;
  PGresult *r = q(g, "SELECT " JOB_COLS " FROM jobs WHERE id = $1", &p);
  if (r && PQntuples(r) == 1)
    rc = row_job(r, 0, j) == 0 ? CD_DB_OK : CD_DB_ERROR;
  else if (r)
    rc = CD_DB_ABSENT;
  PQclear(r);
  if (rc == CD_DB_ABSENT && (r = q(g, "SELECT removed, reason FROM gone WHERE id = $1", &p))) {
    if (PQntuples(r) == 1) {
      memset(j, 0, sizeof *j);
      copy(j->id, sizeof j->id, id);
      j->removed = atof(PQgetvalue(r, 0, 0));
      copy(j->removed_why, sizeof j->removed_why, PQgetvalue(r, 0, 1));
      rc = CD_DB_GONE;
    }
    PQclear(r);
  }
  pthread_mutex_unlock(&g->mu);
  return rc;
}

static int pg_job_find(cd_db *db, int kind, const char *hash, const char *build, char id[33]) {
  pg *g = (pg *)db;
  params p = {0};
  pint(&p, kind);
  ptext(&p, hash);
  ptext(&p, build);
  pthread_mutex_lock(&g->mu);
  PGresult *r = q(g,
                  "SELECT id FROM jobs WHERE kind = $1 AND hash = $2 AND build = $3 AND state = 2"
                  " ORDER BY finished DESC LIMIT 1",
                  &p);
  int rc = !r ? CD_DB_ERROR : PQntuples(r) == 1 ? CD_DB_OK : CD_DB_ABSENT;
  if (rc == CD_DB_OK) copy(id, 33, PQgetvalue(r, 0, 0));
  PQclear(r);
  pthread_mutex_unlock(&g->mu);
  return rc;
}

static int pg_unfinished(cd_db *db, cd_db_job **jobs, int *n) {
  (void)db; /* a shared queue: the unfinished jobs are claimed, not listed */
  *jobs = NULL;
  *n = 0;
  return CD_DB_OK;
}

static int pg_blob_put(cd_db *db, const char *id, const cd_db_blob *b) {
  params p = {0};
  ptext(&p, id);
  ptext(&p, b->name);
  pbytes(&p, b->buf, b->len);
  pint(&p, (long long)b->len);
  return run(
      (pg *)db,
      "WITH b AS (INSERT INTO blobs(job, name, data) VALUES($1, $2, $3) ON CONFLICT (job, name)"
      " DO UPDATE SET data = excluded.data RETURNING job)"
      " UPDATE jobs SET bytes = bytes + $4 WHERE id IN (SELECT job FROM b)",
      &p);
}

static int pg_blob_get(cd_db *db, const char *id, const char *name, char **buf, size_t *len) {
  pg *g = (pg *)db;
  params p = {0};
  ptext(&p, id);
  ptext(&p, name);
  pthread_mutex_lock(&g->mu);
  PGresult *r = q(g, "SELECT data FROM blobs WHERE job = $1 AND name = $2", &p);
  int rc = !r ? CD_DB_ERROR : PQntuples(r) == 1 ? CD_DB_OK : CD_DB_ABSENT;
  if (rc == CD_DB_OK) {
    size_t n = 0;
    unsigned char *b = PQunescapeBytea((const unsigned char *)PQgetvalue(r, 0, 0), &n);
    *buf = b ? malloc(n + 1) : NULL;
    if (*buf) {
      memcpy(*buf, b, n);
      (*buf)[n] = 0;
      *len = n;
    } else {
      rc = CD_DB_ERROR;
    }
    PQfreemem(b);
  }
  PQclear(r);
  pthread_mutex_unlock(&g->mu);
  return rc;
}

/* Appends the ids of a result's first column to *ids. */
static int take_ids(PGresult *r, char (**ids)[33], int *n) {
  int k = PQntuples(r);
  if (k == 0) return 0;
  char(*g)[33] = realloc(*ids, (size_t)(*n + k) * sizeof *g);
  if (!g) return -1;
  *ids = g;
  for (int i = 0; i < k; i++) copy(g[(*n)++], 33, PQgetvalue(r, i, 0));
  return 0;
}

static int pg_retain(cd_db *db, double before, long long keep_bytes, double grace_s,
                     char (**ids)[33], int *n) {
  pg *g = (pg *)db;
  *ids = NULL;
  *n = 0;
  int rc = CD_DB_OK;
  pthread_mutex_lock(&g->mu);
  if (before > 0) {
    params p = {0};
    pdbl(&p, before);
    ptext(&p, "finished longer ago than this server keeps results (--keep-days)");
    pdbl(&p, grace_s);
    PGresult *r = q(g,
                    "WITH d AS (DELETE FROM jobs WHERE state IN (2, 3) AND finished < $1"
                    " AND finished < " NOW " - $3 AND parent IS NULL"
                    " RETURNING id), g AS (INSERT INTO gone(id, removed, reason) SELECT id, " NOW
                    ", $2 FROM d ON CONFLICT (id) DO NOTHING) SELECT id FROM d",
                    &p);
    if (!r || take_ids(r, ids, n)) rc = CD_DB_ERROR;
    PQclear(r);
  }
  if (rc == CD_DB_OK && keep_bytes > 0) {
    params p = {0};
    pint(&p, keep_bytes);
    ptext(&p, "the oldest finished results were removed to stay within --keep-bytes");
    pdbl(&p, grace_s);
    PGresult *r =
        q(g,
          /* a spread study's runs count with their study (and go with it);
           * one that ended within the grace counts, but stays */
          "WITH u AS (SELECT coalesce(sum(x.bytes), 0) AS b FROM jobs x LEFT JOIN jobs s ON"
          " s.id = x.parent WHERE coalesce(s.state, x.state) IN (0, 1)),"
          " t AS (SELECT j.id, j.finished < " NOW " - $3 AS old, sum(j.bytes + coalesce((SELECT"
          " sum(r.bytes) FROM jobs r WHERE r.parent = j.id), 0)) OVER (ORDER BY j.finished DESC,"
          " j.id DESC) AS upto FROM jobs j WHERE j.state IN (2, 3) AND j.parent IS NULL),"
          " d AS (DELETE FROM jobs WHERE id IN (SELECT t.id FROM t, u WHERE t.old AND"
          " u.b + t.upto > $1) RETURNING id),"
          " g AS (INSERT INTO gone(id, removed, reason) SELECT id, " NOW
          ", $2 FROM d ON CONFLICT (id) DO NOTHING) SELECT id FROM d",
          &p);
    if (!r || take_ids(r, ids, n)) rc = CD_DB_ERROR;
    PQclear(r);
  }
  pthread_mutex_unlock(&g->mu);
  return rc;
}

static int pg_stats(cd_db *db, long long *bytes, long *unfinished, long *running) {
  pg *g = (pg *)db;
  pthread_mutex_lock(&g->mu);
  PGresult *r = q(g,
                  "SELECT coalesce(sum(bytes), 0), count(*) FILTER (WHERE state IN (0, 1)),"
                  " count(*) FILTER (WHERE state = 1) FROM jobs",
                  NULL);
  int rc = r && PQntuples(r) == 1 ? CD_DB_OK : CD_DB_ERROR;
  if (rc == CD_DB_OK) {
    *bytes = atoll(PQgetvalue(r, 0, 0));
    *unfinished = atol(PQgetvalue(r, 0, 1));
    *running = atol(PQgetvalue(r, 0, 2));
  }
  PQclear(r);
  pthread_mutex_unlock(&g->mu);
  return rc;
}

static int pg_ping(cd_db *db) { return run((pg *)db, "SELECT 1", NULL); }

static int pg_claim(cd_db *db, double lease, cd_db_job *j, int *expired) {
  pg *g = (pg *)db;
  params p = {0};
  ptext(&p, g->owner);
  pdbl(&p, lease);
  pthread_mutex_lock(&g->mu);
  /* a simulation, or a study's run once the run it needs (its rigid
   * twin) has ended; a spread study once all its runs have ended (to write
   * its comparison); a study of one process's way (no parts) is run where
   * it was posted: only when its lease runs out (or it stayed queued for a
   * lease's time) does another instance take it */
  PGresult *r = q(g,
                  "WITH c AS (SELECT id AS cid, state AS was FROM jobs WHERE (state = 0 AND"
                  " ((kind <> 1 AND (dep IS NULL OR EXISTS (SELECT 1 FROM jobs d WHERE"
                  " d.id = jobs.dep AND d.state >= 2))) OR (kind = 1 AND parts = 0 AND"
                  " created < " NOW " - $2) OR (kind = 1 AND parts > 0 AND NOT EXISTS"
                  " (SELECT 1 FROM jobs r WHERE r.parent = jobs.id AND r.state < 2))))"
                  " OR (state = 1 AND lease_until < " NOW ")"
                  " ORDER BY created, part LIMIT 1 FOR UPDATE SKIP LOCKED)"
                  " UPDATE jobs SET state = 1, attempts = jobs.attempts + 1, owner = $1,"
                  " started = " NOW ", lease_until = " NOW " + $2 FROM c WHERE jobs.id = c.cid"
                  " RETURNING " JOB_COLS ", c.was",
                  &p);
  int rc = !r ? CD_DB_ERROR : PQntuples(r) == 1 ? CD_DB_OK : CD_DB_ABSENT;
  if (rc == CD_DB_OK) {
    if (row_job(r, 0, j) != 0) rc = CD_DB_ERROR;
    *expired = atoi(PQgetvalue(r, 0, 17)) == 1;
  }
  PQclear(r);
  pthread_mutex_unlock(&g->mu);
  return rc;
}

static int pg_renew(cd_db *db, double lease) {
  pg *g = (pg *)db;
  params p = {0};
  ptext(&p, g->owner);
  pdbl(&p, lease);
  return run(g, "UPDATE jobs SET lease_until = " NOW " + $2 WHERE owner = $1 AND state = 1", &p);
}

static int pg_progress(cd_db *db, int n, const char (*ids)[33], const int *attempts,
                       const double *fractions) {
  if (n <= 0) return CD_DB_OK;
  /* three arrays as text ({a,b,...}): one statement, one round trip */
  const size_t cap[3] = {(size_t)n * 34 + 3, (size_t)n * 13 + 3, (size_t)n * 26 + 3};
  char *arr[3] = {malloc(cap[0]), malloc(cap[1]), malloc(cap[2])};
  int rc = CD_DB_ERROR;
  if (arr[0] && arr[1] && arr[2]) {
    size_t at[3] = {0, 0, 0};
    for (int i = 0; i < n; i++) {
      const char *sep = i ? "," : "{";
      at[0] += (size_t)snprintf(arr[0] + at[0], cap[0] - at[0], "%s%.32s", sep, ids[i]);
      at[1] += (size_t)snprintf(arr[1] + at[1], cap[1] - at[1], "%s%d", sep, attempts[i]);
      at[2] += (size_t)snprintf(arr[2] + at[2], cap[2] - at[2], "%s%.17g", sep, fractions[i]);
    }
    for (int k = 0; k < 3; k++) snprintf(arr[k] + at[k], cap[k] - at[k], "}");
    params p = {0};
    for (int k = 0; k < 3; k++) ptext(&p, arr[k]);
    pdbl(&p, db->lease_s);
    /* a run that moves is alive: its lease is renewed with its progress */
    rc = run((pg *)db,
             "UPDATE jobs SET progress = v.f, lease_until = " NOW " + $4 FROM unnest($1::text[],"
             " $2::int[], $3::float8[]) AS v(id, attempt, f) WHERE jobs.id = v.id AND"
             " jobs.attempts = v.attempt AND jobs.state = 1 AND jobs.progress < v.f",
             &p);
  }
  for (int k = 0; k < 3; k++) free(arr[k]);
  return rc;
}

/* (Re)opens the LISTEN connection; 0 ok. */
static int listen_open(pg *g) {
  if (g->listen && PQstatus(g->listen) == CONNECTION_OK) return 0;
  if (g->listen) PQfinish(g->listen);
  g->listen = PQconnectdb(g->url);
  if (PQstatus(g->listen) != CONNECTION_OK) return -1;
  PGresult *r = PQexec(g->listen, "LISTEN cranedyn_jobs; LISTEN cranedyn_done");
  int ok = PQresultStatus(r) == PGRES_COMMAND_OK;
  PQclear(r);
  return ok ? 0 : -1;
}

static int pg_wait(cd_db *db, double timeout_s, int wake_fd, int *work, char (*ids)[33], int max,
                   int *nids) {
  pg *g = (pg *)db;
  *work = 0;
  *nids = 0;
  int fresh = !g->listen || PQstatus(g->listen) != CONNECTION_OK;
  if (listen_open(g) != 0) {
    usleep((useconds_t)(timeout_s < 0.5 ? timeout_s * 1e6 : 5e5));
    return CD_DB_ERROR;
  }
  if (fresh) *work = 1; /* what was queued while we did not listen */
  int sock = PQsocket(g->listen);
  fd_set fds;
  FD_ZERO(&fds);
  FD_SET(sock, &fds);
  if (wake_fd >= 0) FD_SET(wake_fd, &fds);
  struct timeval tv = {(time_t)timeout_s,
                       (suseconds_t)((timeout_s - (double)(time_t)timeout_s) * 1e6)};
  PGnotify *nt = NULL;
  int ready = *work ? 0 : select((sock > wake_fd ? sock : wake_fd) + 1, &fds, NULL, NULL, &tv);
  if (ready > 0 && wake_fd >= 0 && FD_ISSET(wake_fd, &fds)) {
    char b[64];
    while (read(wake_fd, b, sizeof b) == (ssize_t)sizeof b) {
    }
  }
  if (!PQconsumeInput(g->listen)) {
    PQfinish(g->listen);
    g->listen = NULL;
    return CD_DB_ERROR;
  }
  while ((nt = PQnotifies(g->listen))) {
    if (!strcmp(nt->relname, "cranedyn_jobs"))
      *work = 1;
    else if (*nids < max)
      copy(ids[(*nids)++], 33, nt->extra);
    PQfreemem(nt);
  }
  return CD_DB_OK;
}

/* One statement of a transaction (the lock held): 0 ok, else the message
 * kept (no retry: a connection lost in the middle loses the transaction). */
static int tx(pg *g, const char *sql, int n, const char *const *v, const int *len, const int *fmt) {
  PGresult *r = PQexecParams(g->c, sql, n, NULL, v, len, fmt, 0);
  ExecStatusType st = PQresultStatus(r);
  int ok = st == PGRES_COMMAND_OK || st == PGRES_TUPLES_OK;
  if (!ok) {
    snprintf(g->base.err, sizeof g->base.err, "%s: %s", g->base.where,
             r ? PQresultErrorMessage(r) : PQerrorMessage(g->c));
    g->base.err[strcspn(g->base.err, "\n")] = 0;
  }
  PQclear(r);
  return ok ? 0 : -1;
}

enum { RUN_COLS = 8, RUN_BATCH = 200 };

static int pg_study_add(cd_db *db, const cd_db_job *study, const cd_db_job *runs, int n,
                        const cd_db_blob *blobs, int nblob) {
  pg *g = (pg *)db;
  const int cap = RUN_BATCH * RUN_COLS;
  const char **v = calloc((size_t)cap, sizeof *v);
  int *len = calloc((size_t)cap, sizeof *len), *fmt = calloc((size_t)cap, sizeof *fmt);
  char(*num)[24] = calloc((size_t)cap, sizeof *num);
  char *sql = malloc((size_t)RUN_BATCH * 200 + 256);
  int rc = CD_DB_ERROR;
  if (!v || !len || !fmt || !num || !sql) goto out;
  pthread_mutex_lock(&g->mu);
  if (PQstatus(g->c) != CONNECTION_OK) PQreset(g->c);
  int bad = tx(g, "BEGIN", 0, NULL, NULL, NULL);
  if (!bad) {
    params p = {0};
    ptext(&p, study->id);
    pbytes(&p, study->spec, study->spec_len);
    ptext(&p, study->build);
    pint(&p, (long long)study->spec_len);
    pint(&p, n);
    bad = tx(g,
             "INSERT INTO jobs(id, kind, spec, hash, build, state, created, bytes, parts)"
             " VALUES($1, 1, $2, '', $3, 0, " NOW ", $4, $5)",
             p.n, p.v, p.len, p.fmt);
  }
  for (int at = 0; !bad && at < n; at += RUN_BATCH) {
    const int k = n - at < RUN_BATCH ? n - at : RUN_BATCH;
    size_t o = (size_t)snprintf(sql, 256,
                                "INSERT INTO jobs(id, kind, spec, hash, build, state, created,"
                                " bytes, parent, part, dep) VALUES");
    for (int i = 0; i < k; i++) {
      const cd_db_job *r = &runs[at + i];
      const int b = i * RUN_COLS;
      const char *val[RUN_COLS] = {r->id,     r->spec,    r->build, num[b + 3],
                                   r->parent, num[b + 5], r->dep,   r->hash};
      snprintf(num[b + 3], sizeof num[0], "%zu", r->spec_len);
      snprintf(num[b + 5], sizeof num[0], "%d", r->part);
      for (int c = 0; c < RUN_COLS; c++) {
        v[b + c] = val[c];
        len[b + c] = c == 1 ? (int)r->spec_len : 0;
        fmt[b + c] = c == 1;
      }
      o += (size_t)sprintf(sql + o,
                           "%s($%d, 2, $%d, $%d, $%d, 0, " NOW ", $%d, $%d, $%d, NULLIF($%d, ''))",
                           i ? "," : "", b + 1, b + 2, b + 8, b + 3, b + 4, b + 5, b + 6, b + 7);
    }
    bad = tx(g, sql, k * RUN_COLS, v, len, fmt);
  }
  for (int i = 0; !bad && i < nblob; i++) {
    params p = {0};
    ptext(&p, study->id);
    ptext(&p, blobs[i].name);
    pbytes(&p, blobs[i].buf, blobs[i].len);
    pint(&p, (long long)blobs[i].len);
    bad = tx(g,
             "WITH b AS (INSERT INTO blobs(job, name, data) VALUES($1, $2, $3) RETURNING job)"
             " UPDATE jobs SET bytes = bytes + $4 WHERE id IN (SELECT job FROM b)",
             p.n, p.v, p.len, p.fmt);
  }
  const char *id[1] = {study->id};
  if (!bad) bad = tx(g, "SELECT pg_notify('cranedyn_jobs', $1)", 1, id, NULL, NULL);
  if (!bad) bad = tx(g, "COMMIT", 0, NULL, NULL, NULL);
  if (bad && PQstatus(g->c) == CONNECTION_OK) PQclear(PQexec(g->c, "ROLLBACK"));
  pthread_mutex_unlock(&g->mu);
  rc = bad ? CD_DB_ERROR : CD_DB_OK;
out:
  free(v);
  free(len);
  free(fmt);
  free(num);
  free(sql);
  return rc;
}

static int pg_study_parts(cd_db *db, const char *study, int *ended, int *failed, int *running,
                          char (**ids)[33], int *n) {
  pg *g = (pg *)db;
  params p = {0};
  ptext(&p, study);
  pthread_mutex_lock(&g->mu);
  PGresult *r = q(g,
                  "SELECT count(*) FILTER (WHERE state >= 2), count(*) FILTER (WHERE state = 3"
                  " OR (state = 2 AND coalesce(error, '') <> '')), count(*) FILTER (WHERE"
                  " state = 1) FROM jobs WHERE parent = $1",
                  &p);
  int rc = r && PQntuples(r) == 1 ? CD_DB_OK : CD_DB_ERROR;
  if (rc == CD_DB_OK) {
    *ended = atoi(PQgetvalue(r, 0, 0));
    *failed = atoi(PQgetvalue(r, 0, 1));
    *running = atoi(PQgetvalue(r, 0, 2));
  }
  PQclear(r);
  if (rc == CD_DB_OK && ids) {
    *ids = NULL;
    *n = 0;
    r = q(g, "SELECT id FROM jobs WHERE parent = $1 ORDER BY part", &p);
    if (!r || take_ids(r, ids, n)) rc = CD_DB_ERROR;
    PQclear(r);
  }
  pthread_mutex_unlock(&g->mu);
  return rc;
}

static const cd_db_ops pg_ops = {
    "postgresql", pg_close,     pg_job_add,     pg_job_drop,   pg_job_start, pg_job_end,
    pg_job_fail,  pg_job_get,   pg_job_find,    pg_unfinished, pg_blob_put,  pg_blob_get,
    pg_retain,    pg_stats,     pg_ping,        pg_claim,      pg_renew,     pg_wait,
    pg_progress,  pg_study_add, pg_study_parts,
};

/* The URL without its password, for messages. */
static void masked(const char *url, char *out, size_t cap) {
  const char *at = strchr(url, '@'), *sch = strstr(url, "://");
  const char *colon = sch && at ? memchr(sch + 3, ':', (size_t)(at - sch - 3)) : NULL;
  if (colon)
    snprintf(out, cap, "%.*s:***%s", (int)(colon - url), url, at);
  else
    snprintf(out, cap, "%s", url);
}

/* Checks the schema version and runs the migrations, one instance at a
 * time (an advisory lock). 0 ok. */
static int migrate(pg *g, char *err, size_t errlen) {
  PGresult *r = PQexec(g->c, "BEGIN; SELECT pg_advisory_xact_lock(43444442);"
                             " CREATE TABLE IF NOT EXISTS cranedyn_schema(version int NOT NULL);");
  int ok = PQresultStatus(r) == PGRES_COMMAND_OK;
  PQclear(r);
  r = ok ? PQexec(g->c, "SELECT version, to_regclass('jobs') IS NOT NULL FROM cranedyn_schema"
                        " RIGHT JOIN (SELECT 1) one ON true")
         : NULL;
  if (!ok || PQresultStatus(r) != PGRES_TUPLES_OK) {
    snprintf(err, errlen, "%s: cannot read the schema version: %s", g->base.where,
             PQerrorMessage(g->c));
    PQclear(r);
    PQclear(PQexec(g->c, "ROLLBACK"));
    return -1;
  }
  int ver = PQgetisnull(r, 0, 0) ? 0 : atoi(PQgetvalue(r, 0, 0));
  int has_jobs = !strcmp(PQgetvalue(r, 0, 1), "t");
  int had_row = !PQgetisnull(r, 0, 0);
  PQclear(r);
  const int nmig = (int)(sizeof migrations / sizeof migrations[0]);
  const char *why = NULL;
  char msg[600] = "";
  if (ver > CD_DB_SCHEMA) {
    snprintf(msg, sizeof msg,
             "%s has schema version %d, newer than this crane-server's %d: run a newer "
             "crane-server on it (a database is never downgraded)",
             g->base.where, ver, (int)CD_DB_SCHEMA);
    why = msg;
  } else if (ver == 0 && has_jobs) {
    snprintf(msg, sizeof msg,
             "%s has a table \"jobs\" that cranedyn did not make: give cranedyn a database of "
             "its own",
             g->base.where);
    why = msg;
  }
  for (int v = ver; !why && v < nmig; v++) {
    char set[96];
    r = PQexec(g->c, migrations[v]);
    ok = PQresultStatus(r) == PGRES_COMMAND_OK;
    PQclear(r);
    snprintf(set, sizeof set,
             had_row || v > ver ? "UPDATE cranedyn_schema SET version = %d"
                                : "INSERT INTO cranedyn_schema VALUES(%d)",
             v + 1);
    if (ok) {
      r = PQexec(g->c, set);
      ok = PQresultStatus(r) == PGRES_COMMAND_OK;
      PQclear(r);
    }
    if (!ok) {
      snprintf(msg, sizeof msg, "migrating %s to schema version %d: %s", g->base.where, v + 1,
               PQerrorMessage(g->c));
      why = msg;
    }
  }
  PQclear(PQexec(g->c, why ? "ROLLBACK" : "COMMIT"));
  if (why) {
    snprintf(err, errlen, "%s", why);
    return -1;
  }
  return 0;
}

cd_db *cd_db_open_pg(const char *url, char *err, size_t errlen) {
  pg *g = calloc(1, sizeof *g);
  if (!g || !(g->url = strdup(url))) {
    free(g);
    snprintf(err, errlen, "out of memory");
    return NULL;
  }
  g->base.ops = &pg_ops;
  masked(url, g->base.where, sizeof g->base.where);
  pthread_mutex_init(&g->mu, NULL);
  char host[64] = "?", rnd[33];
  gethostname(host, sizeof host - 1);
  if (cd_random_id(rnd) != 0) snprintf(rnd, sizeof rnd, "%ld", (long)getpid());
  snprintf(g->owner, sizeof g->owner, "%.40s:%ld:%.8s", host, (long)getpid(), rnd);
  g->c = PQconnectdb(url);
  if (PQstatus(g->c) != CONNECTION_OK) {
    snprintf(err, errlen, "cannot connect to %s: %s", g->base.where, PQerrorMessage(g->c));
    err[strcspn(err, "\n")] = 0;
    pg_close(&g->base);
    return NULL;
  }
  PQclear(PQexec(g->c, "SET client_min_messages = warning"));
  if (migrate(g, err, errlen) != 0) {
    pg_close(&g->base);
    return NULL;
  }
  return &g->base;
}
