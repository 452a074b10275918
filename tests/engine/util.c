/* Helpers shared by the engine tests. */
#include "util.h"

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
