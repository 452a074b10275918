/* Internal to the spec reader: typed, path-aware getters over a cJSON tree.
 * Each getter reports what is wrong as {path, rule} and returns 1 only when
 * it stored a valid value. */
#ifndef CD_SPEC_READ_H
#define CD_SPEC_READ_H

#include "cranedyn.h"

#include <cJSON.h>

#define RD_PATH 128

typedef struct {
  cd_errors *err;
} rd;

/* Parses JSON text strictly (no trailing text, no NUL); NULL with *st =
 * CD_EJSON and the line and column in err, or CD_ENOMEM. */
cJSON *cd_json_parse(const char *json, size_t len, cd_errors *err, cd_status *st);

/* out = parent + "." + key (or key alone at the top). */
void sr_join(char out[RD_PATH], const char *parent, const char *key);
/* out = parent + "[i]". */
void sr_index(char out[RD_PATH], const char *parent, int i);
/* Error at parent.key. */
void sr_fail(rd *r, const char *parent, const char *key, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
/* Flags every key of o not in allowed (NULL-terminated) and every
 * repeated key. */
void sr_keys(rd *r, const cJSON *o, const char *path, const char *const *allowed);

/* Child key of o, or NULL; "is required" when required and absent. */
const cJSON *sr_get(rd *r, const cJSON *o, const char *path, const char *key, int required);
const cJSON *sr_object(rd *r, const cJSON *o, const char *path, const char *key, int required);
const cJSON *sr_array(rd *r, const cJSON *o, const char *path, const char *key, int required);
/* A finite number. */
int sr_num(rd *r, const cJSON *o, const char *path, const char *key, int required, double *out);
/* sr_num that must also be > 0 (positive) or >= 0 (!positive). */
int sr_num_pos(rd *r, const cJSON *o, const char *path, const char *key, int required, int positive,
               double *out);
/* A whole number in [lo, hi]. */
int sr_int(rd *r, const cJSON *o, const char *path, const char *key, int required, int lo, int hi,
           int *out);
/* An array of exactly n finite numbers. */
int sr_vec(rd *r, const cJSON *o, const char *path, const char *key, int n, int required,
           double *out);
/* A finite number given the item itself (path is the item's own path). */
int sr_num_item(rd *r, const cJSON *it, const char *path, double *out);
int sr_bool(rd *r, const cJSON *o, const char *path, const char *key, int required, int *out);
/* The text of a string member (valid UTF-8; owned by the tree), or NULL. */
const char *sr_text(rd *r, const cJSON *o, const char *path, const char *key, int required);
/* *out (NULL or malloc'd) replaced by a malloc'd copy of text; 0 (with
 * the error at path.key) out of memory. */
int sr_set(rd *r, const char *path, const char *key, const char *text, char **out);
/* A string: *out (NULL or malloc'd) replaced by a malloc'd copy. */
int sr_str(rd *r, const cJSON *o, const char *path, const char *key, int required, char **out);
/* A name (JSON key, CSV column): at least one character, no control
 * characters, commas, quotes or backslashes, no space at either end; into
 * *out as sr_str does. */
int sr_name(rd *r, const cJSON *o, const char *path, const char *key, int required, char **out);
/* One of the NULL-terminated names; *out = its index. */
int sr_enum(rd *r, const cJSON *o, const char *path, const char *key, const char *const *names,
            int required, int *out);

/* Most knots a drive table may have. */
#define CD_SPEC_MAX_KNOTS 100000

/* Which optional fields the text gave (defaults derived from others). */
typedef struct {
  int output_dt, beta, gamma;
  int sdes_bad;  /* reading base.sdes gave errors */
  int links_bad; /* "links" missing or not an array */
} sr_given;

/* Rules across fields (support stiffness, output_dt, step limit, Newmark
 * stability); fields that failed to read keep their defaults. */
void cd_spec_check(rd *r, const cd_spec *s, const cd_spec_limits *lim, const sr_given *g);
/* Inertia [Ixx Iyy Izz Ixy Ixz Iyz] at path: positive definite (or, for a
 * load, semi-definite) and the triangle inequality of its principal
 * moments. */
void cd_spec_check_inertia(rd *r, const char *path, const double I[6], int definite);
/* Principal moments (eigenvalues, ascending) of the inertia tensor. */
void cd_spec_principal_moments(const double I[6], double lam[3]);
/* Fills the defaults that depend on other fields (output_dt, HHT's beta and
 * gamma) where the text left them out. */
void cd_spec_derived_defaults(cd_spec *s, const sr_given *g);

#endif
