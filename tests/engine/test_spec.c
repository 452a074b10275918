/* Spec reader: the reference crane, defaults, and a table of bad specs each
 * with the path and rule it must report. */
#include "cranedyn.h"
#include "sha256.h"
#include "spec_read.h"
#include "test.h"
#include "util.h"

#include <cJSON.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const double DEG = 3.14159265358979323846 / 180.0;
/* a degree value converted by one multiplication: 1 ulp of the result */
#define ANG_TOL(x) (4e-16 * fabs(x))

/* Parses text; returns the status, errors in *err (caller frees). */
static cd_status parse(const char *text, cd_spec *s, cd_errors *err, const cd_spec_limits *lim) {
  cd_errors_init(err);
  return cd_spec_parse(text, strlen(text), lim, s, err);
}

/* Index of the error with exactly this path whose rule contains rule. */
static int find_error(const cd_errors *err, const char *path, const char *rule) {
  for (int i = 0; i < err->n; i++)
    if (!strcmp(err->e[i].path, path) && strstr(err->e[i].rule, rule)) return i;
  return -1;
}

/* Prints the errors of a failed expectation. */
static void dump(const cd_errors *err) {
  for (int i = 0; i < err->n; i++)
    fprintf(stderr, "      [%s] %s\n", err->e[i].path, err->e[i].rule);
}

TEST(spec_reference_parses) {
  cd_spec s;
  cd_errors err;
  const char *txt = cd_reference_spec_json();
  cd_status st = parse(txt, &s, &err, NULL);
  CHECK(st == CD_OK);
  if (st != CD_OK) {
    dump(&err);
    cd_errors_free(&err);
    return;
  }
  CHECK(err.n == 0);
  CHECK(s.nlink == 7 && s.nsde == 4 && s.npoint == 5 && s.nload == 1);
  CHECK(!strcmp(s.link[0].name, "base") && !strcmp(s.link[1].name, "column") &&
        !strcmp(s.link[6].name, "grab"));
  CHECK(s.gravity == 9.81);
  CHECK(s.support == CD_SUPPORT_FLEXIBLE && s.angles == CD_ANGLES_LARGE);
  CHECK(s.link[0].mass == 12000 && s.link[0].com[1] == 0.9 && s.link[0].inertia[2] == 42640.0);
  /* degrees to radians: DH alpha, drive from/to, initial q */
  CHECK_NEAR(s.link[2].alpha, 270 * DEG, ANG_TOL(270 * DEG));
  CHECK_NEAR(s.link[2].alpha, 1.5 * M_PI, ANG_TOL(1.5 * M_PI));
  CHECK(s.link[1].driven && s.link[1].drive.kind == CD_PROFILE_TRAPEZOID);
  CHECK_NEAR(s.link[1].drive.from, M_PI, ANG_TOL(M_PI));
  CHECK_NEAR(s.link[1].drive.to, 1.5 * M_PI, ANG_TOL(M_PI));
  CHECK(s.link[1].drive.t0 == 0 && s.link[1].drive.t1 == 10 && s.link[1].drive.ramp == 0.25);
  CHECK_NEAR(s.link[3].drive.to, -50 * DEG, ANG_TOL(50 * DEG));
  CHECK_NEAR(s.link[1].q0, M_PI, ANG_TOL(M_PI)); /* driven: starts at from */
  /* prismatic telescope: metres, not converted */
  CHECK(s.link[4].joint == CD_JOINT_PRISMATIC);
  CHECK(s.link[4].drive.from == 4.0 && s.link[4].drive.to == -0.5);
  CHECK(s.link[4].alpha == 90 * DEG);
  CHECK(!s.link[5].driven);
  CHECK_NEAR(s.link[5].q0, -0.5 * M_PI, ANG_TOL(M_PI));
  CHECK(s.link[5].d == 0 && s.link[6].d == 1.0);
  /* SDEs */
  CHECK(!strcmp(s.sde[0].name, "E1") && !strcmp(s.sde[3].name, "E4"));
  CHECK(s.sde[0].at[1] == -2.0 && s.sde[1].e[2].c == 500000.0 && s.sde[1].e[2].point[2] == -0.35 &&
        s.sde[2].e[0].point[0] == -0.3);
  CHECK(s.sde[0].e[0].present && s.sde[0].e[1].present && s.sde[0].e[2].present);
  CHECK(!s.sde[0].e[2].unilateral);
  /* points and loads resolved */
  CHECK(s.point[0].link == 6 && s.point[0].at[0] == 0.6 && !s.point[0].is_com);
  CHECK(s.point[4].link == 6 && s.point[4].is_com);
  CHECK(s.load[0].point == 3 && !strcmp(s.point[3].name, "P2"));
  CHECK(s.load[0].mass == 500 && s.load[0].inertia[0] == 0);
  /* simulation */
  CHECK(s.t_end == 12.0 && s.dt == 0.001 && s.output_dt == 0.01);
  CHECK(s.initial_state == CD_INIT_EQUILIBRIUM && s.method == CD_METHOD_NEWMARK);
  CHECK(s.beta == 0.25 && s.gamma == 0.5 && s.alpha == 0 && s.tol == 1e-10 && s.max_iter == 50);
  /* hash: SHA-256 of cJSON's unformatted print of the same text */
  cJSON *root = cJSON_Parse(txt);
  char *canon = cJSON_PrintUnformatted(root);
  unsigned char d[32];
  char hex[65];
  cd_sha256(canon, strlen(canon), d);
  cd_sha256_hex(d, hex);
  CHECK(!strcmp(hex, s.hash_hex) && !memcmp(d, s.hash, 32));
  CHECK(strlen(s.hash_hex) == 64);
  cJSON_free(canon);
  cJSON_Delete(root);
  cd_spec_free(&s);
  cd_errors_free(&err);
}

