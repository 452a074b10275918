/* The durable store: one interface (a table of operations, as SQLite's
 * VFS), one backend chosen at start (store_sqlite.c). The routes and the
 * workers call the cd_db_* wrappers and never see SQL; what is kept:
 *
 *   jobs   one row a simulation, study or report build: its spec text,
 *          spec hash, engine build, state, progress, attempts, timestamps,
 *          error; every state change is one transaction, and a worker's
 *          writes carry its attempt number (its lease), so a stale
 *          worker's late write matches nothing;
 *   blobs  named bytes of a job: "result" (JSON; the CSV is made from it when
 *          asked for, not stored), "meta" (timings,
 *          failure), "png:NAME", "chart:NAME", "report.pdf", a spread
 *          study's "limits" (its poster's --max-study-wall), ...;
 *   gone   ids removed by retention, with when and why (410 Gone).
 *
 * The schema is versioned: numbered migrations run at start; a database of
 * a newer version, a foreign file or a damaged one is refused with a
 * message naming the file and what is wrong. */
#ifndef CD_STORE_DB_H
#define CD_STORE_DB_H

#include <stddef.h>

typedef struct cd_db cd_db;

/* job kinds: a simulation, a study, one run of a study spread over a
 * fleet (a variant or a rigid twin: a job of its own in the shared queue) */
enum { CD_DB_SIM = 0, CD_DB_STUDY = 1, CD_DB_RUN = 2 };
enum { CD_DB_QUEUED, CD_DB_RUNNING, CD_DB_DONE, CD_DB_FAILED }; /* = cd_sim_state */

/* Result codes of the operations. */
enum {
  CD_DB_OK = 0,
  CD_DB_ABSENT = 1, /* no such id (never existed) */
  CD_DB_GONE = 2,   /* removed by retention: when and why in the job */
  CD_DB_STALE = 3,  /* the write's attempt is not the job's current one */
  CD_DB_FULL = -2,  /* the disk (or its quota) is full */
  CD_DB_ERROR = -1  /* anything else: message in cd_db_error */
};

typedef struct {
  char id[33];
  int kind;   /* CD_DB_SIM, CD_DB_STUDY */
  char *spec; /* the spec (or study) text as posted, malloc'd by reads */
  size_t spec_len;
  char hash[65];  /* of the canonical spec; "" for a study */
  char build[64]; /* engine build */
  int state;      /* CD_DB_* */
  double progress;
  int attempts;
  int render_all;                    /* every picture drawn at the end (?images=inline) */
  double created, started, finished; /* Unix s, 0 = not yet */
  char error[512];
  /* a study spread over a fleet: parts = its runs (0: run where it is
   * claimed, as on one process); a run: its study (parent), its index in
   * it (part: variants, then twins) and the run it needs first (dep: its
   * rigid twin's, "" none) */
  int parts, part;
  char parent[33], dep[33];
  /* when read as CD_DB_GONE */
  double removed;
  char removed_why[160];
} cd_db_job;

typedef struct {
  const char *name;
  const void *buf;
  size_t len;
} cd_db_blob;

