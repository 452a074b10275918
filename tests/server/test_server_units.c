/* Unit tests of the server's pure parts: routes, static paths, base64,
 * problem documents, ids, examples. */
#include <cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cdserver.h"
#include "test.h"

TEST(route_match_parameters) {
  char par[2][128];
  const cd_route *r = cd_http_match("/api/v1/simulations/abc/images/final.png", par);
  CHECK(r && r->route == CD_ROUTE_IMAGE);
  CHECK(r && !strcmp(par[0], "abc") && !strcmp(par[1], "final"));
  r = cd_http_match("/api/v1/simulations/abc/result.csv", par);
  CHECK(r && r->route == CD_ROUTE_CSV && !strcmp(par[0], "abc"));
  r = cd_http_match("/api/v1/simulations/abc", par);
  CHECK(r && r->route == CD_ROUTE_SIMULATION);
  CHECK(cd_http_match("/api/v1/simulations/", par) == NULL);
  CHECK(cd_http_match("/api/v1/simulations/abc/images/.png", par) == NULL);
  CHECK(cd_http_match("/api/v1/nope", par) == NULL); /* not a static file */
  r = cd_http_match("/js/app.js", par);
  CHECK(r && r->route == CD_ROUTE_STATIC && !strcmp(par[0], "js/app.js"));
  r = cd_http_match("/", par);
  CHECK(r && r->route == CD_ROUTE_STATIC && !r->tail);
  CHECK(!strcmp(cd_http_allow(CD_M_POST), "POST, OPTIONS"));
  CHECK(!strcmp(cd_http_allow(CD_M_GET | CD_M_HEAD), "GET, HEAD, OPTIONS"));
}

/* Every route of the table is a path of the OpenAPI document with the
 * same methods, and every path of the document is a route. */
TEST(openapi_matches_route_table) {
  size_t len = 0;
  const char *text = cd_openapi_json(&len);
  cJSON *doc = cJSON_ParseWithLength(text, len);
  CHECK(doc != NULL);
  if (!doc) return;
  CHECK(len > 1000);
  cJSON *paths = cJSON_GetObjectItemCaseSensitive(doc, "paths");
  int n = 0;
  const cd_route *t = cd_http_routes(&n);
  for (int i = 0; i < n; i++) {
    cJSON *p = cJSON_GetObjectItemCaseSensitive(paths, t[i].pattern);
    CHECK_MSG(p != NULL, "route %s missing from openapi.json", t[i].pattern);
    if (!p) continue;
    CHECK_MSG(!!cJSON_GetObjectItem(p, "get") == !!(t[i].methods & CD_M_GET), "GET of %s",
              t[i].pattern);
    CHECK_MSG(!!cJSON_GetObjectItem(p, "post") == !!(t[i].methods & CD_M_POST), "POST of %s",
              t[i].pattern);
    CHECK_MSG(!cJSON_GetObjectItem(p, "put") && !cJSON_GetObjectItem(p, "delete"), "%s",
              t[i].pattern);
    /* the documented security agrees with the table */
    cJSON *op = cJSON_GetObjectItem(p, (t[i].methods & CD_M_GET) ? "get" : "post");
    cJSON *sec = op ? cJSON_GetObjectItem(op, "security") : NULL;
    int public_doc = sec && cJSON_GetArraySize(sec) == 0;
    CHECK_MSG(public_doc == !t[i].auth, "security of %s", t[i].pattern);
  }
  cJSON *p;
  cJSON_ArrayForEach(p, paths) {
    int found = 0;
    for (int i = 0; i < n; i++) found |= !strcmp(t[i].pattern, p->string);
    CHECK_MSG(found, "openapi path %s is not a route", p->string);
  }
  cJSON_Delete(doc);
}

/* Every embedded schema parses, names draft 2020-12, and is a value of
 * the {name} enum of its route in the OpenAPI document (and back). */