TEST(spec_reference_text_matches_data_file) {
  FILE *f = fopen("data/paper-crane.json", "rb");
  CHECK_MSG(f != NULL, "run from the repository root");
  if (!f) return;
  char *buf = malloc(1 << 20);
  size_t n = fread(buf, 1, 1 << 20, f);
  fclose(f);
  const char *ref = cd_reference_spec_json();
  CHECK(n == strlen(ref));
  CHECK(n == strlen(ref) && !memcmp(buf, ref, n));
  free(buf);
}

TEST(spec_hash_ignores_formatting_but_not_values) {
  const char *a = "{\"base\":{\"mass\":1,\"com\":[0,0,0],\"inertia\":[1,1,1,0,0,0],"
                  "\"support\":\"rigid\"},\"links\":[],"
                  "\"simulation\":{\"t_end\":1,\"dt\":0.1}}";
  const char *b = "{ \"base\" : { \"mass\" : 1.0, \"com\" : [0, 0, 0],\n"
                  " \"inertia\" : [1, 1, 1, 0, 0, 0], \"support\" : \"rigid\" },\n"
                  " \"links\" : [ ], \"simulation\" : {\"t_end\": 1, \"dt\": 0.1} }";
  cd_spec sa, sb, sc;
  cd_errors err;
  CHECK(parse(a, &sa, &err, NULL) == CD_OK);
  cd_errors_free(&err);
  CHECK(parse(b, &sb, &err, NULL) == CD_OK);
  cd_errors_free(&err);
  CHECK(!strcmp(sa.hash_hex, sb.hash_hex));
  const char *c = "{\"base\":{\"mass\":1,\"com\":[0,0,0],\"inertia\":[1,1,1,0,0,0],"
                  "\"support\":\"rigid\"},\"links\":[],"
                  "\"simulation\":{\"t_end\":2,\"dt\":0.1}}";
  CHECK(parse(c, &sc, &err, NULL) == CD_OK);
  CHECK(strcmp(sa.hash_hex, sc.hash_hex) != 0);
  cd_errors_free(&err);
  cd_spec_free(&sa);
  cd_spec_free(&sb);
  cd_spec_free(&sc);
}

/* A small valid spec: rigid base, one revolute link, no integrator. */
static const char *MINIMAL =
    "{\"base\": {\"support\": \"rigid\", \"mass\": 100, \"com\": [0, 0, 0],"
    " \"inertia\": [10, 10, 10, 0, 0, 0]},"
    " \"links\": [{\"name\": \"arm\", \"joint\": \"revolute\", \"dh\": {\"d\": 1},"
    "   \"mass\": 5, \"com\": [0.5, 0, 0], \"inertia\": [0.1, 0.5, 0.5, 0, 0, 0],"
    "   \"initial\": {\"q\": 30, \"qd\": 10}, \"spring\": {\"c\": 2, \"q0\": 45}}],"
    " \"simulation\": {\"t_end\": 2, \"dt\": 0.002%s}}";

TEST(spec_defaults) {
  cd_spec d;
  CHECK(cd_spec_defaults(&d) == 0);
  CHECK(d.gravity == 9.81 && d.support == CD_SUPPORT_FLEXIBLE && d.angles == CD_ANGLES_LARGE &&
        d.initial_state == CD_INIT_EQUILIBRIUM && d.method == CD_METHOD_NEWMARK && d.beta == 0.25 &&
        d.gamma == 0.5 && d.tol == 1e-10 && d.max_iter == 50 && d.nlink == 1 &&
        !strcmp(d.link[0].name, "base") && d.base_q0[3] == 0);
  cd_spec_free(&d);
  char txt[1024];
  snprintf(txt, sizeof txt, MINIMAL, "");
  cd_spec s;
  cd_errors err;
  cd_status st = parse(txt, &s, &err, NULL);
  CHECK(st == CD_OK);
  if (st != CD_OK) dump(&err);
  CHECK(s.output_dt == s.dt && s.dt == 0.002); /* output_dt absent: = dt */
  CHECK(s.gravity == 9.81 && s.beta == 0.25 && s.gamma == 0.5 && s.method == CD_METHOD_NEWMARK &&
        s.max_iter == 50 && s.tol == 1e-10);
  CHECK(s.support == CD_SUPPORT_RIGID && s.nsde == 0);
  CHECK(s.link[1].a == 0 && s.link[1].d == 1 && s.link[1].alpha == 0);
  CHECK_NEAR(s.link[1].q0, 30 * DEG, ANG_TOL(30 * DEG));
  CHECK_NEAR(s.link[1].qd0, 10 * DEG, ANG_TOL(10 * DEG));
  CHECK(s.link[1].has_spring && s.link[1].spring_c == 2 && s.link[1].spring_b == 0);
  CHECK_NEAR(s.link[1].spring_q0, 45 * DEG, ANG_TOL(45 * DEG));
  CHECK(s.link[1].visual.shape == CD_SHAPE_AUTO);
  cd_errors_free(&err);
  cd_spec_free(&s);
}

TEST(spec_hht_defaults) {
  char txt[1024];
  cd_spec s;
  cd_errors err;
  snprintf(txt, sizeof txt, MINIMAL, ", \"integrator\": {\"method\": \"hht\", \"alpha\": -0.1}");
  CHECK(parse(txt, &s, &err, NULL) == CD_OK);
  dump(&err);
  CHECK(s.method == CD_METHOD_HHT && s.alpha == -0.1);
  CHECK_NEAR(s.beta, 1.1 * 1.1 / 4, 1e-16); /* a few ulp of 0.3025 */
  CHECK_NEAR(s.gamma, 0.6, 1e-16);
  cd_errors_free(&err);
  cd_spec_free(&s);
  /* the bound alpha = -1/3 as a decimal still passes the stability rule */
  snprintf(txt, sizeof txt, MINIMAL,
           ", \"integrator\": {\"method\": \"hht\", \"alpha\": -0.3333333333333333}");
  CHECK(parse(txt, &s, &err, NULL) == CD_OK);
  dump(&err);
  cd_errors_free(&err);
  cd_spec_free(&s);
}

