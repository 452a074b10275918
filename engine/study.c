/* Studies: a base spec and the parameters to vary, expanded into the full
 * spec of every variant (a grid of the axes, or the axes zipped), each
 * variant's rigid-support twin, and the comparison of their results. */
#include <cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cdutil.h"
#include "model.h"
#include "numfmt.h"
#include "spec_read.h"

enum { MAX_AXES = 8, MAX_OPTIONS = 1000, MAX_SETS = 16 };

typedef struct {
  char label[96];
  int nset;
  const char *path[MAX_SETS];
  cJSON *value[MAX_SETS]; /* owned by the axis' tree */
} option;

typedef struct {
  int n;
  option *o;  /* (n) */
  cJSON *own; /* values made here (ranges), freed with the axis */
} axis;

/* ------------------------------------------------------- path setting */

/* Sets key path (dot-separated, "key[sel]" with sel an index, "*" or a
 * name) under node to a copy of value; returns how many places were set,
 * or -1 with *why filled. */
static int set_path(cJSON *node, const char *path, const cJSON *value, const char **why) {
  const char *dot = strchr(path, '.'), *br = strchr(path, '[');
  const char *end = dot ? dot : path + strlen(path);
  if (br && br < end) end = br;
  char key[64];
  const size_t kl = (size_t)(end - path);
  if (kl == 0 || kl >= sizeof key || !cJSON_IsObject(node)) {
    *why = kl == 0 ? "empty path segment" : "path goes through a value that is not an object";
    return -1;
  }
  memcpy(key, path, kl);
  key[kl] = 0;
  if (*end == '[') {
    const char *close = strchr(end, ']');
    if (!close || close - end - 1 >= 64) {
      *why = "unclosed [ in path";
      return -1;
    }
    char sel[64];
    memcpy(sel, end + 1, (size_t)(close - end - 1));
    sel[close - end - 1] = 0;
    const char *rest = close[1] == '.' ? close + 2 : close + 1;
    cJSON *arr = cJSON_GetObjectItemCaseSensitive(node, key);
    if (!cJSON_IsArray(arr)) {
      *why = "path names an array that is not there";
      return -1;
    }
    int count = 0, i = 0;
    cJSON *el;
    cJSON_ArrayForEach(el, arr) {
      const cJSON *nm = cJSON_GetObjectItemCaseSensitive(el, "name");
      char *endp;
      const long idx = strtol(sel, &endp, 10);
      const int match = !strcmp(sel, "*") || (*endp == 0 && endp != sel && idx == i) ||
                        (cJSON_IsString(nm) && !strcmp(nm->valuestring, sel));
      i++;
      if (!match) continue;
      if (!*rest) {
        cJSON *copy = cJSON_Duplicate(value, 1);
        if (!copy || !cJSON_ReplaceItemViaPointer(arr, el, copy)) return -1;
        el = copy;
        count++;
        continue;
      }
      const int k = set_path(el, rest, value, why);
      if (k < 0) return -1;
      count += k;
    }
    if (count == 0) *why = "path selects no element";
    return count ? count : -1;
  }
  if (*end == 0) {
    cJSON *copy = cJSON_Duplicate(value, 1);
    if (!copy) return -1;
    if (cJSON_GetObjectItemCaseSensitive(node, key))
      cJSON_ReplaceItemInObjectCaseSensitive(node, key, copy);
    else
      cJSON_AddItemToObject(node, key, copy);
    return 1;
  }
  cJSON *child = cJSON_GetObjectItemCaseSensitive(node, key);
  if (!child) {
    *why = "path names a key that is not there";
    return -1;
  }
  return set_path(child, end + 1, value, why);
}

/* ------------------------------------------------------------ reading */

/* Short text of a value for labels: numbers as %g, strings as they are. */
static void value_text(const cJSON *v, char *out, size_t n) {
  if (cJSON_IsNumber(v))
    snprintf(out, n, "%g", v->valuedouble);
  else if (cJSON_IsString(v))
    snprintf(out, n, "%.31s", v->valuestring);
  else if (cJSON_IsBool(v))
    snprintf(out, n, "%s", cJSON_IsTrue(v) ? "true" : "false");
  else
    snprintf(out, n, "...");
}

