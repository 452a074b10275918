/* Result writer: JSON layout and units, exact numbers, CSV header, the
 * CSV made from the JSON. (Its speed is in make bench: result_bench.) */
#include "cranedyn.h"
#include "test.h"
#include "util.h"

#include <cJSON.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

static const double R2D = 180.0 / 3.14159265358979323846;

/* Deterministic pseudo-random double in [-1, 1) * scale. */
static double rnd(uint64_t *s, double scale) {
  *s = *s * 6364136223846793005ULL + 1442695040888963407ULL;
  return ((double)(*s >> 11) / 9007199254740992.0 * 2 - 1) * scale;
}

/* A result of n samples shaped after model m, filled with random values. */
static void fake_result(const cd_model *m, cd_result *r, int n, uint64_t seed) {
  const cd_spec *s = cd_model_spec(m);
  int ndrive = 0;
  for (int p = 1; p < s->nlink; p++) ndrive += s->link[p].driven;
  CHECK(cd_result_init(r, ndrive, s->nsde, s->npoint, CD_DEFAULT_MAX_EVENTS) == 0);
  r->n = n;
  r->nfull = cd_model_nfull(m);
  r->npoint = s->npoint;
  r->nsde = s->support == CD_SUPPORT_RIGID ? 0 : s->nsde;
  for (int p = 1; p < s->nlink; p++)
    if (s->link[p].driven) r->drive_link[r->ndrive++] = p;
  r->t = malloc(n * sizeof(double));
  r->q = malloc((size_t)n * r->nfull * sizeof(double));
  r->qd = malloc((size_t)n * r->nfull * sizeof(double));
  r->points = malloc((size_t)n * (r->npoint ? r->npoint : 1) * 3 * sizeof(double));
  r->P = malloc((size_t)n * (r->ndrive ? r->ndrive : 1) * sizeof(double));
  r->sde = malloc((size_t)n * (r->nsde ? r->nsde : 1) * 3 * sizeof(double));
  r->energy = malloc((size_t)n * CD_NENERGY * sizeof(double));
  for (int j = 0; j < n; j++) {
    r->t[j] = j * 0.01;
    for (int c = 0; c < r->nfull; c++) {
      r->q[(size_t)j * r->nfull + c] = rnd(&seed, 3);
      r->qd[(size_t)j * r->nfull + c] = rnd(&seed, 1);
    }
    for (int k = 0; k < r->npoint * 3; k++)
      r->points[(size_t)j * r->npoint * 3 + k] = rnd(&seed, 10);
    for (int k = 0; k < r->ndrive; k++) r->P[(size_t)j * r->ndrive + k] = rnd(&seed, 1e5);
    for (int k = 0; k < r->nsde * 3; k++) r->sde[(size_t)j * r->nsde * 3 + k] = rnd(&seed, 6e4);
    for (int e = 0; e < CD_NENERGY; e++) r->energy[(size_t)j * CD_NENERGY + e] = rnd(&seed, 5e4);
  }
  for (int k = 0; k < r->ndrive; k++)
    r->summary.drive[k].peak = -7350.91 - k, r->summary.drive[k].t = 3.67;
  for (int k = 0; k < r->nsde; k++)
    for (int a = 0; a < 3; a++) {
      r->summary.sde[k][a].min = -52833.044 + a;
      r->summary.sde[k][a].t_min = 0.5;
      r->summary.sde[k][a].max = 100 + k;
      r->summary.sde[k][a].t_max = 11;
    }
  r->summary.max_tilt = 0.03;
  r->summary.t_max_tilt = 4.5;
  for (int k = 0; k < r->npoint; k++) r->summary.point_excursion[k] = 8.5 + k;
  r->summary.iter_mean = 3.605;
  r->summary.iter_max = 4;
  r->summary.steps = 12000;
  r->summary.engine_ms = 89.7;
  r->summary.equilibrium_residual = 5.74e-08;
  r->summary.equilibrium_iterations = 12;
  r->summary.energy_balance_error = 0.000468;
  r->summary.energy_scale = 5.57e4;
  r->failure.status = CD_OK;
  r->failure.coord = -1;
}