TEST(spec_visual_and_unilateral) {
  const char *txt =
      "{\"name\": \"v\", \"description\": \"visual hints\","
      " \"base\": {\"mass\": 100, \"com\": [0, 0, 0], \"inertia\": [10, 10, 10, 0, 0, 0],"
      "  \"sdes\": [{\"at\": [1, 0, 0], \"z\": {\"c\": 1000, \"unilateral\": true}},"
      "            {\"name\": \"S2\", \"at\": [-1, 0, 0], \"x\": {\"b\": 5}}],"
      "  \"visual\": {\"shape\": \"box\", \"size\": [4, 2, 0.5], \"color\": \"#ff8000\"}},"
      " \"links\": [{\"name\": \"arm\", \"joint\": \"prismatic\", \"dh\": {},"
      "   \"mass\": 5, \"com\": [0, 0, 0], \"inertia\": [1, 1, 1, 0, 0, 0],"
      "   \"spring\": {\"c\": 100, \"b\": 1, \"q0\": 0.25},"
      "   \"visual\": {\"shape\": \"cylinder\", \"size\": [0.1, 2], \"color\": [0, 0.5, 1]}}],"
      " \"simulation\": {\"t_end\": 1, \"dt\": 0.01, \"output_dt\": 0.05}}";
  cd_spec s;
  cd_errors err;
  cd_status st = parse(txt, &s, &err, NULL);
  CHECK(st == CD_OK);
  if (st != CD_OK) {
    dump(&err);
    cd_errors_free(&err);
    return;
  }
  CHECK(!strcmp(s.name, "v"));
  CHECK(!strcmp(s.sde[0].name, "E1") && !strcmp(s.sde[1].name, "S2"));
  CHECK(s.sde[0].e[2].present && s.sde[0].e[2].unilateral && !s.sde[0].e[0].present);
  CHECK(s.sde[1].e[0].present && s.sde[1].e[0].b == 5 && s.sde[1].e[0].c == 0);
  const cd_visual *v = &s.link[0].visual;
  CHECK(v->shape == CD_SHAPE_BOX && v->has_size && v->size[2] == 0.5 && v->has_color);
  CHECK(v->color[0] == 1.0 && v->color[1] == 128 / 255.0 && v->color[2] == 0);
  v = &s.link[1].visual;
  CHECK(v->shape == CD_SHAPE_CYLINDER && v->size[0] == 0.1 && v->size[1] == 2 &&
        v->color[1] == 0.5);
  CHECK(s.link[1].spring_q0 == 0.25); /* prismatic: metres */
  cd_errors_free(&err);
  cd_spec_free(&s);
}

TEST(spec_table_profile_and_copy) {
  char txt[2048];
  snprintf(txt, sizeof txt,
           "{\"base\": {\"support\": \"rigid\", \"mass\": 100, \"com\": [0, 0, 0],"
           " \"inertia\": [10, 10, 10, 0, 0, 0]},"
           " \"links\": [{\"name\": \"arm\", \"joint\": \"revolute\", \"dh\": {},"
           "   \"mass\": 5, \"com\": [0.5, 0, 0], \"inertia\": [0.1, 0.5, 0.5, 0, 0, 0],"
           "   \"drive\": {\"profile\": \"table\", \"from\": 90,"
           "     \"t\": [0, 1, 1, 2], \"acc\": [10, 10, -10, 0]}}],"
           " \"simulation\": {\"t_end\": 2, \"dt\": 0.01}}");
  cd_spec s, c;
  cd_errors err;
  CHECK(parse(txt, &s, &err, NULL) == CD_OK);
  dump(&err);
  const cd_profile *p = &s.link[1].drive;
  CHECK(p->kind == CD_PROFILE_TABLE && p->nknots == 4);
  CHECK_NEAR(p->from, 0.5 * M_PI, ANG_TOL(M_PI));
  CHECK(p->kt[1] == 1 && p->kt[2] == 1);
  CHECK_NEAR(p->kacc[2], -10 * DEG, ANG_TOL(10 * DEG)); /* deg/s^2 -> rad/s^2 */
  CHECK(cd_spec_copy(&c, &s) == 0);
  CHECK(c.link[1].drive.kt != p->kt && c.link[1].drive.kt[3] == 2 &&
        c.link[1].drive.kacc[0] == p->kacc[0]);
  cd_spec_free(&s);
  cd_spec_free(&s);                  /* freeing twice is safe */
  CHECK(c.link[1].drive.kt[2] == 1); /* the copy owns its table */
  cd_spec_free(&c);
  cd_errors_free(&err);
}

/* --------------------------------------------------- mutations of the ref */

/* Follows a '/'-separated pointer ("links/3/mass"); the last step may name
 * a key that does not exist yet. Returns the parent, *key the last step. */
static cJSON *walk(cJSON *root, const char *ptr, char key[64]) {
  char buf[256];
  snprintf(buf, sizeof buf, "%s", ptr);
  cJSON *cur = root;
  char *save = NULL, *tok = strtok_r(buf, "/", &save);
  while (tok) {
    char *next = strtok_r(NULL, "/", &save);
    if (!next) {
      snprintf(key, 64, "%s", tok);
      return cur;
    }
    cur = cJSON_IsArray(cur) ? cJSON_GetArrayItem(cur, atoi(tok))
                             : cJSON_GetObjectItemCaseSensitive(cur, tok);
    if (!cur) return NULL;
    tok = next;
  }
  return NULL;
}