/* Short name of a path for default labels: its last key, with the key
 * before it when that is one or two letters ("base.sdes[*].z.c" -> "z.c",
 * "loads[0].point" -> "point"). */
static void short_name(const char *path, char *out, size_t n) {
  char segs[2][64] = {"", ""};
  const char *p = path;
  while (*p) {
    size_t k = strcspn(p, ".[");
    memcpy(segs[0], segs[1], sizeof segs[0]);
    snprintf(segs[1], sizeof segs[1], "%.*s", (int)(k < 63 ? k : 63), p);
    p += k;
    if (*p == '[') p += strcspn(p, "]") + (p[strcspn(p, "]")] ? 1 : 0);
    if (*p == '.') p++;
  }
  if (strlen(segs[1]) <= 2 && segs[0][0])
    snprintf(out, n, "%.40s.%.2s", segs[0], segs[1]);
  else
    snprintf(out, n, "%.40s", segs[1]);
}

/* One axis from its JSON; errors under path. */
static int read_axis(rd *r, const cJSON *a, const char *path, axis *ax) {
  static const char *const keys[] = {"path",   "values",   "range", "label",
                                     "labels", "variants", NULL};
  sr_keys(r, a, path, keys);
  const cJSON *p = cJSON_GetObjectItemCaseSensitive(a, "path");
  const cJSON *vals = cJSON_GetObjectItemCaseSensitive(a, "values");
  const cJSON *range = cJSON_GetObjectItemCaseSensitive(a, "range");
  const cJSON *vars = cJSON_GetObjectItemCaseSensitive(a, "variants");
  const cJSON *lab = cJSON_GetObjectItemCaseSensitive(a, "label");
  const char *label = cJSON_IsString(lab) ? lab->valuestring : NULL;
  *ax = (axis){0};
  if (vars) {
    if (!cJSON_IsArray(vars) || cJSON_GetArraySize(vars) < 1 ||
        cJSON_GetArraySize(vars) > MAX_OPTIONS) {
      sr_fail(r, path, "variants", "must be an array of 1 to %d variants", MAX_OPTIONS);
      return -1;
    }
    ax->n = cJSON_GetArraySize(vars);
    ax->o = calloc((size_t)ax->n, sizeof(option));
    if (!ax->o) return -1;
    int i = 0;
    const cJSON *v;
    cJSON_ArrayForEach(v, vars) {
      char vp[RD_PATH];
      sr_index(vp, path, i);
      option *o = &ax->o[i++];
      const cJSON *vl = cJSON_GetObjectItemCaseSensitive(v, "label");
      const cJSON *set = cJSON_GetObjectItemCaseSensitive(v, "set");
      if (!cJSON_IsString(vl) || !cJSON_IsObject(set)) {
        sr_fail(r, vp, "", "a variant is {\"label\": text, \"set\": {path: value, ...}}");
        continue;
      }
      snprintf(o->label, sizeof o->label, "%s", vl->valuestring);
      const cJSON *kv;
      cJSON_ArrayForEach(kv, set) {
        if (o->nset == MAX_SETS) {
          sr_fail(r, vp, "set", "at most %d paths", MAX_SETS);
          break;
        }
        o->path[o->nset] = kv->string;
        o->value[o->nset++] = (cJSON *)kv;
      }
    }
    return 0;
  }
  if (!cJSON_IsString(p)) {
    sr_fail(r, path, "path", "is required (or give \"variants\")");
    return -1;
  }
  if (cJSON_IsArray(vals) == !!range) {
    sr_fail(r, path, "values", "give either values or range");
    return -1;
  }
  if (range) {
    double from = 0, to = 0;
    int n = 0, lg = 0;
    char rp[RD_PATH];
    sr_join(rp, path, "range");
    static const char *const rkeys[] = {"from", "to", "n", "log", NULL};
    sr_keys(r, range, rp, rkeys);
    int ok = sr_num(r, range, rp, "from", 1, &from) & sr_num(r, range, rp, "to", 1, &to) &
             sr_int(r, range, rp, "n", 1, 1, MAX_OPTIONS, &n);
    sr_bool(r, range, rp, "log", 0, &lg);
    if (!ok) return -1;
    if (lg && (from <= 0 || to <= 0)) {
      sr_fail(r, rp, "from", "a log range needs from > 0 and to > 0");
      return -1;
    }
    ax->own = cJSON_CreateArray();
    for (int i = 0; i < n; i++) {
      const double s = n == 1 ? 0 : (double)i / (n - 1);
      const double x = lg ? from * pow(to / from, s) : from + (to - from) * s;
      cJSON_AddItemToArray(ax->own, cJSON_CreateNumber(x));
    }
    vals = ax->own;
  }
  ax->n = cJSON_GetArraySize(vals);
  if (ax->n < 1 || ax->n > MAX_OPTIONS) {
    sr_fail(r, path, "values", "must hold 1 to %d values", MAX_OPTIONS);
    return -1;
  }
  ax->o = calloc((size_t)ax->n, sizeof(option));
  if (!ax->o) return -1;
  const cJSON *labels = cJSON_GetObjectItemCaseSensitive(a, "labels");
  int i = 0;
  const cJSON *v;
  cJSON_ArrayForEach(v, vals) {
    option *o = &ax->o[i];
    char vt[32];
    value_text(v, vt, sizeof vt);
    const cJSON *li = cJSON_GetArrayItem(labels, i);
    if (cJSON_IsString(li))
      snprintf(o->label, sizeof o->label, "%s", li->valuestring);
    else {
      char nm[48];
      short_name(p->valuestring, nm, sizeof nm);
      snprintf(o->label, sizeof o->label, "%s=%s", label ? label : nm, vt);
    }
    o->nset = 1;
    o->path[0] = p->valuestring;
    o->value[0] = (cJSON *)v;
    i++;
  }
  return 0;
}

