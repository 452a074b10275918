/* Studies: the expansion of a grid of parameters into variant specs, and a
 * 3 x 2 study whose six runs equal six single runs of specs made by hand. */
#include <cJSON.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cdutil.h"
#include "test.h"
#include "util.h"

/* The reference crane with every SDE's z stiffness c, the load at point and
 * t_end shortened, edited directly (not through the study's paths). */
static char *hand_made(double c, const char *point, double t_end) {
  char *text = tu_read_file("data/paper-crane.json", NULL);
  cJSON *root = cJSON_Parse(text);
  free(text);
  cJSON *sde;
  cJSON_ArrayForEach(sde, cJSON_GetObjectItem(cJSON_GetObjectItem(root, "base"), "sdes"))
      cJSON_ReplaceItemInObject(cJSON_GetObjectItem(sde, "z"), "c", cJSON_CreateNumber(c));
  cJSON_ReplaceItemInObject(cJSON_GetArrayItem(cJSON_GetObjectItem(root, "loads"), 0), "point",
                            cJSON_CreateString(point));
  cJSON_ReplaceItemInObject(cJSON_GetObjectItem(root, "simulation"), "t_end",
                            cJSON_CreateNumber(t_end));
  char *json = cJSON_PrintUnformatted(root);
  cJSON_Delete(root);
  return json;
}

/* Runs a spec text; the result in *r (caller frees), its model returned. */
static cd_model *run(const char *json, cd_result *r) {
  cd_model *m = tu_model_from_json(json);
  if (!m) return NULL;
  cd_data *d = cd_data_new(m);
  CHECK(cd_simulate(m, d, r, NULL) == CD_OK);
  cd_data_free(d);
  return m;
}

TEST(study_grid_equals_single_runs) {
  const char *study = "{\"name\": \"t\", \"base\": \"reference\", \"vary\": ["
                      "{\"path\": \"base.sdes[*].z.c\", \"values\": [5e6, 1e6, 5e5]},"
                      "{\"path\": \"loads[0].point\", \"values\": [\"P1\", \"P2\"]},"
                      "{\"path\": \"simulation.t_end\", \"values\": [1.5]}]}";
  cd_study st;
  cd_errors err;
  cd_errors_init(&err);
  CHECK(cd_study_parse(study, strlen(study), NULL, &st, &err) == CD_OK);
  CHECK(st.nvariant == 6);
  CHECK(st.ntwin == 2); /* rigid twins differ only by the load point */
  const double cs[3] = {5e6, 1e6, 5e5};
  const char *pts[2] = {"P1", "P2"};
  cd_study_item items[6] = {{0}}, twins[2] = {{0}};
  cd_result rs[6], rt[2];
  cd_model *ms[6] = {0}, *mt[2] = {0};
  for (int i = 0; i < st.nvariant && i < 6; i++) {
    cd_result single;
    char *json = hand_made(cs[i / 2], pts[i % 2], 1.5);
    cd_model *m1 = run(json, &single);
    free(json);
    ms[i] = run(st.v[i].spec_json, &rs[i]);
    items[i] = (cd_study_item){.m = ms[i], .r = &rs[i], .status = CD_OK, .message = ""};
    CHECK(m1 && ms[i]);
    if (!m1 || !ms[i]) continue;
    /* identical to the last bit: same spec values, same engine */
    CHECK(single.n == rs[i].n);
    CHECK(memcmp(single.points, rs[i].points, sizeof(double) * 3 * single.n * single.npoint) == 0);
    CHECK(memcmp(single.P, rs[i].P, sizeof(double) * single.n * single.ndrive) == 0);
    CHECK(memcmp(single.sde, rs[i].sde, sizeof(double) * 3 * single.n * single.nsde) == 0);
    cd_result_free(&single);
    cd_model_free(m1);
  }
  for (int t = 0; t < st.ntwin && t < 2; t++) {
    mt[t] = run(st.twin_json[t], &rt[t]);
    twins[t] = (cd_study_item){.m = mt[t], .r = &rt[t], .status = CD_OK, .message = ""};
  }
  /* deviations from the rigid twin grow as the supports soften */
  double dev[3];
  for (int k = 0; k < 3; k++) dev[k] = cd_result_deviation(&rs[2 * k], &rt[st.v[2 * k].twin], NULL);
  CHECK(dev[0] > 0 && dev[0] < dev[1] && dev[1] < dev[2]);
  size_t len = 0;
  char *out = cd_study_json(&st, items, twins, &len);
  cJSON *o = out ? cJSON_Parse(out) : NULL;
  CHECK(o != NULL);
  CHECK(cJSON_GetArraySize(cJSON_GetObjectItem(o, "variants")) == 6);
  const cJSON *v0 = cJSON_GetArrayItem(cJSON_GetObjectItem(o, "variants"), 0);
  CHECK(!strcmp(cJSON_GetObjectItem(v0, "label")->valuestring, "z.c=5e+06, point=P1, t_end=1.5"));
  CHECK_NEAR(
      cJSON_GetObjectItem(cJSON_GetObjectItem(v0, "deviation_from_rigid"), "max")->valuedouble,
      dev[0], 0);
  cJSON_Delete(o);
  free(out);
  for (int i = 0; i < 6; i++) cd_result_free(&rs[i]), cd_model_free(ms[i]);
  for (int t = 0; t < 2; t++) cd_result_free(&rt[t]), cd_model_free(mt[t]);
  cd_study_free(&st);
  cd_errors_free(&err);
}