/* Reference spec with the item at ptr replaced by value (JSON text), or
 * deleted when value is NULL; returns the new text (caller frees). */
static char *mutate(const char *ptr, const char *value) {
  cJSON *root = cJSON_Parse(cd_reference_spec_json());
  char key[64];
  cJSON *parent = walk(root, ptr, key);
  if (!parent) {
    cJSON_Delete(root);
    return NULL;
  }
  if (cJSON_IsArray(parent)) {
    if (value)
      cJSON_ReplaceItemInArray(parent, atoi(key), cJSON_Parse(value));
    else
      cJSON_DeleteItemFromArray(parent, atoi(key));
  } else if (!value) {
    cJSON_DeleteItemFromObjectCaseSensitive(parent, key);
  } else if (cJSON_GetObjectItemCaseSensitive(parent, key)) {
    cJSON_ReplaceItemInObjectCaseSensitive(parent, key, cJSON_Parse(value));
  } else {
    cJSON_AddItemToObject(parent, key, cJSON_Parse(value));
  }
  char *txt = cJSON_Print(root);
  cJSON_Delete(root);
  return txt;
}

typedef struct {
  const char *ptr, *value; /* mutation of the reference spec */
  const char *path, *rule; /* expected error: exact path, rule contains */
  int nerr;                /* errors expected in all */
} bad_case;