/* 1 if the JSON array a holds exactly v[0], v[stride], ... times scale. */
static int series_equal(const cJSON *a, const double *v, int n, size_t stride, double scale) {
  if (!cJSON_IsArray(a) || cJSON_GetArraySize(a) != n) return 0;
  int i = 0;
  for (const cJSON *c = a->child; c; c = c->next, i++) {
    double want = v[(size_t)i * stride] * scale;
    if (!isfinite(want)) {
      if (!cJSON_IsNull(c)) return 0;
    } else if (!cJSON_IsNumber(c) || memcmp(&c->valuedouble, &want, sizeof want)) {
      return 0;
    }
  }
  return 1;
}

/* Member lookup by a '.'-separated path. */
static const cJSON *at(const cJSON *o, const char *path) {
  char buf[256];
  snprintf(buf, sizeof buf, "%s", path);
  char *save = NULL;
  for (char *k = strtok_r(buf, ".", &save); k && o; k = strtok_r(NULL, ".", &save))
    o = cJSON_GetObjectItemCaseSensitive(o, k);
  return o;
}

TEST(result_json_layout_units_exact) {
  cd_model *m = tu_reference_model();
  if (!m) return;
  const cd_spec *s = cd_model_spec(m);
  cd_result r;
  fake_result(m, &r, 50, 1);
  r.q[3 * r.nfull + 7] = NAN; /* boom at sample 3 */
  r.P[5 * r.ndrive + 1] = INFINITY;
  size_t len = 0;
  char *txt = cd_result_json(m, &r, NULL, &len);
  CHECK(txt != NULL && len == strlen(txt));
  cJSON *o = cJSON_ParseWithLength(txt, len);
  CHECK(o != NULL);
  if (!o) goto out;
  CHECK(series_equal(at(o, "t"), r.t, r.n, 1, 1));
  /* base coordinates: m, deg; chain: deg for revolute, m for prismatic */
  CHECK(series_equal(at(o, "q.x"), r.q + 0, r.n, r.nfull, 1));
  CHECK(series_equal(at(o, "q.psi"), r.q + 3, r.n, r.nfull, R2D));
  CHECK(series_equal(at(o, "q.phi"), r.q + 5, r.n, r.nfull, R2D));
  CHECK(series_equal(at(o, "q.column"), r.q + 6, r.n, r.nfull, R2D));
  CHECK(series_equal(at(o, "q.boom"), r.q + 7, r.n, r.nfull, R2D));
  CHECK(cJSON_IsNull(cJSON_GetArrayItem(at(o, "q.boom"), 3)));
  CHECK(series_equal(at(o, "q.telescope"), r.q + 9, r.n, r.nfull, 1));
  CHECK(series_equal(at(o, "q.grab"), r.q + 11, r.n, r.nfull, R2D));
  CHECK(series_equal(at(o, "qd.theta"), r.qd + 4, r.n, r.nfull, R2D));
  CHECK(series_equal(at(o, "qd.telescope"), r.qd + 9, r.n, r.nfull, 1));
  CHECK(cJSON_GetArraySize(at(o, "q")) == 12);
  /* points, drives (by link name), SDEs, energies */
  CHECK(series_equal(at(o, "points.Pk1.x"), r.points + 0, r.n, r.npoint * 3, 1));
  CHECK(series_equal(at(o, "points.C7.z"), r.points + 14, r.n, r.npoint * 3, 1));
  CHECK(cJSON_GetArraySize(at(o, "drives")) == 4);
  CHECK(series_equal(at(o, "drives.column"), r.P + 0, r.n, r.ndrive, 1));
  CHECK(series_equal(at(o, "drives.boom"), r.P + 1, r.n, r.ndrive, 1));
  CHECK(cJSON_IsNull(cJSON_GetArrayItem(at(o, "drives.boom"), 5)));
  CHECK(series_equal(at(o, "drives.telescope"), r.P + 3, r.n, r.ndrive, 1));
  CHECK(series_equal(at(o, "sdes.E3.y"), r.sde + 7, r.n, r.nsde * 3, 1));
  CHECK(series_equal(at(o, "sdes.E4.z"), r.sde + 11, r.n, r.nsde * 3, 1));
  CHECK(series_equal(at(o, "energy.balance"), r.energy + CD_E_BALANCE, r.n, CD_NENERGY, 1));
  CHECK(series_equal(at(o, "energy.work"), r.energy + CD_E_WORK, r.n, CD_NENERGY, 1));
  /* summary: names, degrees */
  CHECK(at(o, "summary.drives.arm.peak")->valuedouble == -7352.91);
  CHECK(at(o, "summary.drives.column.t")->valuedouble == 3.67);
  CHECK(at(o, "summary.sdes.E1.z.min")->valuedouble == -52833.044 + 2);
  CHECK(at(o, "summary.sdes.E2.x.max")->valuedouble == 101);
  CHECK(at(o, "summary.max_tilt")->valuedouble == 0.03 * R2D);
  CHECK(at(o, "summary.point_excursion.P2")->valuedouble == 11.5);
  CHECK(at(o, "summary.steps")->valuedouble == 12000);
  CHECK(at(o, "summary.iter_max")->valuedouble == 4);
  CHECK(at(o, "summary.equilibrium_residual")->valuedouble == 5.74e-08);
  CHECK(at(o, "summary.energy_scale")->valuedouble == 5.57e4);
  CHECK(at(o, "summary.engine_ms") && at(o, "summary.iter_mean") && at(o, "summary.t_max_tilt") &&
        at(o, "summary.equilibrium_iterations") && at(o, "summary.energy_balance_error"));
  /* meta, no failure */
  CHECK(!strcmp(at(o, "meta.engine")->valuestring, "cranedyn"));
  CHECK(!strcmp(at(o, "meta.version")->valuestring, CD_VERSION));
  CHECK(cJSON_IsString(at(o, "meta.build")) && at(o, "meta.build")->valuestring[0]);
  CHECK(!strcmp(at(o, "meta.spec_hash")->valuestring, s->hash_hex));
  CHECK(!strcmp(at(o, "meta.integrator.method")->valuestring, "newmark"));
  CHECK(at(o, "meta.integrator.beta")->valuedouble == 0.25 &&
        at(o, "meta.integrator.dt")->valuedouble == 0.001 &&
        at(o, "meta.integrator.max_iter")->valuedouble == 50 &&
        at(o, "meta.integrator.tol")->valuedouble == 1e-10);
  CHECK(at(o, "failure") == NULL);
  cJSON_Delete(o);
out:
  free(txt);
  cd_result_free(&r);
  cd_result_free(&r);
  cd_model_free(m);
}

