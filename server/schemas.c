/* The JSON Schemas of schemas/, embedded at build time (as openapi.json)
 * so that the binary serves exactly the files the tests check, and the
 * route GET /api/v1/schemas/{name}.json. */
#include "http_internal.h"

#include <stdint.h>
#include <string.h>

/* One embedded file: sym_text (NUL terminated) and sym_size (without the
 * NUL); the assembler computes the size. */
#define EMBED(sym, file)                                                                           \
  __asm__(".section .rodata\n"                                                                     \
          ".global " #sym "_text\n"                                                                \
          ".type " #sym "_text, @object\n"                                                         \
          ".balign 16\n" #sym "_text:\n"                                                           \
          ".incbin \"" file "\"\n"                                                                 \
          "1:\n"                                                                                   \
          ".byte 0\n"                                                                              \
          ".global " #sym "_size\n"                                                                \
          ".type " #sym "_size, @object\n"                                                         \
          ".balign 8\n" #sym "_size:\n"                                                            \
          ".quad 1b - " #sym "_text\n"                                                             \
          ".previous\n");                                                                          \
  extern const char sym##_text[];                                                                  \
  extern const uint64_t sym##_size;

EMBED(cd_schema_spec, "schemas/spec.json")
EMBED(cd_schema_result, "schemas/result.json")
EMBED(cd_schema_study, "schemas/study.json")
EMBED(cd_schema_study_result, "schemas/study-result.json")
EMBED(cd_schema_modes, "schemas/modes.json")
EMBED(cd_schema_problem, "schemas/problem.json")

static const struct {
  const char *name;
  const char *text;
  const uint64_t *size;
} schemas[] = {
    {"spec", cd_schema_spec_text, &cd_schema_spec_size},
    {"result", cd_schema_result_text, &cd_schema_result_size},
    {"study", cd_schema_study_text, &cd_schema_study_size},
    {"study-result", cd_schema_study_result_text, &cd_schema_study_result_size},
    {"modes", cd_schema_modes_text, &cd_schema_modes_size},
    {"problem", cd_schema_problem_text, &cd_schema_problem_size},
};
enum { NSCHEMA = sizeof schemas / sizeof schemas[0] };

/* Number of schemas and the name of schema i ("spec", "result", ...). */
int cd_schema_count(void) { return NSCHEMA; }
const char *cd_schema_name(int i) { return i >= 0 && i < NSCHEMA ? schemas[i].name : NULL; }

/* The schema called name (static storage, NUL terminated), NULL if none. */
const char *cd_schema_json(const char *name, size_t *len) {
  for (int i = 0; i < NSCHEMA; i++)
    if (!strcmp(schemas[i].name, name)) {
      if (len) *len = (size_t)*schemas[i].size;
      return schemas[i].text;
    }
  return NULL;
}

/* GET /api/v1/schemas/{name}.json */
enum MHD_Result cd_api_schema(cd_req *rq) {
  size_t len = 0;
  const char *doc = cd_schema_json(rq->par[0], &len);
  if (!doc) return cd_http_problem(rq, 404, "not-found", "Not Found", "no such schema", NULL, NULL);
  return cd_http_static_doc(rq, doc, len, "application/schema+json");
}