TEST(schemas_embedded_and_documented) {
  size_t len = 0;
  const char *text = cd_openapi_json(&len);
  cJSON *doc = cJSON_ParseWithLength(text, len);
  cJSON *get = cJSON_GetObjectItem(
      cJSON_GetObjectItem(cJSON_GetObjectItem(doc, "paths"), "/api/v1/schemas/{name}.json"), "get");
  cJSON *names = cJSON_GetObjectItem(
      cJSON_GetObjectItem(cJSON_GetArrayItem(cJSON_GetObjectItem(get, "parameters"), 0), "schema"),
      "enum");
  CHECK(cJSON_GetArraySize(names) == cd_schema_count());
  for (int i = 0; i < cd_schema_count(); i++) {
    const char *sj = cd_schema_json(cd_schema_name(i), &len);
    cJSON *s = sj ? cJSON_ParseWithLength(sj, len) : NULL;
    cJSON *dialect = cJSON_GetObjectItem(s, "$schema");
    CHECK_MSG(cJSON_IsString(dialect) &&
                  !strcmp(dialect->valuestring, "https://json-schema.org/draft/2020-12/schema"),
              "schema %s", cd_schema_name(i));
    int found = 0;
    cJSON *n;
    cJSON_ArrayForEach(n, names) found |=
        cJSON_IsString(n) && !strcmp(n->valuestring, cd_schema_name(i));
    CHECK_MSG(found, "schema %s not in the route's enum", cd_schema_name(i));
    cJSON_Delete(s);
  }
  CHECK(cd_schema_json("nope", NULL) == NULL);
  cJSON_Delete(doc);
}

/* Writes a small file. */
static void write_file(const char *path, const char *text) {
  FILE *f = fopen(path, "w");
  if (f) {
    fputs(text, f);
    fclose(f);
  }
}

TEST(static_resolve_stays_inside_root) {
  char out[400], root[450], sub[500], path[600];
  snprintf(out, sizeof out, "%s/static-unit", cd_test_outdir());
  mkdir(out, 0755);
  snprintf(root, sizeof root, "%s/root", out);
  mkdir(root, 0755);
  snprintf(sub, sizeof sub, "%s/js", root);
  mkdir(sub, 0755);
  snprintf(path, sizeof path, "%s/index.html", root);
  write_file(path, "<p>hi</p>");
  snprintf(path, sizeof path, "%s/app.js", sub);
  write_file(path, "1");
  snprintf(path, sizeof path, "%s/secret.txt", out);
  write_file(path, "outside");
  char link[600];
  snprintf(link, sizeof link, "%s/out.txt", root);
  unlink(link);
  CHECK(symlink(path, link) == 0);
  int st = 0;
  char *f = cd_static_resolve(root, "/", &st);
  CHECK(f && st == 200 && strstr(f, "/index.html"));
  free(f);
  f = cd_static_resolve(root, "/js/app.js", &st);
  CHECK(f && st == 200);
  free(f);
  f = cd_static_resolve(root, "/../secret.txt", &st);
  CHECK(!f && st == 400);
  f = cd_static_resolve(root, "/js/../../secret.txt", &st);
  CHECK(!f && st == 400);
  f = cd_static_resolve(root, "/..", &st);
  CHECK(!f && st == 400);
  f = cd_static_resolve(root, "/out.txt", &st); /* symlink out of the root */
  CHECK(!f && st == 404);
  f = cd_static_resolve(root, "/js", &st); /* a directory */
  CHECK(!f && st == 404);
  f = cd_static_resolve(root, "/missing.html", &st);
  CHECK(!f && st == 404);
  f = cd_static_resolve(root, "/a\\..\\b", &st);
  CHECK(!f && st == 400);
  f = cd_static_resolve(root, "/..foo", &st); /* a name that starts with dots is fine */
  CHECK(!f && st == 404);
  CHECK(!strcmp(cd_static_type("/x/index.html"), "text/html; charset=utf-8"));
  CHECK(!strcmp(cd_static_type("a.JS"), "text/javascript; charset=utf-8"));
  CHECK(!strcmp(cd_static_type("a.png"), "image/png"));
  CHECK(!strcmp(cd_static_type("dir.d/noext"), "application/octet-stream"));
}