TEST(result_json_failure_pretty_and_summary_only) {
  cd_model *m = tu_reference_model();
  if (!m) return;
  cd_result r;
  fake_result(m, &r, 7, 2);
  r.failure.status = CD_ENOCONV;
  r.failure.t = 3.25;
  r.failure.coord = 7; /* generalised coordinate 7: the boom (flexible base) */
  snprintf(r.failure.message, sizeof r.failure.message, "no \"convergence\"\n\tat\\");
  char *a = cd_result_json(m, &r, NULL, NULL);
  cd_json_opts pretty = {2, 1}, brief = {0, 0};
  char *b = cd_result_json(m, &r, &pretty, NULL);
  char *c = cd_result_json(m, &r, &brief, NULL);
  cJSON *oa = cJSON_Parse(a), *ob = cJSON_Parse(b), *oc = cJSON_Parse(c);
  CHECK(oa && ob && oc);
  if (oa && ob && oc) {
    CHECK(!strcmp(at(oa, "failure.status")->valuestring, "no_convergence"));
    CHECK(at(oa, "failure.t")->valuedouble == 3.25);
    CHECK(!strcmp(at(oa, "failure.coordinate")->valuestring, "boom"));
    CHECK(!strcmp(at(oa, "failure.message")->valuestring, "no \"convergence\"\n\tat\\"));
    /* pretty text holds the same document */
    CHECK(cJSON_Compare(oa, ob, 1));
    CHECK(strchr(b, '\n') != NULL && strstr(b, "\n  \"t\": [") != NULL);
    /* summary only: no series, the rest as before */
    CHECK(!at(oc, "t") && !at(oc, "q") && !at(oc, "points") && !at(oc, "energy"));
    CHECK(cJSON_Compare(at(oa, "summary"), at(oc, "summary"), 1));
    CHECK(cJSON_Compare(at(oa, "meta"), at(oc, "meta"), 1));
    CHECK(cJSON_Compare(at(oa, "failure"), at(oc, "failure"), 1));
  }
  cJSON_Delete(oa);
  cJSON_Delete(ob);
  cJSON_Delete(oc);
  free(a);
  free(b);
  free(c);
  /* no samples at all (a failure before t = 0) is still a document */
  cd_result_free(&r);
  char *d = cd_result_json(m, &r, NULL, NULL);
  cJSON *od = cJSON_Parse(d);
  CHECK(od && cJSON_GetArraySize(at(od, "t")) == 0 && cJSON_GetArraySize(at(od, "q.x")) == 0);
  cJSON_Delete(od);
  free(d);
  cd_model_free(m);
}