static const bad_case BAD[] = {
    {"links/0/mass", "-1", "links[0].mass", "must be > 0", 1},
    {"links/1/mass", "0", "links[1].mass", "must be > 0", 1},
    {"links/1/mass", "\"heavy\"", "links[1].mass", "expected a number", 1},
    {"links/0/mass", NULL, "links[0].mass", "is required", 1},
    {"links/0/foo", "1", "links[0].foo", "unknown key", 1},
    {"base/mass", "-5", "base.mass", "must be > 0", 1},
    {"base/sdes/1/z/c", "-5", "base.sdes[1].z.c", "must be >= 0", 1},
    {"base/sdes/1/z/b", "null", "base.sdes[1].z.b", "expected a number", 1},
    {"base/sdes/0/x/unilateral", "1", "base.sdes[0].x.unilateral", "expected true or false", 1},
    {"base/sdes/1/name", "\"E1\"", "base.sdes[1].name", "name \"E1\" used twice", 1},
    {"base/sdes/2/at", NULL, "base.sdes[2].at", "is required", 1},
    {"base/sdes/0/w", "{}", "base.sdes[0].w", "unknown key", 1},
    {"base/sdes", "[]", "base.sdes", "flexible support needs", 1},
    {"base/support", "\"soft\"", "base.support", "must be one of \"flexible\", \"rigid\"", 1},
    {"base/initial", "{\"q\": [0, 0, 0]}", "base.initial.q", "expected an array of 6 numbers", 1},
    {"gravity", "-1", "gravity", "must be >= 0", 1},
    {"simulation/dt", "0", "simulation.dt", "must be > 0", 1},
    {"simulation/dt", "-0.001", "simulation.dt", "must be > 0", 1},
    {"simulation/output_dt", "0.0001", "simulation.output_dt", "must be >= dt", 1},
    {"simulation/t_end", "-1", "simulation.t_end", "must be > 0", 1},
    {"simulation/t_end", "1e6", "simulation.dt", "more than the limit of 100000000", 1},
    {"simulation", NULL, "simulation", "is required", 1},
    {"simulation/initial_state", "\"rest\"", "simulation.initial_state",
     "must be one of \"equilibrium\", \"given\"", 1},
    {"simulation/integrator/gamma", "0.4", "simulation.integrator.gamma", "must be >= 1/2", 1},
    {"simulation/integrator/beta", "0.2", "simulation.integrator.beta",
     "must be >= (gamma + 1/2)^2 / 4", 1},
    {"simulation/integrator/tol", "0", "simulation.integrator.tol", "must be > 0", 1},
    {"simulation/integrator/max_iter", "0", "simulation.integrator.max_iter",
     "must be in [1, 1000]", 1},
    {"simulation/integrator/max_iter", "1001", "simulation.integrator.max_iter",
     "must be in [1, 1000]", 1},
    {"simulation/integrator/max_iter", "2.5", "simulation.integrator.max_iter",
     "expected a whole number", 1},
    {"simulation/integrator/method", "\"euler\"", "simulation.integrator.method",
     "must be one of \"newmark\", \"hht\"", 1},
    {"simulation/integrator/alpha", "-0.1", "simulation.integrator.alpha",
     "only with method \"hht\"", 1},
    {"simulation/integrator", "{\"method\": \"hht\", \"alpha\": -0.5}",
     "simulation.integrator.alpha", "must be in [-1/3, 0]", 1},
    {"links/0/drive/ramp", "0.6", "links[0].drive.ramp", "must be in (0, 0.5]", 1},
    {"links/0/drive/ramp", "0", "links[0].drive.ramp", "must be in (0, 0.5]", 1},
    {"links/0/drive/t1", "0", "links[0].drive.t1", "must be > t0", 1},
    {"links/0/drive/t0", "-1", "links[0].drive.t0", "must be >= 0", 1},
    {"links/0/drive/profile", "\"sine\"", "links[0].drive.profile",
     "must be one of \"trapezoid\", \"cycloidal\", \"table\"", 1},
    {"links/1/drive/ramp", NULL, "links[1].drive.ramp", "is required", 1},
    {"links/1/drive/t", "[0, 1]", "links[1].drive.t", "unknown key", 1},
    {"links/0/drive", "{\"profile\": \"table\", \"from\": 0, \"t\": [0, 2, 1], \"acc\": [0, 1, 0]}",
     "links[0].drive.t[2]", "must be >= the time before it", 1},
    {"links/0/drive",
     "{\"profile\": \"table\", \"from\": 0, \"t\": [0, 1, 1, 1], \"acc\": [0, 1, 0, 2]}",
     "links[0].drive.t[3]", "at most twice", 1},
    {"links/0/drive", "{\"profile\": \"table\", \"from\": 0, \"t\": [0, 1], \"acc\": [1]}",
     "links[0].drive.acc", "as many entries as t", 1},
    {"links/0/drive", "{\"profile\": \"table\", \"from\": 0, \"t\": [], \"acc\": []}",
     "links[0].drive.t", "must have 1 to", 1},
    {"links/0/initial", "{\"q\": 0}", "links[0].initial",
     "contradicts the drive: a driven link starts at its profile's value at t = 0, at rest", 1},
    {"links/0/initial", "{\"q\": 180, \"qd\": 2}", "links[0].initial",
     "contradicts the drive: a driven link starts at its profile's value at t = 0, at rest", 1},
    {"links/4/initial/q", "\"a\"", "links[4].initial.q", "expected a number", 1},
    {"links/4/spring", "{\"c\": -1}", "links[4].spring.c", "must be >= 0", 1},
    {"links/2/name", "\"column\"", "links[2].name", "name \"column\" used twice", 1},
    {"links/0/name", "\"x\"", "links[0].name", "\"x\" is reserved", 1},
    {"links/0/name", "\"bad,name\"", "links[0].name", "must be at least 1 character", 1},
    {"links/0/name", "\" column\"", "links[0].name", "no space at either end", 1},
    {"links/0/name", "\"arm\xc3\"", "links[0].name", "must be valid UTF-8", 1},
    {"links/0/name", "\"\xed\xa0\x80x\"", "links[0].name", "must be valid UTF-8", 1},
    {"links/0/joint", "\"ball\"", "links[0].joint", "must be one of \"revolute\", \"prismatic\"",
     1},
    {"links/0/dh", NULL, "links[0].dh", "is required", 1},
    {"links/0/dh/alpha", "true", "links[0].dh.alpha", "expected a number", 1},
    {"links/0/dh/beta", "0", "links[0].dh.beta", "unknown key", 1},
    {"links/0/com", "[0, 0]", "links[0].com", "expected an array of 3 numbers", 1},
    {"links/0/com", "[0, \"a\", 0]", "links[0].com[1]", "expected a number", 1},
    {"links/0/inertia", "[1, 1, -1, 0, 0, 0]", "links[0].inertia", "not positive definite", 1},
    {"links/0/inertia", "[1, 1, 1, 2, 0, 0]", "links[0].inertia", "not positive definite", 1},
    {"links/0/inertia", "[1, 1, 3, 0, 0, 0]", "links[0].inertia", "triangle inequality", 1},
    /* rotated: eigenvalues 1, 1 and 3 again, off the diagonal */
    {"links/0/inertia", "[2, 2, 1, -1, 0, 0]", "links[0].inertia", "triangle inequality", 1},
    {"links/0/visual", "{\"shape\": \"sphere\"}", "links[0].visual.shape",
     "must be one of \"box\", \"cylinder\", \"none\"", 1},
    {"links/0/visual", "{\"shape\": \"box\", \"size\": [1, 2]}", "links[0].visual.size",
     "expected an array of 3 numbers", 1},
    {"links/0/visual", "{\"size\": [1, 2, 3]}", "links[0].visual.size", "needs shape", 1},
    {"links/0/visual", "{\"color\": \"#12345g\"}", "links[0].visual.color", "expected \"#rrggbb\"",
     1},
    {"links/0/visual", "{\"color\": [1, 2, 0]}", "links[0].visual.color", "must be in [0, 1]", 1},
    {"links", "{}", "links", "expected an array", 1},
    {"links/5/name", "7", "links[5].name", "expected a string", 1},
    {"points/3/name", NULL, "points[3].name", "is required", 1},
    {"links/3", "7", "links[3]", "expected an object", 1},
    {"points/0/link", "\"foo\"", "points[0].link", "unknown link \"foo\"", 1},
    {"points/1/name", "\"Pk1\"", "points[1].name", "name \"Pk1\" used twice", 1},
    {"points/1/at", "\"centre\"", "points[1].at", "expected [x, y, z] or \"com\"", 1},
    {"loads/0/point", "\"nope\"", "loads[0].point", "unknown point \"nope\"", 1},
    {"loads/0/mass", "0", "loads[0].mass", "must be > 0", 1},
    {"loads/0/inertia", "[1, 1, 3, 0, 0, 0]", "loads[0].inertia", "triangle inequality", 1},
    {"loads/0/inertia", "[-1, 0, 0, 0, 0, 0]", "loads[0].inertia", "not positive semi-definite", 1},
    {"description", "3", "description", "expected a string", 1},
    {"name", "[]", "name", "expected a string", 1},
};

TEST(spec_bad_table) {
  int n = (int)(sizeof BAD / sizeof BAD[0]);
  CHECK(n >= 30);
  for (int i = 0; i < n; i++) {
    const bad_case *b = &BAD[i];
    char *txt = mutate(b->ptr, b->value);
    CHECK_MSG(txt != NULL, "case %d: pointer %s not found", i, b->ptr);
    if (!txt) continue;
    cd_spec s;
    cd_errors err;
    cd_status st = parse(txt, &s, &err, NULL);
    int at = find_error(&err, b->path, b->rule);
    CHECK_MSG(st == CD_ESPEC && at >= 0 && err.n == b->nerr,
              "case %d (%s = %s): status %d, %d errors, wanted [%s] %s", i, b->ptr,
              b->value ? b->value : "deleted", st, err.n, b->path, b->rule);
    if (!(st == CD_ESPEC && at >= 0 && err.n == b->nerr)) dump(&err);
    cd_errors_free(&err);
    cJSON_free(txt);
  }
}

