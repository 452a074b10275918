/* Typed, path-aware getters over a cJSON tree for the spec reader. */
#include "spec_read.h"

#include <assert.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Joins parent and key with a dot. */
void sr_join(char out[RD_PATH], const char *parent, const char *key) {
  int n;
  if (!parent || !*parent)
    n = snprintf(out, RD_PATH, "%s", key);
  else if (!key || !*key)
    n = snprintf(out, RD_PATH, "%s", parent);
  else
    n = snprintf(out, RD_PATH, "%s.%s", parent, key);
  if (n >= RD_PATH) out[RD_PATH - 1] = 0; /* cut, never overrun */
}

/* Appends an array index (a path too long is cut, never overrun). */
void sr_index(char out[RD_PATH], const char *parent, int i) {
  if (snprintf(out, RD_PATH, "%s[%d]", parent, i) >= RD_PATH) out[RD_PATH - 1] = 0;
}

/* Records an error at parent.key. */
void sr_fail(rd *r, const char *parent, const char *key, const char *fmt, ...) {
  char path[RD_PATH], rule[sizeof r->err->e[0].rule];
  va_list ap;
  sr_join(path, parent, key);
  va_start(ap, fmt);
  vsnprintf(rule, sizeof rule, fmt, ap);
  va_end(ap);
  cd_errors_add(r->err, path, "%s", rule);
}

/* Unknown and repeated keys of an object (cJSON keeps both duplicates).
 * O(keys x allowed), so a huge object cannot make it slow. */
void sr_keys(rd *r, const cJSON *o, const char *path, const char *const *allowed) {
  unsigned char seen[32] = {0};
  for (const cJSON *c = o->child; c; c = c->next) {
    const char *k = c->string ? c->string : "";
    int known = -1;
    for (int i = 0; i < 32 && allowed[i]; i++)
      if (!strcmp(allowed[i], k)) known = i;
    if (known < 0)
      sr_fail(r, path, k, "unknown key");
    else if (seen[known])
      sr_fail(r, path, k, "duplicate key");
    else
      seen[known] = 1;
  }
}

/* Looks a key up; absent and required is an error. */
const cJSON *sr_get(rd *r, const cJSON *o, const char *path, const char *key, int required) {
  const cJSON *it = o ? cJSON_GetObjectItemCaseSensitive(o, key) : NULL;
  if (!it && required && o) sr_fail(r, path, key, "is required");
  return it;
}

/* Child that must be an object. */
const cJSON *sr_object(rd *r, const cJSON *o, const char *path, const char *key, int required) {
  const cJSON *it = sr_get(r, o, path, key, required);
  if (it && !cJSON_IsObject(it)) {
    sr_fail(r, path, key, "expected an object");
    return NULL;
  }
  return it;
}

/* Child that must be an array. */
const cJSON *sr_array(rd *r, const cJSON *o, const char *path, const char *key, int required) {
  const cJSON *it = sr_get(r, o, path, key, required);
  if (it && !cJSON_IsArray(it)) {
    sr_fail(r, path, key, "expected an array");
    return NULL;
  }
  return it;
}

/* The item must be a finite number (cJSON reads 1e999 as inf). */
int sr_num_item(rd *r, const cJSON *it, const char *path, double *out) {
  if (!cJSON_IsNumber(it)) {
    cd_errors_add(r->err, path, "expected a number");
    return 0;
  }
  if (!isfinite(it->valuedouble)) {
    cd_errors_add(r->err, path, "must be finite");
    return 0;
  }
  *out = it->valuedouble;
  return 1;
}

/* Child that must be a finite number. */
int sr_num(rd *r, const cJSON *o, const char *path, const char *key, int required, double *out) {
  const cJSON *it = sr_get(r, o, path, key, required);
  if (!it) return 0;
  char p[RD_PATH];
  sr_join(p, path, key);
  return sr_num_item(r, it, p, out);
}

/* Finite number, > 0 or >= 0. */
int sr_num_pos(rd *r, const cJSON *o, const char *path, const char *key, int required, int positive,
               double *out) {
  double v;
  if (!sr_num(r, o, path, key, required, &v)) return 0;
  if (positive ? !(v > 0) : !(v >= 0)) {
    sr_fail(r, path, key, positive ? "must be > 0" : "must be >= 0");
    return 0;
  }
  *out = v;
  return 1;
}

/* Whole number within [lo, hi]. */
int sr_int(rd *r, const cJSON *o, const char *path, const char *key, int required, int lo, int hi,
           int *out) {
  double v;
  if (!sr_num(r, o, path, key, required, &v)) return 0;
  if (v != floor(v)) {
    sr_fail(r, path, key, "expected a whole number");
    return 0;
  }
  if (v < lo || v > hi) {
    sr_fail(r, path, key, "must be in [%d, %d]", lo, hi);
    return 0;
  }
  *out = (int)v;
  return 1;
}

