/* The SQLite backend of the durable store: DIR/cranedyn.db in WAL mode,
 * synchronous=FULL (a commit is on disk before the 201/202 goes out; a job's
 * start alone is NORMAL, flushed by the next commit: lite_job_start), one
 * connection guarded by a mutex (every operation is a short transaction). */
#include "store_db.h"

#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

enum { APP_ID = 0x43444442 }; /* "CDDB": this file is cranedyn's */

typedef struct {
  cd_db base;
  sqlite3 *h;
  pthread_mutex_t mu;
  int lock_fd; /* DIR/cranedyn.lock, locked while this process uses DIR */
} lite;

/* Numbered migrations: migrations[v] takes the schema from version v to
 * v + 1. Append, never edit. */
static const char *const migrations[] = {
    "CREATE TABLE jobs(id TEXT PRIMARY KEY, kind INTEGER NOT NULL, spec BLOB NOT NULL,"
    " hash TEXT NOT NULL, build TEXT NOT NULL, state INTEGER NOT NULL,"
    " progress REAL NOT NULL DEFAULT 0, attempts INTEGER NOT NULL DEFAULT 0,"
    " render_all INTEGER NOT NULL DEFAULT 0, created REAL NOT NULL, started REAL,"
    " finished REAL, error TEXT, bytes INTEGER NOT NULL DEFAULT 0);"
    "CREATE INDEX jobs_state ON jobs(state, created);"
    "CREATE INDEX jobs_address ON jobs(kind, hash, build, state);"
    "CREATE INDEX jobs_finished ON jobs(finished);"
    "CREATE TABLE blobs(job TEXT NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,"
    " name TEXT NOT NULL, data BLOB NOT NULL, PRIMARY KEY(job, name));"
    "CREATE TABLE gone(id TEXT PRIMARY KEY, removed REAL NOT NULL, reason TEXT NOT NULL);",
    /* 2: a study's runs as jobs of their own (used by a shared queue only:
     * here a study runs in the process that holds it) */
    "ALTER TABLE jobs ADD COLUMN parent TEXT REFERENCES jobs(id) ON DELETE CASCADE;"
    "ALTER TABLE jobs ADD COLUMN part INTEGER NOT NULL DEFAULT 0;"
    "ALTER TABLE jobs ADD COLUMN dep TEXT;"
    "ALTER TABLE jobs ADD COLUMN parts INTEGER NOT NULL DEFAULT 0;",
};