TEST(base64_rfc4648_vectors) {
  const char *in[] = {"", "f", "fo", "foo", "foob", "fooba", "foobar"};
  const char *want[] = {"", "Zg==", "Zm8=", "Zm9v", "Zm9vYg==", "Zm9vYmE=", "Zm9vYmFy"};
  for (int i = 0; i < 7; i++) {
    size_t n = 0;
    char *s = cd_base64((const unsigned char *)in[i], strlen(in[i]), &n);
    CHECK_MSG(s && !strcmp(s, want[i]) && n == strlen(want[i]), "base64(%s) = %s", in[i],
              s ? s : "NULL");
    free(s);
    char q[16];
    snprintf(q, sizeof q, "\"%s\"", want[i]); /* the JSON string of it */
    s = cd_base64_json((const unsigned char *)in[i], strlen(in[i]), &n);
    CHECK_MSG(s && !strcmp(s, q) && n == strlen(q), "base64 JSON (%s) = %s", in[i], s ? s : "NULL");
    free(s);
  }
}

TEST(problem_document_fields) {
  cd_errors e;
  cd_errors_init(&e);
  cd_errors_add(&e, "links[3].mass", "must be > 0");
  cd_errors_add(&e, "simulation.dt", "must be \"finite\"");
  size_t len = 0;
  char *s =
      cd_problem_json(422, "invalid-spec", "Invalid Spec", "two rules", &e, "{\"line\":3}", &len);
  CHECK(s && len == strlen(s));
  cJSON *o = cJSON_Parse(s);
  CHECK(o != NULL);
  if (o) {
    CHECK(
        !strcmp(cJSON_GetObjectItem(o, "type")->valuestring, "urn:cranedyn:problem:invalid-spec"));
    CHECK(cJSON_GetObjectItem(o, "status")->valueint == 422);
    CHECK(cJSON_GetObjectItem(o, "line")->valueint == 3);
    cJSON *a = cJSON_GetObjectItem(o, "errors");
    CHECK(cJSON_GetArraySize(a) == 2);
    CHECK(!strcmp(cJSON_GetObjectItem(cJSON_GetArrayItem(a, 1), "rule")->valuestring,
                  "must be \"finite\""));
  }
  cJSON_Delete(o);
  free(s);
  cd_errors_free(&e);
}

TEST(random_ids_are_hex_and_distinct) {
  char a[CD_ID_HEX + 1], b[CD_ID_HEX + 1];
  CHECK(cd_random_id(a) == 0 && cd_random_id(b) == 0);
  CHECK(strlen(a) == 32 && strspn(a, "0123456789abcdef") == 32);
  CHECK(strcmp(a, b) != 0);
}

/* Entry with no model, in the given state (for the store tests). */
static cd_sim *fake_sim(cd_sim_state st) {
  cd_spec spec;
  memset(&spec, 0, sizeof spec);
  cd_sim *s = cd_sim_new(&spec, NULL);
  if (s) s->state = st;
  return s;
}

