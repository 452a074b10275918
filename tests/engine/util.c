/* Helpers shared by the engine tests. */
#include "util.h"

#include <cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"

char *tu_read_file(const char *path, size_t *len) { return cd_read_file(path, len); }

cd_model *tu_model_from_json(const char *json) {
  cd_spec s;
  cd_errors err;
  cd_errors_init(&err);
  cd_status st = cd_spec_parse(json, strlen(json), NULL, &s, &err);
  for (int i = 0; i < err.n; i++)
    fprintf(stderr, "    spec: %s: %s\n", err.e[i].path, err.e[i].rule);
  CHECK(st == CD_OK);
  cd_model *m = st == CD_OK ? cd_model_new(&s, &err) : NULL;
  if (st == CD_OK) cd_spec_free(&s);
  cd_errors_free(&err);
  return m;
}

cd_model *tu_reference_model(void) {
  char *j = tu_read_file("data/paper-crane.json", NULL);
  CHECK(j != NULL);
  cd_model *m = j ? tu_model_from_json(j) : NULL;
  free(j);
  return m;
}

/* Appends copies of item k of array a (its "name" replaced by the numbered
 * prefix%d, or dropped when prefix is NULL) until a has n items; the last
 * one named name when name is given. */
static void grow(cJSON *a, int k, int n, const char *prefix, const char *name) {
  const int n0 = cJSON_GetArraySize(a);
  for (int i = n0; i < n; i++) {
    cJSON *c = cJSON_Duplicate(cJSON_GetArrayItem(a, k), 1);
    char nm[32];
    snprintf(nm, sizeof nm, "%s%d", prefix ? prefix : "", i);
    if (name && i == n - 1)
      cJSON_ReplaceItemInObject(c, "name", cJSON_CreateString(name));
    else if (prefix)
      cJSON_ReplaceItemInObject(c, "name", cJSON_CreateString(nm));
    else
      cJSON_DeleteItemFromObject(c, "name");
    cJSON_AddItemToArray(a, c);
  }
}

char *tu_many_parts_json(int nlink, int nsde, int npoint, int nload, const char *name) {
  cJSON *root = cJSON_Parse(cd_reference_spec_json());
  if (!root) return NULL;
  cJSON *sdes = cJSON_GetObjectItem(cJSON_GetObjectItem(root, "base"), "sdes");
  grow(cJSON_GetObjectItem(root, "links"), 5, nlink, "extra", name);
  grow(sdes, 0, nsde, NULL, name);
  grow(cJSON_GetObjectItem(root, "points"), 0, npoint, "Q", name);
  cJSON *loads = cJSON_GetObjectItem(root, "loads");
  const int nload0 = cJSON_GetArraySize(loads);
  grow(loads, 0, nload, NULL, name);
  for (int i = nload0; i < nload; i++)
    cJSON_ReplaceItemInObject(cJSON_GetArrayItem(loads, i), "mass", cJSON_CreateNumber(1));
  char *txt = cJSON_PrintUnformatted(root);
  cJSON_Delete(root);
  if (!txt) return NULL;
  char *out = strdup(txt); /* free()-able */
  cJSON_free(txt);
  return out;
}