TEST(study_errors_name_their_paths) {
  const char *bad =
      "{\"vary\": [{\"path\": \"links[nosuch].mass\", \"values\": [1]},"
      "{\"path\": \"base.mass\", \"values\": [-5]}, {\"values\": [1]}], \"bogus\": 1}";
  cd_study st;
  cd_errors err;
  cd_errors_init(&err);
  CHECK(cd_study_parse(bad, strlen(bad), NULL, &st, &err) == CD_ESPEC);
  int unknown = 0, nopath = 0;
  for (int i = 0; i < err.n; i++) {
    unknown += !strcmp(err.e[i].path, "bogus");
    nopath += !strcmp(err.e[i].path, "vary[2].path");
  }
  CHECK(unknown == 1 && nopath == 1);
  cd_errors_free(&err);
  /* a value that breaks the spec is reported with the variant's path */
  const char *neg = "{\"vary\": [{\"path\": \"base.mass\", \"values\": [12000, -5]}]}";
  cd_errors_init(&err);
  CHECK(cd_study_parse(neg, strlen(neg), NULL, &st, &err) == CD_ESPEC);
  CHECK(err.n >= 1 && !strcmp(err.e[0].path, "variants[1].base.mass"));
  cd_errors_free(&err);
  /* a path that selects nothing */
  const char *none = "{\"vary\": [{\"path\": \"links[nosuch].mass\", \"values\": [1]}]}";
  cd_errors_init(&err);
  CHECK(cd_study_parse(none, strlen(none), NULL, &st, &err) == CD_ESPEC);
  CHECK(err.n >= 1 && strstr(err.e[0].rule, "selects no element"));
  cd_errors_free(&err);
}

/* A study without parameters fails even when err is too full to list why
 * (it used to give one variant of the base, or calloc(0) with "zip"). */
TEST(study_without_vary_fails_with_full_errors) {
  const char *const texts[] = {"{}", "{\"combine\": \"zip\"}"};
  for (int t = 0; t < 2; t++) {
    cd_errors err;
    cd_errors_init(&err);
    int n = -1;
    while (err.n != n) {
      n = err.n;
      cd_errors_add(&err, "", "filler");
    }
    cd_study st;
    CHECK(cd_study_parse(texts[t], strlen(texts[t]), NULL, &st, &err) == CD_ESPEC);
    CHECK(st.nvariant == 0);
    cd_errors_free(&err);
  }
}

TEST(study_builtins_parse) {
  int n;
  const char *const *names = cd_study_builtin_names(&n);
  CHECK(n == 2);
  for (int i = 0; i < n; i++) {
    const char *j = cd_study_builtin_json(names[i]);
    cd_study st;
    cd_errors err;
    cd_errors_init(&err);
    CHECK(j && cd_study_parse(j, strlen(j), NULL, &st, &err) == CD_OK);
    CHECK(st.nvariant == (i == 0 ? 2 : 6));
    cd_study_free(&st);
    cd_errors_free(&err);
  }
}

