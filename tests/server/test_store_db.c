/* The SQLite backend of the durable store, through its table of
 * operations: a job's life (add, start, end with blobs), fencing (an end
 * carrying an old attempt matches nothing), content addressing, the jobs
 * left unfinished, retention (oldest finished first, never an unfinished
 * one; removed ids read as gone with the reason), and reopening. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "store_db.h"
#include "test.h"

/* A fresh folder under build/test-out for one test. */
static void folder(char *dir, size_t n, const char *name) {
  snprintf(dir, n, "build/test-out/store-unit-%s-%ld", name, (long)getpid());
  char cmd[400];
  snprintf(cmd, sizeof cmd, "rm -rf '%s' && mkdir -p build/test-out", dir);
  if (system(cmd) != 0) return;
}

static int add(cd_db *db, const char *id, const char *hash, const char *spec) {
  cd_db_job j;
  memset(&j, 0, sizeof j);
  snprintf(j.id, sizeof j.id, "%s", id);
  j.kind = CD_DB_SIM;
  j.spec = (char *)spec;
  j.spec_len = strlen(spec);
  snprintf(j.hash, sizeof j.hash, "%s", hash);
  snprintf(j.build, sizeof j.build, "b1");
  return db->ops->job_add(db, &j);
}

TEST(store_db_fences_a_stale_end_and_keeps_the_newer_attempt) {
  char dir[256], err[512];
  folder(dir, sizeof dir, "fence");
  cd_db *db = cd_db_open_sqlite(dir, err, sizeof err);
  CHECK_MSG(db != NULL, "%s", err);
  if (!db) return;
  CHECK(add(db, "a1", "h1", "{\"spec\":1}") == CD_DB_OK);
  int a1 = 0, a2 = 0;
  CHECK(db->ops->job_start(db, "a1", &a1) == CD_DB_OK && a1 == 1);
  CHECK(db->ops->job_start(db, "a1", &a2) == CD_DB_OK && a2 == 2); /* taken over */
  cd_db_blob old = {"result", "old", 3}, neu = {"result", "new", 3};
  CHECK(db->ops->job_end(db, "a1", a1, CD_DB_DONE, NULL, &old, 1) == CD_DB_STALE);
  CHECK(db->ops->job_end(db, "a1", a2, CD_DB_DONE, NULL, &neu, 1) == CD_DB_OK);
  CHECK(db->ops->job_end(db, "a1", a2, CD_DB_FAILED, "late", NULL, 0) == CD_DB_STALE);
  char *b = NULL;
  size_t n = 0;
  CHECK(db->ops->blob_get(db, "a1", "result", &b, &n) == CD_DB_OK && n == 3 && b &&
        !memcmp(b, "new", 3));
  free(b);
  cd_db_job j;
  CHECK(db->ops->job_get(db, "a1", &j) == CD_DB_OK && j.state == CD_DB_DONE && j.attempts == 2 &&
        j.progress == 1.0 && !strcmp(j.spec, "{\"spec\":1}"));
  cd_db_job_free(&j);
  char id[33];
  CHECK(db->ops->job_find(db, CD_DB_SIM, "h1", "b1", id) == CD_DB_OK && !strcmp(id, "a1"));
  CHECK(db->ops->job_find(db, CD_DB_SIM, "h1", "b2", id) == CD_DB_ABSENT); /* another build */
  CHECK(db->ops->job_get(db, "nope", &j) == CD_DB_ABSENT);
  db->ops->close(db);
}

TEST(store_db_retention_removes_the_oldest_finished_and_says_why) {
  char dir[256], err[512];
  folder(dir, sizeof dir, "keep");
  cd_db *db = cd_db_open_sqlite(dir, err, sizeof err);
  CHECK_MSG(db != NULL, "%s", err);
  if (!db) return;
  static char big[4000];
  memset(big, 'x', sizeof big);
  cd_db_blob r = {"result", big, sizeof big};
  const char *ids[4] = {"j0", "j1", "j2", "j3"};
  for (int i = 0; i < 4; i++) {
    int a = 0;
    CHECK(add(db, ids[i], "h", "{}") == CD_DB_OK);
    if (i < 3) { /* j3 stays queued */
      CHECK(db->ops->job_start(db, ids[i], &a) == CD_DB_OK);
      CHECK(db->ops->job_end(db, ids[i], a, CD_DB_DONE, NULL, &r, 1) == CD_DB_OK);
    }
    usleep(2000); /* distinct finish times */
  }
  long long bytes = 0;
  long unfinished = 0, running = -1;
  CHECK(db->ops->stats(db, &bytes, &unfinished, &running) == CD_DB_OK && unfinished == 1 &&
        running == 0 && bytes == 3 * (4000 + 2) + 2);
  char(*gone)[33] = NULL;
  int n = 0;
  /* within the grace (an hour) nothing goes, whatever the bound */
  CHECK(db->ops->retain(db, 0, 1, 3600, &gone, &n) == CD_DB_OK && n == 0);
  free(gone);
  CHECK(db->ops->retain(db, 1e12, 0, 3600, &gone, &n) == CD_DB_OK && n == 0);
  free(gone);
  /* room for two finished results: the oldest one goes */
  CHECK(db->ops->retain(db, 0, 2 * 4002 + 2, 0, &gone, &n) == CD_DB_OK && n == 1 &&
        !strcmp(gone[0], "j0"));
  free(gone);
  cd_db_job j;
  CHECK(db->ops->job_get(db, "j0", &j) == CD_DB_GONE && j.removed > 0 &&
        strstr(j.removed_why, "--keep-bytes"));
  CHECK(db->ops->job_get(db, "j1", &j) == CD_DB_OK);
  cd_db_job_free(&j);
  /* no bound small enough removes the unfinished one */
  CHECK(db->ops->retain(db, 0, 1, 0, &gone, &n) == CD_DB_OK && n == 2);
  free(gone);
  CHECK(db->ops->job_get(db, "j3", &j) == CD_DB_OK && j.state == CD_DB_QUEUED);
  cd_db_job_free(&j);
  db->ops->close(db);
  /* reopened: the queued job is listed as unfinished, the gone stay gone */
  db = cd_db_open_sqlite(dir, err, sizeof err);
  CHECK_MSG(db != NULL, "%s", err);
  if (!db) return;
  cd_db_job *u = NULL;
  int nu = 0;
  CHECK(db->ops->unfinished(db, &u, &nu) == CD_DB_OK && nu == 1 && !strcmp(u[0].id, "j3"));
  for (int i = 0; i < nu; i++) cd_db_job_free(&u[i]);
  free(u);
  CHECK(db->ops->job_get(db, "j2", &j) == CD_DB_GONE);
  db->ops->close(db);
}

TEST(store_db_one_server_a_folder) {
  char dir[256], err[512];
  folder(dir, sizeof dir, "lock");
  cd_db *db = cd_db_open_sqlite(dir, err, sizeof err);
  CHECK_MSG(db != NULL, "%s", err);
  cd_db *two = cd_db_open_sqlite(dir, err, sizeof err);
  CHECK(two == NULL && strstr(err, "in use by another crane-server"));
  if (db) db->ops->close(db);
  two = cd_db_open_sqlite(dir, err, sizeof err); /* free again once closed */
  CHECK_MSG(two != NULL, "%s", err);
  if (two) two->ops->close(two);
}