/* ------------------------------------------------------------ expand */

/* Appends text to a label, with ", " between parts. */
static void label_add(char *label, size_t n, const char *part) {
  const size_t l = strlen(label);
  snprintf(label + l, n - l, "%s%s", l ? ", " : "", part);
}

/* Builds variant k (options idx[] of the axes) from the base tree; *twin is
 * the text of its rigid-support twin (malloc'd), NULL if it is rigid. */
static int make_variant(rd *r, const cJSON *base, const axis *ax, int nax, const int *idx, int k,
                        cd_variant *v, char **twin) {
  cJSON *t = cJSON_Duplicate(base, 1), *changes = cJSON_CreateObject();
  *twin = NULL;
  if (!t || !changes) {
    cJSON_Delete(t);
    cJSON_Delete(changes);
    return -1;
  }
  v->label[0] = 0;
  v->twin = -1;
  for (int a = 0; a < nax; a++) {
    const option *o = &ax[a].o[idx[a]];
    label_add(v->label, sizeof v->label, o->label);
    for (int s = 0; s < o->nset; s++) {
      const char *why = "cannot set";
      if (set_path(t, o->path[s], o->value[s], &why) < 0) {
        char vp[RD_PATH];
        sr_index(vp, "variants", k);
        sr_fail(r, vp, "", "%s: %s", o->path[s], why);
      }
      cJSON_DeleteItemFromObjectCaseSensitive(changes, o->path[s]);
      cJSON_AddItemToObject(changes, o->path[s], cJSON_Duplicate(o->value[s], 1));
    }
  }
  v->spec_json = cJSON_PrintUnformatted(t);
  v->changes_json = cJSON_PrintUnformatted(changes);
  cJSON_Delete(changes);
  const cJSON *b = cJSON_GetObjectItemCaseSensitive(t, "base");
  const cJSON *sup = cJSON_GetObjectItemCaseSensitive(b, "support");
  if (cJSON_IsObject(b) && !(cJSON_IsString(sup) && !strcmp(sup->valuestring, "rigid"))) {
    cJSON *rs = cJSON_CreateString("rigid");
    const char *why;
    /* a rigid base ignores its supports: drop them so that variants that
     * differ only there share one twin */
    if (rs && set_path(t, "base.support", rs, &why) > 0) {
      cJSON_DeleteItemFromObjectCaseSensitive(cJSON_GetObjectItemCaseSensitive(t, "base"), "sdes");
      *twin = cJSON_PrintUnformatted(t);
    }
    cJSON_Delete(rs);
  }
  cJSON_Delete(t);
  return v->spec_json && v->changes_json ? 0 : -1;
}