TEST(spec_good_mutations) {
  /* each must still parse: rigid with SDEs (ignored), load inertia of a
   * point mass, a flat plate on the triangle boundary, given initial state */
  static const char *const good[][2] = {
      {"base/support", "\"rigid\""},
      {"loads/0/inertia", "[0, 0, 0, 0, 0, 0]"},
      {"links/5/inertia", "[1, 2, 3, 0, 0, 0]"},
      {"simulation/initial_state", "\"given\""},
      {"links/0/drive", "{\"profile\": \"cycloidal\", \"from\": 0, \"to\": 90, \"t1\": 5}"},
      {"base/sdes/0/z", "{\"c\": 1, \"unilateral\": true}"},
  };
  for (size_t i = 0; i < sizeof good / sizeof good[0]; i++) {
    char *txt = mutate(good[i][0], good[i][1]);
    cd_spec s;
    cd_errors err;
    cd_status st = parse(txt, &s, &err, NULL);
    CHECK_MSG(st == CD_OK, "good case %zu (%s)", i, good[i][0]);
    if (st != CD_OK) dump(&err);
    cd_errors_free(&err);
    cd_spec_free(&s);
    cJSON_free(txt);
  }
}

/* Reference text with the first occurrence of from replaced by to. */
static char *replace_text(const char *from, const char *to) {
  const char *ref = cd_reference_spec_json();
  const char *p = strstr(ref, from);
  if (!p) return NULL;
  size_t n = strlen(ref) + strlen(to) + 1;
  char *out = malloc(n);
  snprintf(out, n, "%.*s%s%s", (int)(p - ref), ref, to, p + strlen(from));
  return out;
}

TEST(spec_text_level_errors) {
  struct {
    const char *from, *to, *path, *rule;
  } cases[] = {
      {"\"mass\": 12000,", "\"mass\": 12000, \"mass\": 1,", "base.mass", "duplicate key"},
      {"\"mass\": 600", "\"mass\": 1e999", "links[0].mass", "must be finite"},
      {"\"t_end\": 12.0", "\"t_end\": -1e999", "simulation.t_end", "must be finite"},
      {"\"from\": 180,", "\"from\": 180, \"from\": 180,", "links[0].drive.from", "duplicate key"},
  };
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
    char *txt = replace_text(cases[i].from, cases[i].to);
    cd_spec s;
    cd_errors err;
    cd_status st = parse(txt, &s, &err, NULL);
    CHECK_MSG(st == CD_ESPEC && err.n == 1 && find_error(&err, cases[i].path, cases[i].rule) == 0,
              "text case %zu", i);
    if (err.n != 1) dump(&err);
    cd_errors_free(&err);
    free(txt);
  }
}

TEST(spec_many_errors_at_once) {
  cJSON *root = cJSON_Parse(cd_reference_spec_json());
  cJSON *links = cJSON_GetObjectItem(root, "links");
  cJSON_ReplaceItemInObject(cJSON_GetArrayItem(links, 2), "mass", cJSON_CreateNumber(-3));
  cJSON *sim = cJSON_GetObjectItem(root, "simulation");
  cJSON_ReplaceItemInObject(sim, "dt", cJSON_CreateNumber(0));
  cJSON_AddNumberToObject(root, "colour", 1);
  cJSON_ReplaceItemInObject(cJSON_GetArrayItem(cJSON_GetObjectItem(root, "points"), 0), "link",
                            cJSON_CreateString("jib"));
  char *txt = cJSON_PrintUnformatted(root);
  cd_spec s;
  cd_errors err;
  CHECK(parse(txt, &s, &err, NULL) == CD_ESPEC);
  CHECK(err.n == 4);
  CHECK(find_error(&err, "links[2].mass", "must be > 0") >= 0);
  CHECK(find_error(&err, "simulation.dt", "must be > 0") >= 0);
  CHECK(find_error(&err, "colour", "unknown key") >= 0);
  CHECK(find_error(&err, "points[0].link", "unknown link \"jib\"") >= 0);
  CHECK(err.line == 0 && err.column == 0);
  cd_errors_free(&err);
  cJSON_free(txt);
  cJSON_Delete(root);
}

TEST(spec_too_many_errors_capped) {
  size_t cap = 20000, n = 0;
  char *txt = malloc(cap);
  n += (size_t)snprintf(txt + n, cap - n, "{");
  for (int i = 0; i < 500; i++) n += (size_t)snprintf(txt + n, cap - n, "\"k%d\":%d,", i, i);
  snprintf(txt + n, cap - n, "\"z\":0}");
  cd_spec s;
  cd_errors err;
  CHECK(parse(txt, &s, &err, NULL) == CD_ESPEC);
  CHECK(err.n == 200);
  CHECK(strstr(err.e[199].rule, "too many errors") != NULL);
  CHECK(!strcmp(err.e[0].path, "k0") && !strcmp(err.e[0].rule, "unknown key"));
  cd_errors_free(&err);
  free(txt);
}

TEST(spec_step_limit_from_caller) {
  cd_spec_limits lim = {1000, 0};
  cd_spec s;
  cd_errors err;
  /* reference: 12 s / 1 ms = 12000 steps */
  CHECK(parse(cd_reference_spec_json(), &s, &err, &lim) == CD_ESPEC);
  CHECK(err.n == 1 && find_error(&err, "simulation.dt", "12000 steps") == 0);
  cd_errors_free(&err);
  lim.max_steps = 12001;
  CHECK(parse(cd_reference_spec_json(), &s, &err, &lim) == CD_OK);
  cd_errors_free(&err);
  cd_spec_free(&s);
}