/* The one study-item runner (cranesim study and the service use it): a run
 * equals a single run of the variant's spec to the last bit, and a spec
 * that breaks a rule is CD_ESPEC with "path: rule" and nothing compiled. */
TEST(study_run_item_runs_and_reports) {
  const char *study = "{\"name\": \"t\", \"base\": \"reference\", \"vary\": ["
                      "{\"path\": \"simulation.t_end\", \"values\": [0.5]}]}";
  cd_study st;
  cd_errors err;
  cd_errors_init(&err);
  CHECK(cd_study_parse(study, strlen(study), NULL, &st, &err) == CD_OK);
  CHECK(st.nvariant == 1 && st.ntwin == 1);
  cd_study_run a;
  cd_study_run_item(&st, 0, NULL, &a);
  cd_result single;
  cd_model *m1 = run(st.v[0].spec_json, &single);
  CHECK(a.item.status == CD_OK && a.item.m == a.m && a.item.r == &a.r && m1);
  if (a.item.status == CD_OK && m1) {
    CHECK(single.n == a.r.n && single.n > 0);
    CHECK(memcmp(single.points, a.r.points, sizeof(double) * 3 * single.n * single.npoint) == 0);
    CHECK(memcmp(single.P, a.r.P, sizeof(double) * single.n * single.ndrive) == 0);
  }
  cd_result_free(&single);
  cd_model_free(m1);
  cd_study_run_free(&a);
  /* the twin is run 1: rigid supports */
  cd_study_run_item(&st, 1, NULL, &a);
  CHECK(a.item.status == CD_OK && a.r.nsde == 0);
  cd_study_run_free(&a);
  /* a spec that breaks a rule (set in place of the variant's) */
  cJSON *root = cJSON_Parse(st.v[0].spec_json);
  cJSON_ReplaceItemInObject(cJSON_GetObjectItem(root, "simulation"), "t_end",
                            cJSON_CreateNumber(-1));
  char *bad = cJSON_PrintUnformatted(root);
  cJSON_Delete(root);
  char *kept = st.v[0].spec_json;
  st.v[0].spec_json = bad;
  cd_study_run_item(&st, 0, NULL, &a);
  CHECK(a.item.status == CD_ESPEC);
  CHECK(a.item.m == NULL && a.item.r == NULL);
  CHECK(!strncmp(a.item.message, "simulation.t_end: ", 18));
  cd_study_run_free(&a);
  st.v[0].spec_json = kept;
  free(bad);
  cd_study_free(&st);
  cd_errors_free(&err);
}

/* Drops the summary's engine_ms (wall time, differs between runs). */
static void strip_engine_ms(cJSON *o) {
  if (!o) return;
  cJSON_DeleteItemFromObject(o, "engine_ms");
  for (cJSON *c = o->child; c; c = c->next) strip_engine_ms(c);
}

typedef struct {
  cd_study_runs *rs;
  int n;
  int next; /* taken with an atomic add */
} lanes;

static void *lane_run(void *arg) {
  lanes *l = arg;
  for (int k; (k = __atomic_fetch_add(&l->next, 1, __ATOMIC_SEQ_CST)) < l->n;)
    cd_study_runs_run(l->rs, cd_study_runs_order(l->rs, k));
  return NULL;
}

/* cd_study_write's output appended to a cd_buf. */
static int collect(void *ctx, const char *p, size_t n) {
  cd_buf_put(ctx, p, n);
  return ((cd_buf *)ctx)->oom ? -1 : 0;
}

/* A study run in bounded memory (two threads, one variant keeping its
 * series) gives the comparison of the runs kept whole, drops the series
 * and models of the others, and runs a variant again for its whole result. */