/* Rigid base, SDE with only a z element: no "sdes" in the result. */
TEST(result_json_rigid_has_no_sdes) {
  char *ref = tu_read_file("data/paper-crane.json", NULL);
  if (!ref) return;
  cJSON *root = cJSON_Parse(ref);
  cJSON_ReplaceItemInObject(cJSON_GetObjectItem(root, "base"), "support",
                            cJSON_CreateString("rigid"));
  char *txt = cJSON_PrintUnformatted(root);
  cd_model *m = tu_model_from_json(txt);
  if (m) {
    cd_result r;
    fake_result(m, &r, 3, 3);
    char *j = cd_result_json(m, &r, NULL, NULL);
    cJSON *o = cJSON_Parse(j);
    CHECK(o && !at(o, "sdes") && !at(o, "summary.sdes") && at(o, "q.x"));
    cJSON_Delete(o);
    free(j);
    cd_result_free(&r);
    cd_model_free(m);
  }
  cJSON_free(txt);
  cJSON_Delete(root);
  free(ref);
}

TEST(result_csv_header_and_rows) {
  cd_model *m = tu_reference_model();
  if (!m) return;
  cd_result r;
  fake_result(m, &r, 5, 4);
  r.energy[2 * CD_NENERGY + 1] = NAN;
  size_t len;
  char *csv = cd_result_csv(m, &r, &len);
  CHECK(csv && len == strlen(csv));
  const char *want = "t_s,x_m,y_m,z_m,psi_deg,theta_deg,phi_deg,column_deg,boom_deg,arm_deg,"
                     "telescope_m,hanger_deg,grab_deg,"
                     "Pk1_x_m,Pk1_y_m,Pk1_z_m,Pk2_x_m,Pk2_y_m,Pk2_z_m,P1_x_m,P1_y_m,P1_z_m,"
                     "P2_x_m,P2_y_m,P2_z_m,C7_x_m,C7_y_m,C7_z_m,"
                     "P_column_Nm,P_boom_Nm,P_arm_Nm,P_telescope_N,"
                     "E1_x_N,E1_y_N,E1_z_N,E2_x_N,E2_y_N,E2_z_N,E3_x_N,E3_y_N,E3_z_N,"
                     "E4_x_N,E4_y_N,E4_z_N,"
                     "E_kinetic_J,E_gravity_J,E_spring_J,E_dissipated_J,E_work_J,E_balance_J\n";
  CHECK(!strncmp(csv, want, strlen(want)));
  /* rows: one per sample, as many cells as the header, values exact */
  int ncol = 1;
  for (const char *c = want; *c != '\n'; c++) ncol += *c == ',';
  int rows = 0;
  const char *line = strchr(csv, '\n') + 1;
  while (*line) {
    const char *end = strchr(line, '\n');
    int cells = 1;
    for (const char *c = line; c < end; c++) cells += *c == ',';
    CHECK(cells == ncol);
    /* column 8 (boom_deg) and the last (E_balance_J) read back exactly */
    const char *c = line;
    for (int i = 0; i < 8; i++) c = strchr(c, ',') + 1;
    CHECK(strtod(c, NULL) == r.q[(size_t)rows * r.nfull + 7] * R2D);
    const char *last = end;
    while (last[-1] != ',') last--;
    CHECK(strtod(last, NULL) == r.energy[(size_t)rows * CD_NENERGY + CD_E_BALANCE]);
    if (rows == 2) CHECK(strstr(line, ",,") != NULL && strstr(line, ",,") < end);
    rows++;
    line = end + 1;
  }
  CHECK(rows == 5);
  free(csv);
  cd_result_free(&r);
  cd_model_free(m);
}