/* FNV-1a hash of a text, to find repeated twins quickly. */
static unsigned long long text_hash(const char *s) {
  unsigned long long h = 1469598103934665603ULL;
  for (; *s; s++) h = (h ^ (unsigned char)*s) * 1099511628211ULL;
  return h;
}

/* Checks a variant's spec; its errors go into err under "variants[k]". */
static void check_variant(cd_errors *err, const cd_spec_limits *lim, int k, const cd_variant *v) {
  cd_errors e;
  cd_errors_init(&e);
  cd_spec s;
  if (cd_spec_parse(v->spec_json, strlen(v->spec_json), lim, &s, &e) == CD_OK) cd_spec_free(&s);
  for (int i = 0; i < e.n; i++) {
    char p[sizeof e.e[i].path + 32];
    snprintf(p, sizeof p, "variants[%d].%s", k, e.e[i].path);
    cd_errors_add(err, p, "%s (variant %s)", e.e[i].rule, v->label);
  }
  cd_errors_free(&e);
}

/* Reads the study, expands every variant and checks its spec. */
cd_status cd_study_parse(const char *json, size_t len, const cd_spec_limits *lim, cd_study *st,
                         cd_errors *err) {
  memset(st, 0, sizeof *st);
  if (!(st->name = strdup("study"))) return CD_ENOMEM;
  cd_status status = CD_OK;
  cJSON *root = cd_json_parse(json ? json : "", json ? len : 0, err, &status);
  if (!root) {
    cd_study_free(st);
    return status;
  }
  rd r = {err};
  const int before = err->n;
  axis ax[MAX_AXES];
  memset(ax, 0, sizeof ax);
  int nax = 0;
  cJSON *base = NULL;
  if (!cJSON_IsObject(root)) {
    cd_errors_add(err, "", "expected an object");
    goto done;
  }
  static const char *const keys[] = {"name", "description", "base", "vary", "combine", NULL};
  sr_keys(&r, root, "", keys);
  sr_str(&r, root, "", "name", 0, &st->name);
  const cJSON *b = cJSON_GetObjectItemCaseSensitive(root, "base");
  if (!b || (cJSON_IsString(b) && !strcmp(b->valuestring, "reference"))) {
    base = cJSON_Parse(cd_reference_spec_json());
  } else if (cJSON_IsObject(b)) {
    base = cJSON_Duplicate(b, 1);
  } else {
    sr_fail(&r, "", "base", "must be a crane spec object or \"reference\"");
  }
  static const char *const combines[] = {"grid", "zip", NULL};
  int zip = 0;
  sr_enum(&r, root, "", "combine", combines, 0, &zip);
  const cJSON *vary = sr_array(&r, root, "", "vary", 1);
  if (vary && (cJSON_GetArraySize(vary) < 1 || cJSON_GetArraySize(vary) > MAX_AXES))
    sr_fail(&r, "", "vary", "must hold 1 to %d parameters", MAX_AXES);
  else if (vary) {
    const cJSON *a;
    cJSON_ArrayForEach(a, vary) {
      char ap[RD_PATH];
      sr_index(ap, "vary", nax);
      if (!cJSON_IsObject(a)) {
        sr_fail(&r, ap, "", "expected an object");
        ax[nax++] = (axis){0};
        continue;
      }
      read_axis(&r, a, ap, &ax[nax++]);
    }
  }
  if (err->n > before || !base) goto done;
  long count = zip ? ax[0].n : 1;
  for (int a = 0; a < nax; a++) {
    if (zip && ax[a].n != ax[0].n) {
      char ap[RD_PATH];
      sr_index(ap, "vary", a);
      sr_fail(&r, ap, "",
              "\"zip\" needs as many values in every parameter (%d here, %d in the first)", ax[a].n,
              ax[0].n);
    }
    if (!zip) count = count * ax[a].n > CD_MAX_VARIANTS ? CD_MAX_VARIANTS + 1 : count * ax[a].n;
  }
  if (count > CD_MAX_VARIANTS) sr_fail(&r, "", "vary", "more than %d variants", CD_MAX_VARIANTS);
  if (nax < 1 || count < 1) status = CD_ESPEC; /* failed, but err was too full to say so */
  if (err->n > before || status != CD_OK) goto done;
  st->v = calloc((size_t)count, sizeof(cd_variant));
  st->twin_json = calloc((size_t)count, sizeof(char *));
  unsigned long long *th = calloc((size_t)count, sizeof *th);
  if (!st->v || !st->twin_json || !th) {
    free(th);
    status = CD_ENOMEM;
    goto done;
  }
  int idx[MAX_AXES] = {0};
  for (long k = 0; k < count; k++) {
    for (int a = 0; a < nax; a++) idx[a] = zip ? (int)k : idx[a];
    cd_variant *v = &st->v[st->nvariant++];
    char *twin;
    if (make_variant(&r, base, ax, nax, idx, (int)k, v, &twin) != 0) {
      status = CD_ENOMEM;
      break;
    }
    if (err->n - before < 50) check_variant(err, lim, (int)k, v);
    if (twin) {
      const unsigned long long h = text_hash(twin);
      int t = 0;
      while (t < st->ntwin && !(th[t] == h && !strcmp(st->twin_json[t], twin))) t++;
      if (t == st->ntwin) {
        th[t] = h;
        st->twin_json[st->ntwin++] = twin;
      } else {
        cJSON_free(twin);
      }
      v->twin = t;
    }
    /* next grid index, the last axis fastest */
    for (int a = nax - 1; !zip && a >= 0; a--) {
      if (++idx[a] < ax[a].n) break;
      idx[a] = 0;
    }
  }
  free(th);
done:
  for (int a = 0; a < nax; a++) {
    free(ax[a].o);
    cJSON_Delete(ax[a].own);
  }
  cJSON_Delete(base);
  cJSON_Delete(root);
  if (status == CD_OK && err->n > before) status = CD_ESPEC;
  if (status != CD_OK) cd_study_free(st);
  return status;
}