TEST(store_evicts_least_recently_used_finished) {
  cd_store *st = cd_store_new(3, 0);
  cd_sim *s[5];
  for (int i = 0; i < 5; i++) s[i] = fake_sim(i == 1 ? CD_SIM_RUNNING : CD_SIM_DONE);
  for (int i = 0; i < 3; i++) cd_store_put(st, s[i]);
  CHECK(cd_store_count(st) == 3);
  cd_sim *g = cd_store_get(st, s[0]->id); /* s0 becomes the most recent */
  CHECK(g == s[0]);
  cd_sim_unref(g);
  cd_store_put(st, s[3]); /* evicts s2: s1 is running, s0 was used */
  CHECK(cd_store_count(st) == 3);
  g = cd_store_get(st, s[2]->id);
  CHECK(g == NULL);
  g = cd_store_get(st, s[1]->id);
  CHECK(g == s[1]);
  cd_sim_unref(g);
  cd_store_put(st, s[4]); /* evicts s0 (oldest finished); s1 still kept */
  CHECK(cd_store_get(st, s[0]->id) == NULL);
  g = cd_store_get(st, s[1]->id);
  CHECK(g == s[1]);
  cd_sim_unref(g);
  CHECK(cd_store_get(st, "zz") == NULL);
  CHECK(cd_store_get(st, "0123456789abcdef0123456789abcdeX") == NULL);
  cd_store_remove(st, s[4]);
  CHECK(cd_store_count(st) == 2);
  CHECK(atomic_load(&s[2]->refs) == 1); /* only ours left after eviction */
  for (int i = 0; i < 5; i++) cd_sim_unref(s[i]);
  cd_store_free(st);
}

TEST(examples_are_edits_of_the_reference) {
  CHECK(cd_examples_count() == 3);
  size_t len = 0;
  char *ref = cd_example_json("reference", &len);
  char *rig = cd_example_json("rigid", NULL);
  char *p1 = cd_example_json("load-at-P1", NULL);
  CHECK(ref && rig && p1 && len == strlen(ref));
  CHECK(cd_example_json("nope", NULL) == NULL);
  cJSON *r = cJSON_Parse(rig), *l = cJSON_Parse(p1);
  CHECK(r && l);
  if (r)
    CHECK(!strcmp(cJSON_GetObjectItem(cJSON_GetObjectItem(r, "base"), "support")->valuestring,
                  "rigid"));
  if (l) {
    cJSON *ld;
    cJSON_ArrayForEach(ld, cJSON_GetObjectItem(l, "loads"))
        CHECK(!strcmp(cJSON_GetObjectItem(ld, "point")->valuestring, "P1"));
  }
  /* each example is a valid spec for the engine */
  const char *all[] = {ref, rig, p1};
  for (int i = 0; i < 3; i++) {
    if (!all[i]) continue;
    cd_spec s;
    cd_errors e;
    cd_errors_init(&e);
    cd_status st = cd_spec_parse(all[i], strlen(all[i]), NULL, &s, &e);
    CHECK_MSG(st == CD_OK, "example %d: %s %s", i, e.n ? e.e[0].path : "", e.n ? e.e[0].rule : "");
    if (st == CD_OK) cd_spec_free(&s);
    cd_errors_free(&e);
  }
  cJSON_Delete(r);
  cJSON_Delete(l);
  free(ref);
  free(rig);
  free(p1);
}

TEST(metrics_text_counts_requests) {
  cd_metrics *m = cd_metrics_new();
  cd_metrics_request(m, CD_ROUTE_HEALTH, 200);
  cd_metrics_request(m, CD_ROUTE_HEALTH, 200);
  cd_metrics_request(m, CD_ROUTE_SIMULATIONS, 503);
  cd_metrics_request(m, CD_ROUTE_NONE, 418);
  cd_metrics_simulation(m, 1, 0.25, 0.5);
  size_t len = 0;
  char *t = cd_metrics_text(m, 3, 1, 7, &len);
  CHECK(t && len == strlen(t));
  CHECK(t && strstr(t, "cranedyn_http_requests_total{route=\"health\",status=\"200\"} 2\n"));
  CHECK(t && strstr(t, "cranedyn_http_requests_total{route=\"simulations\",status=\"503\"} 1\n"));
  CHECK(t && strstr(t, "cranedyn_http_requests_total{route=\"none\",status=\"other\"} 1\n"));
  CHECK(t && strstr(t, "cranedyn_simulations_total{outcome=\"done\"} 1\n"));
  CHECK(t && strstr(t, "cranedyn_engine_seconds_total 0.250000\n"));
  CHECK(t && strstr(t, "cranedyn_queue_length 3\n"));
  CHECK(t && strstr(t, "cranedyn_store_entries 7\n"));
  free(t);
  cd_metrics_free(m);
}