static double unix_now(void) {
  struct timespec t;
  clock_gettime(CLOCK_REALTIME, &t);
  return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

/* Maps an SQLite result to CD_DB_*, keeping the message. */
static int fail(lite *l, int rc) {
  int e = sqlite3_system_errno(l->h);
  snprintf(l->base.err, sizeof l->base.err, "%s: %s", l->base.where, sqlite3_errmsg(l->h));
  if (rc == SQLITE_FULL || e == ENOSPC || e == EFBIG || e == EDQUOT) return CD_DB_FULL;
  return CD_DB_ERROR;
}

static int exec(lite *l, const char *sql) {
  int rc = sqlite3_exec(l->h, sql, NULL, NULL, NULL);
  return rc == SQLITE_OK ? CD_DB_OK : fail(l, rc);
}

/* Prepares sql; NULL on error (message kept). */
static sqlite3_stmt *prep(lite *l, const char *sql) {
  sqlite3_stmt *st = NULL;
  if (sqlite3_prepare_v2(l->h, sql, -1, &st, NULL) != SQLITE_OK) {
    fail(l, sqlite3_errcode(l->h));
    return NULL;
  }
  return st;
}

/* Steps a statement that returns no row, then finalizes it. */
static int run(lite *l, sqlite3_stmt *st) {
  if (!st) return CD_DB_ERROR;
  int rc = sqlite3_step(st);
  int out = rc == SQLITE_DONE || rc == SQLITE_ROW ? CD_DB_OK : fail(l, rc);
  sqlite3_finalize(st);
  return out;
}

/* Steps to the first row: CD_DB_OK (a row), ABSENT (none) or the error. */
static int step_row(lite *l, sqlite3_stmt *st) {
  int s = sqlite3_step(st);
  return s == SQLITE_ROW ? CD_DB_OK : s == SQLITE_DONE ? CD_DB_ABSENT : fail(l, s);
}

static void text(sqlite3_stmt *st, int i, const char *s) {
  sqlite3_bind_text(st, i, s, -1, SQLITE_TRANSIENT);
}

/* Ends a transaction: COMMIT when rc is OK, else ROLLBACK. */
static int finish_tx(lite *l, int rc) {
  if (rc == CD_DB_OK) {
    rc = exec(l, "COMMIT");
    if (rc == CD_DB_OK) return rc;
  }
  sqlite3_exec(l->h, "ROLLBACK", NULL, NULL, NULL);
  return rc;
}

static void lite_close(cd_db *db) {
  lite *l = (lite *)db;
  sqlite3_close(l->h);
  if (l->lock_fd >= 0) close(l->lock_fd); /* releases the lock */
  pthread_mutex_destroy(&l->mu);
  free(l);
}

static int lite_job_add(cd_db *db, const cd_db_job *j) {
  lite *l = (lite *)db;
  pthread_mutex_lock(&l->mu);
  sqlite3_stmt *st = prep(l, "INSERT INTO jobs(id, kind, spec, hash, build, state, render_all,"
                             " created, bytes) VALUES(?, ?, ?, ?, ?, 0, ?, ?, ?)");
  if (st) {
    text(st, 1, j->id);
    sqlite3_bind_int(st, 2, j->kind);
    sqlite3_bind_blob(st, 3, j->spec, (int)j->spec_len, SQLITE_STATIC);
    text(st, 4, j->hash);
    text(st, 5, j->build);
    sqlite3_bind_int(st, 6, j->render_all);
    sqlite3_bind_double(st, 7, unix_now());
    sqlite3_bind_int64(st, 8, (sqlite3_int64)j->spec_len);
  }
  int rc = run(l, st); /* autocommit: durable when it returns */
  pthread_mutex_unlock(&l->mu);
  return rc;
}

static int lite_job_drop(cd_db *db, const char *id) {
  lite *l = (lite *)db;
  pthread_mutex_lock(&l->mu);
  sqlite3_stmt *st = prep(l, "DELETE FROM jobs WHERE id = ? AND state = 0");
  if (st) text(st, 1, id);
  int rc = run(l, st);
  pthread_mutex_unlock(&l->mu);
  return rc;
}

/* A job's start is committed without its own flush (synchronous=NORMAL for
 * this one transaction): the next commit with synchronous=FULL (its end,
 * before any answer says it ended, or the next job accepted) flushes the
 * WAL with this frame in it, a killed process loses no commit of WAL mode,
 * and a start lost with the machine's power changes nothing, since the
 * store runs every job left queued or running again at the next start
 * (the attempt goes uncounted). One process owns the file, so no other
 * worker can hold the lost attempt's number. */
static int lite_job_start(cd_db *db, const char *id, int *attempt) {
  lite *l = (lite *)db;
  pthread_mutex_lock(&l->mu);
  exec(l, "PRAGMA synchronous = NORMAL");
  sqlite3_stmt *st = prep(l, "UPDATE jobs SET state = 1, attempts = attempts + 1, started = ?"
                             " WHERE id = ? AND state IN (0, 1) RETURNING attempts");
  int rc = CD_DB_ERROR;
  if (st) {
    sqlite3_bind_double(st, 1, unix_now());
    text(st, 2, id);
    int s = sqlite3_step(st);
    if (s == SQLITE_ROW) {
      *attempt = sqlite3_column_int(st, 0);
      rc = sqlite3_step(st) == SQLITE_DONE ? CD_DB_OK : fail(l, sqlite3_errcode(l->h));
    } else {
      rc = s == SQLITE_DONE ? CD_DB_STALE : fail(l, s);
    }
    sqlite3_finalize(st);
  }
  if (exec(l, "PRAGMA synchronous = FULL") != CD_DB_OK && rc == CD_DB_OK) rc = CD_DB_ERROR;
  pthread_mutex_unlock(&l->mu);
  return rc;
}

/* Stores a blob and counts its bytes on the job (inside a transaction). */
static int put_blob_locked(lite *l, const char *id, const cd_db_blob *b) {
  sqlite3_stmt *st = prep(l, "INSERT OR REPLACE INTO blobs(job, name, data) VALUES(?, ?, ?)");
  if (st) {
    text(st, 1, id);
    text(st, 2, b->name);
    sqlite3_bind_blob(st, 3, b->buf ? b->buf : "", (int)b->len, SQLITE_STATIC);
  }
  int rc = run(l, st);
  if (rc != CD_DB_OK) return rc;
  st = prep(l, "UPDATE jobs SET bytes = length(spec) + (SELECT coalesce(sum(length(data)), 0)"
               " FROM blobs WHERE job = ?1) WHERE id = ?1");
  if (st) text(st, 1, id);
  return run(l, st);
}

static int lite_job_end(cd_db *db, const char *id, int attempt, int state, const char *error,
                        const cd_db_blob *blobs, int nblob) {
  lite *l = (lite *)db;
  pthread_mutex_lock(&l->mu);
  int rc = exec(l, "BEGIN IMMEDIATE");
  if (rc == CD_DB_OK) {
    sqlite3_stmt *st = prep(l, "UPDATE jobs SET state = ?, error = ?, finished = ?,"
                               " progress = CASE WHEN ? = 2 THEN 1 ELSE progress END"
                               " WHERE id = ? AND attempts = ? AND state = 1");
    if (st) {
      sqlite3_bind_int(st, 1, state);
      if (error)
        text(st, 2, error);
      else
        sqlite3_bind_null(st, 2);
      sqlite3_bind_double(st, 3, unix_now());
      sqlite3_bind_int(st, 4, state);
      text(st, 5, id);
      sqlite3_bind_int(st, 6, attempt);
    }
    rc = run(l, st);
    if (rc == CD_DB_OK && sqlite3_changes(l->h) == 0) rc = CD_DB_STALE;
    for (int i = 0; rc == CD_DB_OK && i < nblob; i++) rc = put_blob_locked(l, id, &blobs[i]);
    rc = finish_tx(l, rc);
  }
  pthread_mutex_unlock(&l->mu);
  return rc;
}

static int lite_job_fail(cd_db *db, const char *id, const char *error) {
  lite *l = (lite *)db;
  pthread_mutex_lock(&l->mu);
  sqlite3_stmt *st = prep(l, "UPDATE jobs SET state = 3, error = ?, finished = ? WHERE id = ?"
                             " AND state IN (0, 1)");
  if (st) {
    text(st, 1, error);
    sqlite3_bind_double(st, 2, unix_now());
    text(st, 3, id);
  }
  int rc = run(l, st);
  pthread_mutex_unlock(&l->mu);
  return rc;
}

static void copy_col(sqlite3_stmt *st, int i, char *dst, size_t cap) {
  const unsigned char *t = sqlite3_column_text(st, i);
  snprintf(dst, cap, "%s", t ? (const char *)t : "");
}

/* Fills j from a row of JOB_COLS. 0 ok, -1 out of memory. */
#define JOB_COLS                                                                                   \
  "id, kind, spec, hash, build, state, progress, attempts, render_all, created,"                   \
  " coalesce(started, 0), coalesce(finished, 0), coalesce(error, '')"
static int row_job(sqlite3_stmt *st, cd_db_job *j) {
  memset(j, 0, sizeof *j);
  copy_col(st, 0, j->id, sizeof j->id);
  j->kind = sqlite3_column_int(st, 1);
  const void *b = sqlite3_column_blob(st, 2);
  j->spec_len = (size_t)sqlite3_column_bytes(st, 2);
  j->spec = malloc(j->spec_len + 1);
  if (!j->spec) return -1;
  if (j->spec_len) memcpy(j->spec, b, j->spec_len);
  j->spec[j->spec_len] = 0;
  copy_col(st, 3, j->hash, sizeof j->hash);
  copy_col(st, 4, j->build, sizeof j->build);
  j->state = sqlite3_column_int(st, 5);
  j->progress = sqlite3_column_double(st, 6);
  j->attempts = sqlite3_column_int(st, 7);
  j->render_all = sqlite3_column_int(st, 8);
  j->created = sqlite3_column_double(st, 9);
  j->started = sqlite3_column_double(st, 10);
  j->finished = sqlite3_column_double(st, 11);
  copy_col(st, 12, j->error, sizeof j->error);
  return 0;
}

static int lite_job_get(cd_db *db, const char *id, cd_db_job *j) {
  lite *l = (lite *)db;
  pthread_mutex_lock(&l->mu);
  int rc = CD_DB_ERROR;
  sqlite3_stmt *st = prep(l, "SELECT " JOB_COLS " FROM jobs WHERE id = ?");
  if (st) {
    text(st, 1, id);
    int s = sqlite3_step(st);
    if (s == SQLITE_ROW)
      rc = row_job(st, j) == 0 ? CD_DB_OK : CD_DB_ERROR;
    else
      rc = s == SQLITE_DONE ? CD_DB_ABSENT : fail(l, s);
    sqlite3_finalize(st);
  }
  if (rc == CD_DB_ABSENT && (st = prep(l, "SELECT removed, reason FROM gone WHERE id = ?"))) {
    text(st, 1, id);
    if (sqlite3_step(st) == SQLITE_ROW) {
      memset(j, 0, sizeof *j);
      snprintf(j->id, sizeof j->id, "%s", id);
      j->removed = sqlite3_column_double(st, 0);
      copy_col(st, 1, j->removed_why, sizeof j->removed_why);
      rc = CD_DB_GONE;
    }
    sqlite3_finalize(st);
  }
  pthread_mutex_unlock(&l->mu);
  return rc;
}

static int lite_job_find(cd_db *db, int kind, const char *hash, const char *build, char id[33]) {
  lite *l = (lite *)db;
  pthread_mutex_lock(&l->mu);
  int rc = CD_DB_ERROR;
  sqlite3_stmt *st = prep(l, "SELECT id FROM jobs WHERE kind = ? AND hash = ? AND build = ?"
                             " AND state = 2 ORDER BY finished DESC LIMIT 1");
  if (st) {
    sqlite3_bind_int(st, 1, kind);
    text(st, 2, hash);
    text(st, 3, build);
    rc = step_row(l, st);
    if (rc == CD_DB_OK) copy_col(st, 0, id, 33);
    sqlite3_finalize(st);
  }
  pthread_mutex_unlock(&l->mu);
  return rc;
}

static int lite_unfinished(cd_db *db, cd_db_job **jobs, int *n) {
  lite *l = (lite *)db;
  *jobs = NULL;
  *n = 0;
  pthread_mutex_lock(&l->mu);
  int rc = CD_DB_ERROR, cap = 0;
  sqlite3_stmt *st =
      prep(l, "SELECT " JOB_COLS " FROM jobs WHERE state IN (0, 1) ORDER BY created, id");
  if (st) {
    int s;
    rc = CD_DB_OK;
    while (rc == CD_DB_OK && (s = sqlite3_step(st)) == SQLITE_ROW) {
      if (*n == cap) {
        cap = cap ? 2 * cap : 16;
        cd_db_job *g = realloc(*jobs, (size_t)cap * sizeof *g);
        if (!g) {
          rc = CD_DB_ERROR;
          break;
        }
        *jobs = g;
      }
      if (row_job(st, &(*jobs)[*n]) != 0) {
        rc = CD_DB_ERROR;
        break;
      }
      (*n)++;
    }
    if (rc == CD_DB_OK && s != SQLITE_DONE) rc = fail(l, s);
    sqlite3_finalize(st);
  }
  pthread_mutex_unlock(&l->mu);
  return rc;
}

static int lite_blob_put(cd_db *db, const char *id, const cd_db_blob *b) {
  lite *l = (lite *)db;
  pthread_mutex_lock(&l->mu);
  int rc = exec(l, "BEGIN IMMEDIATE");
  if (rc == CD_DB_OK) rc = finish_tx(l, put_blob_locked(l, id, b));
  pthread_mutex_unlock(&l->mu);
  return rc;
}

static int lite_blob_get(cd_db *db, const char *id, const char *name, char **buf, size_t *len) {
  lite *l = (lite *)db;
  pthread_mutex_lock(&l->mu);
  int rc = CD_DB_ERROR;
  sqlite3_stmt *st = prep(l, "SELECT data FROM blobs WHERE job = ? AND name = ?");
  if (st) {
    text(st, 1, id);
    text(st, 2, name);
    rc = step_row(l, st);
    if (rc == CD_DB_OK) {
      size_t n = (size_t)sqlite3_column_bytes(st, 0);
      const void *p = sqlite3_column_blob(st, 0);
      *buf = malloc(n + 1);
      if (*buf) {
        if (n) memcpy(*buf, p, n);
        (*buf)[n] = 0;
        *len = n;
      } else {
        rc = CD_DB_ERROR;
      }
    }
    sqlite3_finalize(st);
  }
  pthread_mutex_unlock(&l->mu);
  return rc;
}

/* Appends the ids the query selects (id, bytes) to *ids; with keep_bytes,
 * only until the bytes kept are within it. */
static int collect(lite *l, const char *select, double arg, long long keep_bytes, char (**ids)[33],
                   int *n, int *cap) {
  sqlite3_stmt *st = prep(l, select);
  if (!st) return CD_DB_ERROR;
  sqlite3_bind_double(st, 1, arg);
  long long total = 0;
  if (keep_bytes > 0) {
    sqlite3_stmt *s2 = prep(l, "SELECT coalesce(sum(bytes), 0) FROM jobs");
    if (s2 && sqlite3_step(s2) == SQLITE_ROW) total = sqlite3_column_int64(s2, 0);
    sqlite3_finalize(s2);
  }
  int rc = CD_DB_OK;
  while (rc == CD_DB_OK && sqlite3_step(st) == SQLITE_ROW) {
    if (keep_bytes > 0 && total <= keep_bytes) break;
    total -= sqlite3_column_int64(st, 1);
    if (*n == *cap) {
      *cap = *cap ? 2 * *cap : 16;
      char(*g)[33] = realloc(*ids, (size_t)*cap * sizeof *g);
      if (!g) {
        rc = CD_DB_ERROR;
        break;
      }
      *ids = g;
    }
    copy_col(st, 0, (*ids)[*n], 33);
    (*n)++;
  }
  sqlite3_finalize(st);
  return rc;
}

/* Moves jobs from..n-1 of ids to the gone table with the reason. */
static int bury(lite *l, char (*ids)[33], int from, int n, const char *reason) {
  int rc = CD_DB_OK;
  const double now = unix_now();
  for (int i = from; rc == CD_DB_OK && i < n; i++) {
    sqlite3_stmt *st = prep(l, "INSERT OR REPLACE INTO gone(id, removed, reason) VALUES(?, ?, ?)");
    if (st) {
      text(st, 1, ids[i]);
      sqlite3_bind_double(st, 2, now);
      text(st, 3, reason);
    }
    rc = run(l, st);
    st = rc == CD_DB_OK ? prep(l, "DELETE FROM jobs WHERE id = ?") : NULL;
    if (st) text(st, 1, ids[i]);
    if (rc == CD_DB_OK) rc = run(l, st);
  }
  return rc;
}

static int lite_retain(cd_db *db, double before, long long keep_bytes, double grace_s,
                       char (**ids)[33], int *n) {
  lite *l = (lite *)db;
  *ids = NULL;
  *n = 0;
  int cap = 0;
  /* one process: the database's clock is this one */
  const double recent = unix_now() - grace_s;
  pthread_mutex_lock(&l->mu);
  int rc = exec(l, "BEGIN IMMEDIATE");
  if (rc == CD_DB_OK && before > 0)
    rc = collect(l, "SELECT id, bytes FROM jobs WHERE state IN (2, 3) AND finished < ?",
                 before < recent ? before : recent, 0, ids, n, &cap);
  if (rc == CD_DB_OK)
    rc = bury(l, *ids, 0, *n, "finished longer ago than this server keeps results (--keep-days)");
  const int by_age = *n;
  if (rc == CD_DB_OK && keep_bytes > 0)
    rc = collect(l,
                 /* one that ended within the grace counts, but stays */
                 "SELECT id, bytes FROM jobs WHERE state IN (2, 3) AND finished < ?"
                 " ORDER BY finished, id",
                 recent, keep_bytes, ids, n, &cap);
  if (rc == CD_DB_OK)
    rc = bury(l, *ids, by_age, *n,
              "the oldest finished results were removed to stay within --keep-bytes");
  rc = finish_tx(l, rc);
  pthread_mutex_unlock(&l->mu);
  if (rc != CD_DB_OK) {
    free(*ids);
    *ids = NULL;
    *n = 0;
  }
  return rc;
}

static int lite_stats(cd_db *db, long long *bytes, long *unfinished, long *running) {
  lite *l = (lite *)db;
  pthread_mutex_lock(&l->mu);
  int rc = CD_DB_ERROR;
  sqlite3_stmt *st = prep(l, "SELECT coalesce(sum(bytes), 0), coalesce(sum(state IN (0, 1)), 0),"
                             " coalesce(sum(state = 1), 0) FROM jobs");
  if (st) {
    if (sqlite3_step(st) == SQLITE_ROW) {
      *bytes = sqlite3_column_int64(st, 0);
      *unfinished = (long)sqlite3_column_int64(st, 1);
      *running = (long)sqlite3_column_int64(st, 2);
      rc = CD_DB_OK;
    } else {
      rc = fail(l, sqlite3_errcode(l->h));
    }
    sqlite3_finalize(st);
  }
  pthread_mutex_unlock(&l->mu);
  return rc;
}

static int lite_ping(cd_db *db) {
  lite *l = (lite *)db;
  pthread_mutex_lock(&l->mu);
  int rc = exec(l, "SELECT 1");
  pthread_mutex_unlock(&l->mu);
  return rc;
}

static int lite_progress(cd_db *db, int n, const char (*ids)[33], const int *attempts,
                         const double *fractions) {
  lite *l = (lite *)db;
  if (n <= 0) return CD_DB_OK;
  pthread_mutex_lock(&l->mu);
  int rc = exec(l, "BEGIN IMMEDIATE");
  if (rc == CD_DB_OK) {
    sqlite3_stmt *st = prep(l, "UPDATE jobs SET progress = ?1 WHERE id = ?2 AND attempts = ?3"
                               " AND state = 1 AND progress < ?1");
    if (!st) rc = CD_DB_ERROR;
    for (int i = 0; rc == CD_DB_OK && i < n; i++) {
      sqlite3_bind_double(st, 1, fractions[i]);
      text(st, 2, ids[i]);
      sqlite3_bind_int(st, 3, attempts[i]);
      int s = sqlite3_step(st);
      if (s != SQLITE_DONE) rc = fail(l, s);
      sqlite3_reset(st);
    }
    sqlite3_finalize(st);
    rc = finish_tx(l, rc);
  }
  pthread_mutex_unlock(&l->mu);
  return rc;
}

static const cd_db_ops lite_ops = {
    "sqlite",      lite_close,    lite_job_add, lite_job_drop, lite_job_start,
    lite_job_end,  lite_job_fail, lite_job_get, lite_job_find, lite_unfinished,
    lite_blob_put, lite_blob_get, lite_retain,  lite_stats,    lite_ping,
    NULL,          NULL,          NULL,         lite_progress, NULL,
    NULL,
};

/* One integer PRAGMA; -1 when the file cannot be read as a database. */
static long long pragma_int(lite *l, const char *sql) {
  sqlite3_stmt *st = NULL;
  long long v = -1;
  if (sqlite3_prepare_v2(l->h, sql, -1, &st, NULL) == SQLITE_OK && sqlite3_step(st) == SQLITE_ROW)
    v = sqlite3_column_int64(st, 0);
  sqlite3_finalize(st);
  return v;
}

/* Checks that the file is cranedyn's, intact and not newer, then migrates
 * it. 0 ok, else the message in err. */
static int check_and_migrate(lite *l, char *err, size_t errlen) {
  const char *f = l->base.where;
  long long app = pragma_int(l, "PRAGMA application_id");
  if (app < 0) {
    snprintf(err, errlen,
             "%s cannot be read as a database (%s): it is a foreign or damaged file; move it "
             "away (or restore a backup) and start again",
             f, sqlite3_errmsg(l->h));
    return -1;
  }
  long long ver = pragma_int(l, "PRAGMA user_version");
  long long tables = pragma_int(l, "SELECT count(*) FROM sqlite_master");
  if ((app != 0 && app != APP_ID) || (app == 0 && tables > 0)) {
    snprintf(err, errlen,
             "%s is an SQLite database of another application (application_id %#llx, %lld "
             "tables), not cranedyn's; point --data at another folder",
             f, app, tables);
    return -1;
  }
  if (ver < 0) {
    snprintf(err, errlen,
             "%s: its schema version cannot be read (%s); restore a backup or move it away and "
             "start again",
             f, sqlite3_errmsg(l->h));
    return -1;
  }
  if (ver > CD_DB_SCHEMA) {
    snprintf(err, errlen,
             "%s has schema version %lld, newer than this crane-server's %d: run a newer "
             "crane-server on it (a database is never downgraded)",
             f, ver, (int)CD_DB_SCHEMA);
    return -1;
  }
  sqlite3_stmt *st = NULL;
  char msg[256] = "";
  if (sqlite3_prepare_v2(l->h, "PRAGMA quick_check", -1, &st, NULL) == SQLITE_OK) {
    if (sqlite3_step(st) == SQLITE_ROW)
      copy_col(st, 0, msg, sizeof msg);
    else
      snprintf(msg, sizeof msg, "%s", sqlite3_errmsg(l->h));
  } else {
    snprintf(msg, sizeof msg, "%s", sqlite3_errmsg(l->h));
  }
  sqlite3_finalize(st);
  if (strcmp(msg, "ok") != 0) {
    snprintf(err, errlen,
             "%s is damaged (integrity check: %s); restore a backup or move it away and start "
             "again",
             f, msg);
    return -1;
  }
  if (exec(l, "PRAGMA journal_mode = WAL") || exec(l, "PRAGMA synchronous = FULL") ||
      exec(l, "PRAGMA foreign_keys = ON")) {
    snprintf(err, errlen, "%s", l->base.err);
    return -1;
  }
  const int nmig = (int)(sizeof migrations / sizeof migrations[0]);
  for (int v = (int)ver; v < nmig; v++) {
    char set[96];
    snprintf(set, sizeof set, "PRAGMA user_version = %d; PRAGMA application_id = %d", v + 1,
             APP_ID);
    int rc = exec(l, "BEGIN IMMEDIATE");
    if (rc == CD_DB_OK) rc = exec(l, migrations[v]);
    if (rc == CD_DB_OK) rc = exec(l, set);
    rc = finish_tx(l, rc);
    if (rc != CD_DB_OK) {
      snprintf(err, errlen, "migrating %s to schema version %d: %s", f, v + 1, l->base.err);
      return -1;
    }
  }
  return 0;
}

cd_db *cd_db_open_sqlite(const char *dir, char *err, size_t errlen) {
  if (mkdir(dir, 0750) != 0 && errno != EEXIST) {
    snprintf(err, errlen, "cannot create the data folder %s: %s", dir, strerror(errno));
    return NULL;
  }
  lite *l = calloc(1, sizeof *l);
  if (!l) {
    snprintf(err, errlen, "out of memory");
    return NULL;
  }
  l->lock_fd = -1;
  l->base.ops = &lite_ops;
  snprintf(l->base.where, sizeof l->base.where, "%s/cranedyn.db", dir);
  pthread_mutex_init(&l->mu, NULL);
  /* one server a folder: its jobs are taken up at start as orphans */
  char lock[300];
  snprintf(lock, sizeof lock, "%s/cranedyn.lock", dir);
  l->lock_fd = open(lock, O_RDWR | O_CREAT | O_CLOEXEC, 0640);
  if (l->lock_fd < 0 || flock(l->lock_fd, LOCK_EX | LOCK_NB) != 0) {
    int e = errno;
    char pid[32] = "?";
    ssize_t n = l->lock_fd >= 0 ? pread(l->lock_fd, pid, sizeof pid - 1, 0) : -1;
    pid[n > 0 ? n : 1] = 0;
    pid[strcspn(pid, "\n")] = 0;
    if (e == EWOULDBLOCK)
      snprintf(err, errlen,
               "%s is in use by another crane-server (pid %s): one server a data "
               "folder",
               dir, pid);
    else
      snprintf(err, errlen, "cannot lock %s: %s", lock, strerror(e));
    lite_close(&l->base);
    return NULL;
  }
  char pid[32];
  int pl = snprintf(pid, sizeof pid, "%ld\n", (long)getpid());
  if (ftruncate(l->lock_fd, 0) != 0 || pwrite(l->lock_fd, pid, (size_t)pl, 0) != pl) {
    /* the pid is only for the message above */
  }
  int rc = sqlite3_open_v2(l->base.where, &l->h,
                           SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, NULL);
  if (rc != SQLITE_OK) {
    snprintf(err, errlen, "cannot open %s: %s", l->base.where,
             l->h ? sqlite3_errmsg(l->h) : sqlite3_errstr(rc));
    lite_close(&l->base);
    return NULL;
  }
  sqlite3_busy_timeout(l->h, 5000);
  sqlite3_extended_result_codes(l->h, 0);
  if (check_and_migrate(l, err, errlen) != 0) {
    lite_close(&l->base);
    return NULL;
  }
  return &l->base;
}

void cd_db_job_free(cd_db_job *j) {
  free(j->spec);
  j->spec = NULL;
}