void cd_study_free(cd_study *st) {
  for (int i = 0; i < st->nvariant; i++) {
    cJSON_free(st->v[i].spec_json);
    cJSON_free(st->v[i].changes_json);
  }
  for (int i = 0; i < st->ntwin; i++) cJSON_free(st->twin_json[i]);
  free(st->v);
  free(st->twin_json);
  free(st->name);
  memset(st, 0, sizeof *st);
}

/* ----------------------------------------------------------- builtins */

static const char *const builtin_names[] = {"rigid-vs-flexible", "stiffness-by-fixing-point"};
static const char *const builtin_json[] = {
    "{\"name\": \"Rigid versus flexible support (the paper's table 3)\", \"base\": \"reference\","
    " \"vary\": [{\"label\": \"support\", \"variants\": ["
    "{\"label\": \"rigid\", \"set\": {\"base.support\": \"rigid\"}},"
    "{\"label\": \"flexible\", \"set\": {}}]}]}",
    "{\"name\": \"Support stiffness by fixing point of the load (the paper's table 4)\","
    " \"base\": \"reference\", \"vary\": ["
    "{\"path\": \"base.sdes[*].z.c\", \"values\": [5e6, 1e6, 5e5], \"label\": \"c_z\"},"
    "{\"path\": \"loads[0].point\", \"values\": [\"P1\", \"P2\"], \"label\": \"load at\"}]}"};

const char *const *cd_study_builtin_names(int *n) {
  *n = (int)(sizeof builtin_names / sizeof builtin_names[0]);
  return builtin_names;
}