TEST(spec_malformed_json_line_column) {
  struct {
    const char *text;
    int line, column;
  } cases[] = {
      {"{\n  \"a\": 1,\n  \"b\" 2\n}", 3, 7},
      {"{\"a\": 1} x", 1, 10},
      {"", 1, 1},
      {"{\"a\": [1, 2,]}", 1, 13},
      {"{\n\n\"a\": tru}", 3, 6},
      {"{\"a\": NaN}", 1, 7},
  };
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
    cd_spec s;
    cd_errors err;
    cd_status st = parse(cases[i].text, &s, &err, NULL);
    CHECK_MSG(st == CD_EJSON && err.line == cases[i].line && err.column == cases[i].column &&
                  err.n == 1,
              "case %zu: status %d at %d:%d, wanted %d:%d", i, st, err.line, err.column,
              cases[i].line, cases[i].column);
    CHECK(err.n == 1 && strstr(err.e[0].rule, "malformed JSON"));
    cd_errors_free(&err);
  }
  /* an embedded NUL is an error at its own position */
  cd_spec s;
  cd_errors err;
  cd_errors_init(&err);
  const char t[] = "{\"a\":\n 1\0}";
  CHECK(cd_spec_parse(t, sizeof t - 1, NULL, &s, &err) == CD_EJSON);
  CHECK(err.line == 2 && err.column == 3);
  cd_errors_free(&err);
  /* not an object */
  CHECK(parse("[1, 2]", &s, &err, NULL) == CD_ESPEC);
  CHECK(err.n == 1 && !strcmp(err.e[0].path, "") && !strcmp(err.e[0].rule, "expected an object"));
  cd_errors_free(&err);
  /* NULL error list is allowed */
  CHECK(cd_spec_parse("{", 1, NULL, &s, NULL) == CD_EJSON);
}

TEST(spec_deep_nesting_is_an_error_not_a_crash) {
  size_t depth = 200000;
  char *txt = malloc(2 * depth + 1);
  for (size_t i = 0; i < depth; i++) {
    txt[i] = '[';
    txt[2 * depth - 1 - i] = ']';
  }
  txt[2 * depth] = 0;
  cd_spec s;
  cd_errors err;
  CHECK(parse(txt, &s, &err, NULL) == CD_EJSON);
  cd_errors_free(&err);
  /* within cJSON's limit but deep inside a field: a plain type error */
  int d = 500;
  size_t n = 0;
  n += (size_t)sprintf(txt + n, "{\"description\": ");
  for (int i = 0; i < d; i++) txt[n++] = '{', n += (size_t)sprintf(txt + n, "\"a\":");
  n += (size_t)sprintf(txt + n, "1");
  for (int i = 0; i < d; i++) txt[n++] = '}';
  sprintf(txt + n, "}");
  CHECK(parse(txt, &s, &err, NULL) == CD_ESPEC);
  CHECK(find_error(&err, "description", "expected a string") >= 0);
  cd_errors_free(&err);
  free(txt);
}

TEST(spec_principal_moments) {
  /* rotation of diag(1, 2, 3) by 30 deg about z: off-diagonal Ixy */
  double c = cos(M_PI / 6), s = sin(M_PI / 6);
  double I[6] = {c * c * 1 + s * s * 2, s * s * 1 + c * c * 2, 3, c * s * (1 - 2), 0, 0};
  double lam[3];
  cd_spec_principal_moments(I, lam);
  /* Jacobi on a 3x3: a few ulp of the largest moment */
  CHECK_NEAR(lam[0], 1, 1e-14);
  CHECK_NEAR(lam[1], 2, 1e-14);
  CHECK_NEAR(lam[2], 3, 1e-14);
  double J[6] = {2, 3, 4, 0.5, -0.25, 0.75};
  cd_spec_principal_moments(J, lam);
  /* trace and determinant are invariants */
  CHECK_NEAR(lam[0] + lam[1] + lam[2], 9, 1e-13);
  double det =
      2 * (3 * 4 - 0.75 * 0.75) - 0.5 * (0.5 * 4 - 0.75 * -0.25) + -0.25 * (0.5 * 0.75 - 3 * -0.25);
  CHECK_NEAR(lam[0] * lam[1] * lam[2], det, 1e-12);
  CHECK(lam[0] <= lam[1] && lam[1] <= lam[2]);
}

/* The reference spec parsed again and again: the same spec and hash each
 * time, nothing kept between parses. (Its speed is in make bench:
 * result_bench.) */
TEST(spec_parse_repeated) {
  const char *ref = cd_reference_spec_json();
  size_t len = strlen(ref);
  char first[65] = "";
  int ok = 0, same = 0, reps = 200;
  for (int i = 0; i < reps; i++) {
    cd_spec s;
    cd_errors err;
    cd_errors_init(&err);
    if (cd_spec_parse(ref, len, NULL, &s, &err) == CD_OK) {
      ok++;
      if (!i) snprintf(first, sizeof first, "%s", s.hash_hex);
      same += !strcmp(first, s.hash_hex) && err.n == 0;
      cd_spec_free(&s);
    }
    cd_errors_free(&err);
  }
  CHECK(ok == reps && same == reps && strlen(first) == 64);
}

/* 200,000 keys in one object: reported, capped at 200 problems, and the
 * text still parsed to the end. (That the work is linear in the keys is
 * in make bench: result_bench times 100,000 and 200,000 keys.) */
TEST(spec_huge_object_errors_capped) {
  int n = 200000;
  size_t cap = (size_t)n * 16 + 64, len = 0;
  char *txt = malloc(cap);
  len += (size_t)snprintf(txt + len, cap - len, "{");
  for (int i = 0; i < n; i++)
    len += (size_t)snprintf(txt + len, cap - len, "%s\"k%d\":0", i ? "," : "", i % 1000);
  snprintf(txt + len, cap - len, "}");
  cd_spec s;
  cd_errors err;
  CHECK(parse(txt, &s, &err, NULL) == CD_ESPEC);
  CHECK(err.n == 200);
  cd_errors_free(&err);
  free(txt);
}