/* 1 if the CSV made from m's JSON of r (compact and pretty) is byte for
 * byte cd_result_csv of r. */
static int csv_of_json_is_csv(const cd_model *m, const cd_result *r) {
  size_t cl = 0;
  char *csv = cd_result_csv(m, r, &cl);
  int same = csv != NULL;
  for (int indent = 0; indent <= 2 && same; indent += 2) {
    cd_json_opts o = {indent, 1};
    size_t jl = 0, ol = 0;
    char *j = cd_result_json(m, r, &o, &jl);
    char *of = j ? cd_result_csv_of_json(m, j, jl, &ol) : NULL;
    same = of && ol == cl && !memcmp(of, csv, cl) && of[ol] == 0;
    free(of);
    free(j);
  }
  free(csv);
  return same;
}

TEST(result_csv_of_json_is_the_csv) {
  cd_model *m = tu_reference_model();
  if (!m) return;
  cd_result r;
  fake_result(m, &r, 9, 5);
  /* not finite: null in the JSON, an empty cell in the CSV */
  r.energy[2 * CD_NENERGY + 1] = NAN;
  r.q[3 * r.nfull] = INFINITY;
  r.points[5] = -INFINITY;
  r.P[4 * r.ndrive + 1] = NAN;
  r.sde[7] = NAN;
  r.t[8] = NAN;
  r.failure.status = CD_ENOCONV; /* a failed run's result has its failure after the series */
  r.failure.t = 0.08;
  snprintf(r.failure.message, sizeof r.failure.message, "a \"quoted\" [message], {with} brackets");
  CHECK(csv_of_json_is_csv(m, &r));
  /* a JSON not of this model's shape, or not a result, gives no CSV */
  size_t jl = 0, ol = 0;
  char *j = cd_result_json(m, &r, NULL, &jl);
  CHECK(j && !cd_result_csv_of_json(m, j, jl / 2, &ol)); /* cut short */
  cd_json_opts brief = {0, 0};
  char *b = cd_result_json(m, &r, &brief, &jl);
  CHECK(b && !cd_result_csv_of_json(m, b, jl, &ol)); /* no series */
  CHECK(!cd_result_csv_of_json(m, "{}", 2, &ol) && !cd_result_csv_of_json(m, "", 0, &ol));
  free(b);
  /* a series one sample short */
  char *q = strstr(j, "\"q\":{\"x\":[");
  CHECK(q != NULL);
  if (q) {
    char *first = q + strlen("\"q\":{\"x\":[");
    char *comma = strchr(first, ',');
    memmove(first, comma + 1, strlen(comma + 1) + 1);
    CHECK(!cd_result_csv_of_json(m, j, strlen(j), &ol));
  }
  free(j);
  /* no samples: the header alone */
  cd_result_free_series(&r);
  CHECK(csv_of_json_is_csv(m, &r));
  cd_result_free(&r);
  cd_model_free(m);
  /* rigid base (no SDE columns), SDEs with only some axes */
  char *ref = tu_read_file("data/paper-crane.json", NULL);
  if (!ref) return;
  for (int rigid = 0; rigid <= 1; rigid++) {
    cJSON *root = cJSON_Parse(ref);
    if (rigid)
      cJSON_ReplaceItemInObject(cJSON_GetObjectItem(root, "base"), "support",
                                cJSON_CreateString("rigid"));
    char *txt = cJSON_PrintUnformatted(root);
    cd_model *pm = tu_model_from_json(txt);
    CHECK(pm != NULL);
    if (pm) {
      fake_result(pm, &r, 4, 6 + (uint64_t)rigid);
      CHECK(csv_of_json_is_csv(pm, &r));
      cd_result_free(&r);
      cd_model_free(pm);
    }
    cJSON_free(txt);
    cJSON_Delete(root);
  }
  free(ref);
}