/* Array of exactly n finite numbers; all entries checked. */
int sr_vec(rd *r, const cJSON *o, const char *path, const char *key, int n, int required,
           double *out) {
  assert(n >= 1 && n <= 8);
  const cJSON *it = sr_get(r, o, path, key, required);
  if (!it) return 0;
  if (!cJSON_IsArray(it) || cJSON_GetArraySize(it) != n) {
    sr_fail(r, path, key, "expected an array of %d numbers", n);
    return 0;
  }
  char p[RD_PATH], pi[RD_PATH];
  sr_join(p, path, key);
  int ok = 1, i = 0;
  double v[8] = {0};
  for (const cJSON *c = it->child; c && i < 8; c = c->next, i++) {
    sr_index(pi, p, i);
    if (!sr_num_item(r, c, pi, &v[i])) ok = 0;
  }
  if (ok)
    for (i = 0; i < n; i++) out[i] = v[i];
  return ok;
}

/* true or false. */
int sr_bool(rd *r, const cJSON *o, const char *path, const char *key, int required, int *out) {
  const cJSON *it = sr_get(r, o, path, key, required);
  if (!it) return 0;
  if (!cJSON_IsBool(it)) {
    sr_fail(r, path, key, "expected true or false");
    return 0;
  }
  *out = cJSON_IsTrue(it) ? 1 : 0;
  return 1;
}

/* Is s well-formed UTF-8 (no overlong forms, surrogates or code points
 * beyond U+10FFFF)? */
static int utf8_valid(const unsigned char *s) {
  while (*s) {
    const unsigned c = *s;
    int n;
    unsigned cp, min;
    if (c < 0x80) {
      s++;
      continue;
    }
    if ((c & 0xe0) == 0xc0)
      n = 1, cp = c & 0x1f, min = 0x80;
    else if ((c & 0xf0) == 0xe0)
      n = 2, cp = c & 0x0f, min = 0x800;
    else if ((c & 0xf8) == 0xf0)
      n = 3, cp = c & 0x07, min = 0x10000;
    else
      return 0;
    for (int i = 1; i <= n; i++) {
      if ((s[i] & 0xc0) != 0x80) return 0;
      cp = (cp << 6) | (s[i] & 0x3f);
    }
    if (cp < min || cp > 0x10ffff || (cp >= 0xd800 && cp <= 0xdfff)) return 0;
    s += n + 1;
  }
  return 1;
}

/* The text of a string member (valid UTF-8), or NULL with the error. */
const char *sr_text(rd *r, const cJSON *o, const char *path, const char *key, int required) {
  const cJSON *it = sr_get(r, o, path, key, required);
  if (!it) return NULL;
  if (!cJSON_IsString(it)) {
    sr_fail(r, path, key, "expected a string");
    return NULL;
  }
  if (!utf8_valid((const unsigned char *)it->valuestring)) {
    sr_fail(r, path, key, "must be valid UTF-8");
    return NULL;
  }
  return it->valuestring;
}

/* *out = a malloc'd copy of text (the old one freed). */
int sr_set(rd *r, const char *path, const char *key, const char *text, char **out) {
  char *c = strdup(text);
  if (!c) {
    sr_fail(r, path, key, "out of memory");
    return 0;
  }
  free(*out);
  *out = c;
  return 1;
}

int sr_str(rd *r, const cJSON *o, const char *path, const char *key, int required, char **out) {
  const char *t = sr_text(r, o, path, key, required);
  return t && sr_set(r, path, key, t, out);
}

/* Name usable as a JSON key and CSV column: no control characters, no
 * comma, quote or backslash, no space at either end; any length. */
int sr_name(rd *r, const cJSON *o, const char *path, const char *key, int required, char **out) {
  const char *t = sr_text(r, o, path, key, required);
  if (!t) return 0;
  const size_t n = strlen(t);
  int ok = n > 0 && t[0] != ' ' && t[n - 1] != ' ';
  for (const unsigned char *c = (const unsigned char *)t; *c; c++)
    if (*c < 0x20 || *c == 0x7f || *c == ',' || *c == '"' || *c == '\\') ok = 0;
  if (!ok) {
    sr_fail(r, path, key,
            "must be at least 1 character without control characters, commas, quotes or "
            "backslashes, and no space at either end");
    return 0;
  }
  return sr_set(r, path, key, t, out);
}

/* One string out of a fixed set. */
int sr_enum(rd *r, const cJSON *o, const char *path, const char *key, const char *const *names,
            int required, int *out) {
  const cJSON *it = sr_get(r, o, path, key, required);
  if (!it) return 0;
  if (cJSON_IsString(it))
    for (int i = 0; names[i]; i++)
      if (!strcmp(names[i], it->valuestring)) {
        *out = i;
        return 1;
      }
  char list[160] = "";
  size_t used = 0;
  for (int i = 0; names[i] && used < sizeof list; i++)
    used += (size_t)snprintf(list + used, sizeof list - used, "%s\"%s\"", i ? ", " : "", names[i]);
  sr_fail(r, path, key, "must be one of %s", list);
  return 0;
}