const char *cd_study_builtin_json(const char *name) {
  for (size_t i = 0; i < sizeof builtin_names / sizeof builtin_names[0]; i++)
    if (!strcmp(name, builtin_names[i])) return builtin_json[i];
  return NULL;
}

/* ---------------------------------------------------------- comparing */

double cd_result_deviation(const cd_result *a, const cd_result *b, double *per_point) {
  if (a->n != b->n || a->npoint != b->npoint || a->n == 0) return -1;
  for (int j = 0; j < a->n; j++)
    if (fabs(a->t[j] - b->t[j]) > 1e-9) return -1;
  double all = 0;
  for (int k = 0; k < a->npoint; k++) {
    double worst = 0;
    for (int j = 0; j < a->n; j++) {
      const double *p = a->points + ((size_t)j * a->npoint + k) * 3;
      const double *q = b->points + ((size_t)j * b->npoint + k) * 3;
      worst = fmax(worst, sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) +
                               (p[2] - q[2]) * (p[2] - q[2])));
    }
    if (per_point) per_point[k] = worst;
    all = fmax(all, worst);
  }
  return all;
}

/* A JSON string literal of text. */
static void sb_str(cd_buf *b, const char *t) {
  cJSON *s = cJSON_CreateString(t);
  char *q = s ? cJSON_PrintUnformatted(s) : NULL;
  if (q)
    cd_buf_put(b, q, strlen(q));
  else
    b->oom = 1;
  cJSON_free(q);
  cJSON_Delete(s);
}

/* One run's summary (the result without series) as a member. */
static void sb_item(cd_buf *b, const cd_study_item *it) {
  cd_buf_printf(b, "\"status\":\"%s\"", cd_status_name(it->status));
  if (it->message && *it->message) {
    cd_buf_puts(b, ",\"message\":");
    sb_str(b, it->message);
  }
  if (it->summary_json) { /* written when the run ended */
    cd_buf_puts(b, ",\"result\":");
    cd_buf_puts(b, it->summary_json);
  } else if (it->m && it->r) {
    cd_json_opts o = {.indent = 0, .with_series = 0};
    size_t n = 0;
    char *j = cd_result_json(it->m, it->r, &o, &n);
    if (j) {
      cd_buf_puts(b, ",\"result\":");
      cd_buf_put(b, j, n);
    } else {
      b->oom = 1;
    }
    free(j);
  }
}

/* Appends a number as the result writer does (shortest round trip). */
static void sb_num(cd_buf *b, double x) {
  if (!isfinite(x)) {
    cd_buf_puts(b, "null");
    return;
  }
  if (!cd_buf_room(b, CD_FMT_MAX)) return;
  b->n += (size_t)cd_fmt_double(b->p + b->n, x);
  b->p[b->n] = 0;
}

char *cd_study_deviation_json(const cd_spec *s, const double *per, int npoint, double all) {
  cd_buf b = {0};
  cd_buf_puts(&b, "{");
  for (int k = 0; k < s->npoint && k < npoint; k++) {
    sb_str(&b, s->point[k].name);
    cd_buf_puts(&b, ":");
    sb_num(&b, per[k]);
    cd_buf_puts(&b, ",");
  }
  cd_buf_puts(&b, "\"max\":");
  sb_num(&b, all);
  cd_buf_puts(&b, "}");
  return cd_buf_take(&b, NULL);
}

/* About the length of one item's text when its summary is written (to
 * size the comparison at once: no doubling slack and copies, which a large
 * study's text would pay in memory). */
static size_t item_size(const cd_study_item *it) {
  return 64 + (it->message ? strlen(it->message) : 0) +
         (it->summary_json ? strlen(it->summary_json) : 4096) +
         (it->deviation_json ? strlen(it->deviation_json) : 0);
}

/* Hands the bytes of b to out (when set) and empties b. */
static void flush(cd_buf *b, int (*out)(void *ctx, const char *p, size_t n), void *ctx,
                  int *failed) {
  if (!out || b->oom) return;
  *failed |= b->n && out(ctx, b->p, b->n) != 0;
  b->n = 0;
}