TEST(result_reference_run_size) {
  cd_model *m = tu_reference_model();
  if (!m) return;
  cd_data *d = cd_data_new(m);
  cd_result r;
  cd_status st = cd_simulate(m, d, &r, NULL);
  CHECK(st == CD_OK);
  size_t len = 0, clen = 0;
  char *txt = cd_result_json(m, &r, NULL, &len);
  char *csv = cd_result_csv(m, &r, &clen);
  CHECK(txt && csv && len == strlen(txt) && clen == strlen(csv));
  cJSON *o = cJSON_Parse(txt);
  CHECK(o != NULL);
  if (o) {
    /* 12 s sampled every 10 ms: 1201 samples from t = 0 to t = 12 */
    const cJSON *t = at(o, "t");
    CHECK(cJSON_GetArraySize(t) == 1201);
    CHECK(cJSON_GetArrayItem(t, 0)->valuedouble == 0);
    CHECK_NEAR(cJSON_GetArrayItem(t, 1200)->valuedouble, 12, 1e-9); /* sum of steps */
    /* every sample time is the double nearest its decimal i / 100, so the
     * shortest writer prints "0.35", never "0.35000000000000003" */
    int off = 0;
    for (int i = 0; i < r.n; i++) off += r.t[i] != i / 100.0;
    CHECK_MSG(off == 0, "%d of %d sample times are not the nearest double to i / 100", off, r.n);
    CHECK(series_equal(at(o, "points.Pk1.z"), r.points + 2, r.n, r.npoint * 3, 1));
    CHECK(series_equal(at(o, "q.hanger"), r.q + 10, r.n, r.nfull, R2D));
  }
  size_t numbers =
      (size_t)r.n * (1 + 3 * r.npoint + 2 * r.nfull + r.ndrive + 3 * r.nsde + CD_NENERGY);
  printf("result: %d samples, %zu numbers, JSON %zu bytes, CSV %zu bytes\n", r.n, numbers, len,
         clen);
  /* the stored result's CSV is the run's */
  size_t jl = 0;
  char *of = cd_result_csv_of_json(m, txt, len, &jl);
  CHECK(of && csv && jl == clen && !memcmp(of, csv, clen));
  free(of);
  cJSON_Delete(o);
  free(csv);
  free(txt);
  cd_result_free(&r);
  cd_data_free(d);
  cd_model_free(m);
}