/* Parent of the i-th node (depth-first, root = 0) of the tree, and the node. */
static cJSON *nth_node(cJSON *root, int i, cJSON **parent) {
  cJSON *node[64], *par[64];
  int sp = 0, idx = 0;
  node[sp] = root, par[sp++] = NULL;
  while (sp > 0) {
    sp--;
    cJSON *n = node[sp], *p = par[sp];
    if (idx++ == i) {
      *parent = p;
      return n;
    }
    for (cJSON *c = n->child; c && sp < 64; c = c->next) node[sp] = c, par[sp++] = n;
  }
  return NULL;
}

/* Every node of the reference tree replaced in turn by each wrong kind of
 * value: a spec error (or, for a harmless change, OK), never a crash. */
TEST(spec_every_node_every_type) {
  static const char *const repl[] = {"null", "\"s\"", "-1", "0", "{}", "[1, 2, 3]"};
  int bad = 0, nodes = 0, nspec = 0;
  for (int i = 1; bad < 5; i++) {
    int done = 0;
    for (size_t k = 0; k < sizeof repl / sizeof repl[0]; k++) {
      cJSON *root = cJSON_Parse(cd_reference_spec_json()), *parent;
      cJSON *target = nth_node(root, i, &parent);
      if (!target) {
        done = 1;
        cJSON_Delete(root);
        break;
      }
      cJSON *v = cJSON_Parse(repl[k]);
      if (target->string) v->string = strdup(target->string); /* keep the key */
      cJSON_ReplaceItemViaPointer(parent, target, v);
      char *txt = cJSON_PrintUnformatted(root);
      cd_spec s;
      cd_errors err;
      cd_status st = parse(txt, &s, &err, NULL);
      if ((st != CD_OK && st != CD_ESPEC) || (st == CD_ESPEC && err.n == 0)) bad++;
      if (st == CD_ESPEC) nspec++;
      /* keys survive the replacement: no error about an unnamed member */
      for (int e = 0; e < err.n; e++)
        if (!strcmp(err.e[e].rule, "unknown key")) bad++;
      if (st == CD_OK) cd_spec_free(&s);
      cd_errors_free(&err);
      cJSON_free(txt);
      cJSON_Delete(root);
    }
    if (done) break;
    nodes++;
  }
  CHECK(nodes > 300);
  CHECK(bad == 0);
  CHECK(nspec > 4 * nodes); /* most of the six replacements are errors */
}

/* Random byte edits and truncations of the reference text. */
TEST(spec_random_byte_edits_never_crash) {
  const char *ref = cd_reference_spec_json();
  size_t n = strlen(ref);
  char *t = malloc(n + 1);
  uint64_t x = 88172645463325252ULL;
  int odd = 0;
  for (int it = 0; it < 3000; it++) {
    memcpy(t, ref, n + 1);
    size_t len = n;
    int edits = 1 + it % 4;
    for (int e = 0; e < edits; e++) {
      x ^= x << 13, x ^= x >> 7, x ^= x << 17;
      size_t pos = (size_t)(x % len);
      static const char pool[] = "{}[],:\"\\-+.eE0123456789 \ntfnrux";
      t[pos] = pool[(x >> 32) % (sizeof pool - 1)];
    }
    if (it % 5 == 0) len = (size_t)((x >> 20) % n);
    cd_spec s;
    cd_errors err;
    cd_errors_init(&err);
    cd_status st = cd_spec_parse(t, len, NULL, &s, &err);
    if (st == CD_EJSON && (err.line < 1 || err.column < 1)) odd++;
    if (st == CD_ESPEC && err.n == 0) odd++;
    if (st == CD_OK) cd_spec_free(&s);
    cd_errors_free(&err);
  }
  CHECK(odd == 0);
  free(t);
}

TEST(spec_count_limits) {
  /* no count is limited by the engine: 200 more links, 40 SDEs, 300 points
   * and 300 loads, names of 300 bytes; only the caller's max_links limits */
  char longname[301];
  memset(longname, 'n', 300);
  longname[300] = 0;
  char *txt = tu_many_parts_json(206, 40, 300, 300, longname);
  CHECK(txt != NULL);
  if (!txt) return;
  cd_spec s;
  cd_errors err;
  cd_status st = parse(txt, &s, &err, NULL);
  CHECK(st == CD_OK);
  if (st != CD_OK) {
    dump(&err);
  } else {
    CHECK(s.nlink == 207 && s.nsde == 40 && s.npoint == 300 && s.nload == 300);
    CHECK(!strcmp(s.link[206].name, longname) && !strcmp(s.sde[39].name, longname) &&
          !strcmp(s.sde[38].name, "E39") && !strcmp(s.point[299].name, longname) &&
          !strcmp(s.load[299].name, longname) && !strcmp(s.load[298].name, "load299"));
    /* the deep copy keeps it all, in its own storage */
    cd_spec c;
    CHECK(cd_spec_copy(&c, &s) == 0);
    CHECK(c.nlink == 207 && c.nload == 300 && !strcmp(c.link[206].name, longname) &&
          c.link[206].name != s.link[206].name && !strcmp(c.point[298].name, "Q298"));
    cd_spec_free(&c);
    cd_spec_free(&s);
  }
  cd_errors_free(&err);
  /* the caller's limit: the rule names it, nothing else is reported */
  cd_spec_limits lim = {0, 100};
  CHECK(parse(txt, &s, &err, &lim) == CD_ESPEC);
  CHECK(find_error(&err, "links", "at most 100 links besides the base") >= 0);
  CHECK(err.n == 1);
  if (err.n != 1) dump(&err);
  cd_errors_free(&err);
  lim.max_links = 206;
  CHECK(parse(txt, &s, &err, &lim) == CD_OK);
  cd_spec_free(&s);
  cd_errors_free(&err);
  free(txt);
}