/* The comparison into b; with out set, b is handed to out (and emptied)
 * after every run's part, so that it never holds more than one. 0 ok, -1
 * out of memory or out failed. */
static int study_text(const cd_study *st, const cd_study_item *items, const cd_study_item *twins,
                      cd_buf *bp, int (*out)(void *ctx, const char *p, size_t n), void *ctx) {
  cd_buf b = *bp;
  int failed = 0;
  cd_buf_puts(&b, "{\"study\":");
  sb_str(&b, st->name);
  cd_buf_printf(&b, ",\"nvariant\":%d,\"variants\":[", st->nvariant);
  for (int i = 0; i < st->nvariant; i++) {
    const cd_variant *v = &st->v[i];
    cd_buf_puts(&b, i ? ",{\"label\":" : "{\"label\":");
    sb_str(&b, v->label);
    cd_buf_puts(&b, ",\"changes\":");
    cd_buf_put(&b, v->changes_json, strlen(v->changes_json));
    cd_buf_puts(&b, ",");
    sb_item(&b, &items[i]);
    const cd_study_item *tw = v->twin >= 0 && twins ? &twins[v->twin] : NULL;
    if (items[i].deviation_json) { /* computed as the runs ended */
      cd_buf_puts(&b, ",\"deviation_from_rigid\":");
      cd_buf_puts(&b, items[i].deviation_json);
    } else if (tw && tw->r && items[i].m && items[i].r && items[i].status == CD_OK &&
               tw->status == CD_OK) {
      const int np = items[i].r->npoint;
      double *per = calloc((size_t)(np > 0 ? np : 1), sizeof *per);
      const double all = per ? cd_result_deviation(items[i].r, tw->r, per) : -1;
      const cd_spec *s = cd_model_spec(items[i].m);
      char *text = per && all >= 0 ? cd_study_deviation_json(s, per, np, all) : NULL;
      if (text) {
        cd_buf_puts(&b, ",\"deviation_from_rigid\":");
        cd_buf_puts(&b, text);
      }
      free(text);
      free(per);
    }
    cd_buf_puts(&b, "}");
    flush(&b, out, ctx, &failed);
  }
  cd_buf_puts(&b, "],\"rigid_twins\":[");
  for (int t = 0; t < st->ntwin; t++) {
    cd_buf_puts(&b, t ? ",{" : "{");
    if (twins)
      sb_item(&b, &twins[t]);
    else
      cd_buf_puts(&b, "\"status\":\"not run\"");
    cd_buf_puts(&b, "}");
    flush(&b, out, ctx, &failed);
  }
  /* each variant's and twin's result carries its own "units" */
  cd_buf_puts(&b, "],\"units\":{\"variants.*.deviation_from_rigid.*\":\"m\"}");
  cd_buf_printf(&b, ",\"meta\":{\"engine\":\"cranedyn\",\"version\":\"%s\"}}", CD_VERSION);
  flush(&b, out, ctx, &failed);
  *bp = b;
  return b.oom || failed ? -1 : 0;
}

char *cd_study_json(const cd_study *st, const cd_study_item *items, const cd_study_item *twins,
                    size_t *len) {
  cd_buf b = {0};
  size_t want = 4096;
  for (int i = 0; i < st->nvariant; i++)
    want += 64 + strlen(st->v[i].label) * 2 + strlen(st->v[i].changes_json) + item_size(&items[i]);
  for (int t = 0; twins && t < st->ntwin; t++) want += item_size(&twins[t]);
  cd_buf_grow(&b, want);
  study_text(st, items, twins, &b, NULL, NULL);
  return cd_buf_take(&b, len);
}

int cd_study_write(const cd_study *st, const cd_study_item *items, const cd_study_item *twins,
                   int (*out)(void *ctx, const char *p, size_t n), void *ctx) {
  cd_buf b = {0};
  const int rc = study_text(st, items, twins, &b, out, ctx);
  cd_buf_free(&b);
  return rc;
}