TEST(study_bounded_runs_equal_whole_runs) {
  const char *study = "{\"name\": \"t\", \"base\": \"reference\", \"vary\": ["
                      "{\"path\": \"base.sdes[*].z.c\", \"values\": [5e6, 1e6, 5e5]},"
                      "{\"path\": \"loads[0].point\", \"values\": [\"P1\", \"P2\"]},"
                      "{\"path\": \"simulation.t_end\", \"values\": [1]}]}";
  cd_study st;
  cd_errors err;
  cd_errors_init(&err);
  CHECK(cd_study_parse(study, strlen(study), NULL, &st, &err) == CD_OK);
  cd_errors_free(&err);
  if (st.nvariant != 6 || st.ntwin != 2) return;
  /* every run whole, compared afterwards as before */
  cd_study_item items[8];
  cd_result res[8];
  cd_model *ms[8];
  for (int i = 0; i < 8; i++) {
    ms[i] = run(i < 6 ? st.v[i].spec_json : st.twin_json[i - 6], &res[i]);
    items[i] = (cd_study_item){.m = ms[i], .r = &res[i], .status = CD_OK, .message = ""};
  }
  char *whole = cd_study_json(&st, items, items + 6, NULL);
  /* bounded, on two threads */
  cd_study_runs *rs = cd_study_runs_new(&st, 1, NULL);
  CHECK(rs && cd_study_runs_count(rs) == 8);
  if (!rs) return;
  int seen[8] = {0};
  for (int k = 0; k < 8; k++) seen[cd_study_runs_order(rs, k)]++;
  for (int i = 0; i < 8; i++) CHECK(seen[i] == 1);
  /* each twin comes before its variants */
  for (int k = 0; k < 8; k++) {
    const int i = cd_study_runs_order(rs, k);
    if (i >= 6) continue;
    for (int j = k + 1; j < 8; j++) CHECK(cd_study_runs_order(rs, j) != 6 + st.v[i].twin);
  }
  lanes l = {rs, 8, 0};
  pthread_t a;
  const int started = pthread_create(&a, NULL, lane_run, &l) == 0;
  lane_run(&l);
  if (started) pthread_join(a, NULL);
  const cd_study_item *it = cd_study_runs_items(rs);
  char *bounded = cd_study_json(&st, it, it + 6, NULL);
  cJSON *x = cJSON_Parse(whole), *y = cJSON_Parse(bounded);
  strip_engine_ms(x);
  strip_engine_ms(y);
  CHECK(x && y && cJSON_Compare(x, y, 1));
  cJSON_Delete(x);
  cJSON_Delete(y);
  /* variant 0 (the first that ran) keeps its series, no other run does */
  CHECK(it[0].m && it[0].r->n == res[0].n);
  for (int i = 1; i < 8; i++) CHECK(!it[i].m && it[i].r && it[i].r->n == 0 && it[i].summary_json);
  for (int i = 0; i < 6; i++) {
    double per[T_MAX_POINTS];
    const double dev = cd_result_deviation(&res[i], &res[6 + st.v[i].twin], per);
    CHECK(it[i].deviation_json && it[i].deviation == dev);
    for (int k = 0; k < res[i].npoint; k++) CHECK(it[i].deviation_point[k] == per[k]);
  }
  /* written piece by piece: the same text */
  cd_buf pieces = {0};
  CHECK(cd_study_write(&st, it, it + 6, collect, &pieces) == 0);
  CHECK(pieces.p && bounded && !strcmp(pieces.p, bounded));
  cd_buf_free(&pieces);
  /* the comparison as the runs write it: the same text, whose summaries
   * the items give up */
  size_t blen = 0;
  char *own = cd_study_runs_json(rs, &blen);
  CHECK(own && bounded && !strcmp(own, bounded) && blen == strlen(bounded));
  CHECK(cd_study_runs_items(rs)[1].summary_json == NULL);
  free(own);
  /* variant 3 is run again for its whole result: the same series */
  size_t len = 0;
  char *again = cd_study_runs_result_json(rs, 3, &len);
  cd_json_opts jo = {0, 1};
  char *orig = cd_result_json(ms[3], &res[3], &jo, NULL);
  x = again ? cJSON_Parse(again) : NULL;
  y = cJSON_Parse(orig);
  strip_engine_ms(x);
  strip_engine_ms(y);
  CHECK(x && y && cJSON_Compare(x, y, 1));
  cJSON_Delete(x);
  cJSON_Delete(y);
  free(again);
  free(orig);
  free(whole);
  free(bounded);
  cd_study_runs_free(rs);
  for (int i = 0; i < 8; i++) cd_result_free(&res[i]), cd_model_free(ms[i]);
  cd_study_free(&st);
}
