/* Helpers shared by the engine tests: loading specs, running them. */
#ifndef CD_TEST_UTIL_H
#define CD_TEST_UTIL_H
#include "cdutil.h"
#include "cranedyn.h"
#include "model.h"

#include <stdlib.h>

/* A kinematic state named name sized for model m on the stack, freed when
 * it goes out of scope. */
#define TU_KIN(name, m)                                                                            \
  __attribute__((cleanup(cd_kin_free))) cd_kin name;                                               \
  if (cd_kin_alloc((m), &name) != 0) abort()

/* Reads a whole file (NUL-terminated, malloc'd) or NULL. */
char *tu_read_file(const char *path, size_t *len);
/* Parses JSON text into a model (asserting success). */
cd_model *tu_model_from_json(const char *json);
/* Reference crane model (data/paper-crane.json). */
cd_model *tu_reference_model(void);
/* The built-in reference crane grown to nlink chain links (copies of its
 * last), nsde SDEs, npoint points and nload loads (copies of the first;
 * the added loads of 1 kg), the last added of each named name (unless
 * NULL), the others numbered. malloc'd JSON text. */
char *tu_many_parts_json(int nlink, int nsde, int npoint, int nload, const char *name);
#endif