typedef struct cd_db_ops {
  const char *name; /* "sqlite" */
  void (*close)(cd_db *db);
  /* Adds a queued job, committed before it returns. */
  int (*job_add)(cd_db *db, const cd_db_job *j);
  /* Drops a job that was never started (its 503 went out instead). */
  int (*job_drop)(cd_db *db, const char *id);
  /* queued -> running, attempts + 1; *attempt is the new lease. */
  int (*job_start)(cd_db *db, const char *id, int *attempt);
  /* Publishes the end (state DONE or FAILED, error, blobs) in one
   * transaction, if attempt is still the job's. */
  int (*job_end)(cd_db *db, const char *id, int attempt, int state, const char *error,
                 const cd_db_blob *blobs, int nblob);
  /* Fails a job for good (too many attempts). */
  int (*job_fail)(cd_db *db, const char *id, const char *error);
  /* The job (spec malloc'd into j->spec): CD_DB_OK, ABSENT or GONE. */
  int (*job_get)(cd_db *db, const char *id, cd_db_job *j);
  /* The newest finished job of this kind, spec hash and build (content
   * addressing): CD_DB_OK with its id, or ABSENT. */
  int (*job_find)(cd_db *db, int kind, const char *hash, const char *build, char id[33]);
  /* Every unfinished job, oldest first (malloc'd array, specs malloc'd). */
  int (*unfinished)(cd_db *db, cd_db_job **jobs, int *n);
  int (*blob_put)(cd_db *db, const char *id, const cd_db_blob *b);
  /* The blob (malloc'd, NUL terminated past len): OK or ABSENT. */
  int (*blob_get)(cd_db *db, const char *id, const char *name, char **buf, size_t *len);
  /* Removes finished jobs finished before `before` (Unix s; 0 = none),
   * then the oldest finished ones while the bytes kept exceed keep_bytes
   * (0 = no limit); never an unfinished job, nor one that finished less
   * than grace_s seconds ago by the database's clock (those still count
   * in the bytes kept). Their ids go to *ids (malloc'd, 33 bytes each)
   * for the caller's cache. */
  int (*retain)(cd_db *db, double before, long long keep_bytes, double grace_s, char (**ids)[33],
                int *n);
  /* Bytes of spec text and blobs kept, jobs queued or running, and of
   * them those running. */
  int (*stats)(cd_db *db, long long *bytes, long *unfinished, long *running);
  /* Is the database reachable? CD_DB_OK or an error. */
  int (*ping)(cd_db *db);
  /* A shared queue (NULL for a backend of one process, whose jobs run where
   * they were accepted): takes the oldest queued simulation, or one whose
   * lease ran out (*expired = 1), as this process's with a new attempt
   * and a lease of lease_s; CD_DB_OK with the job, ABSENT when none. */
  int (*claim)(cd_db *db, double lease_s, cd_db_job *j, int *expired);
  /* Renews the leases of every job this process runs. */
  int (*renew)(cd_db *db, double lease_s);
  /* Waits up to timeout_s for news: a job queued (*work = 1), jobs ended
   * (their ids, up to max, in ids: *nids), or wake_fd readable. */
  int (*wait)(cd_db *db, double timeout_s, int wake_fd, int *work, char (*ids)[33], int max,
              int *nids);
  /* Records how far n running jobs got (fractions[i] of job ids[i]), in
   * one transaction; each write is fenced on its attempt (a job ended, or
   * run by a newer attempt, is left alone) and only raises a job's
   * progress (a retried job shows the furthest any attempt got). On a
   * shared queue it renews the lease of the jobs it writes too. */
  int (*progress)(cd_db *db, int n, const char (*ids)[33], const int *attempts,
                  const double *fractions);
  /* A shared queue's study spread over the fleet (NULL for a backend of
   * one process): the study job (queued, with parts = n) and its n runs
   * (queued, each with its parent, part and dep) in one transaction, with
   * the study's blobs (its "limits": those of the instance it was posted
   * to). A run is claimed once its dep has ended; the study once all its
   * runs have (its job is then to write the comparison). */
  int (*study_add)(cd_db *db, const cd_db_job *study, const cd_db_job *runs, int n,
                   const cd_db_blob *blobs, int nblob);
  /* The runs of a spread study: how many ended, failed (ended with an
   * error: a run that did not end well or was given up), are running;
   * with ids (may be NULL) each run's id by its part (malloc'd, *n). */
  int (*study_parts)(cd_db *db, const char *study, int *ended, int *failed, int *running,
                     char (**ids)[33], int *n);
} cd_db_ops;

struct cd_db {
  const cd_db_ops *ops;
  char where[256]; /* the file or URL (without its password), for messages */
  char err[512];   /* the last error's message */
  double lease_s;  /* a shared queue's lease on a job, s (renewed while it runs) */
};

/* Opens DIR/cranedyn.db (creating DIR and the file, migrating the schema).
 * NULL with a message in err. */
cd_db *cd_db_open_sqlite(const char *dir, char *err, size_t errlen);
/* Connects to a PostgreSQL URL (postgresql://...), migrating the schema
 * (one instance at a time). NULL with a message in err. */
cd_db *cd_db_open_pg(const char *url, char *err, size_t errlen);

/* The schema version this build writes (and the newest it reads). */
enum { CD_DB_SCHEMA = 2 };

void cd_db_job_free(cd_db_job *j); /* frees j->spec */

#endif
