/* Result out: JSON (the contract's "Result" fields, energies, summary,
 * failure, meta) and CSV. The series are written straight into a growing
 * buffer, not through a cJSON tree: a result holds ~70,000 numbers. */
#include "cranedyn.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cdutil.h"
#include "model.h"
#include "numfmt.h"

#ifndef CD_BUILD
#define CD_BUILD "unknown"
#endif

static const double RAD2DEG = 180.0 / 3.14159265358979323846;
static const char *const BASE_COORD[6] = {"x", "y", "z", "psi", "theta", "phi"};
static const char *const AXIS[3] = {"x", "y", "z"};
static const char *const ENERGY[CD_NENERGY] = {"kinetic",    "gravity", "spring",
                                               "dissipated", "work",    "balance"};

/* Frees the time series only (n becomes 0); the summary stays. */
void cd_result_free_series(cd_result *r) {
  free(r->t);
  free(r->q);
  free(r->qd);
  free(r->points);
  free(r->P);
  free(r->sde);
  free(r->energy);
  r->t = r->q = r->qd = r->points = r->P = r->sde = r->energy = NULL;
  r->n = 0;
}

/* The next bytes of block base (from *at, which moves on). */
static void *piece(char *base, size_t *at, size_t bytes) {
  void *q = base + *at;
  *at += bytes;
  return q;
}

/* One block: the summary's peaks and ranges (doubles), then the drive links
 * (ints); the events apart (cd_result_trim_events gives back their unused
 * room when a run ends). */
int cd_result_init(cd_result *r, int ndrive, int nsde, int npoint, int max_events) {
  memset(r, 0, sizeof *r);
  r->failure.coord = -1;
  const size_t nd = (size_t)(ndrive > 0 ? ndrive : 0), ns = (size_t)(nsde > 0 ? nsde : 0);
  const size_t np = (size_t)(npoint > 0 ? npoint : 0),
               ne = (size_t)(max_events > 0 ? max_events : 0);
  const size_t bytes = 2 * nd * sizeof(cd_peak) + 2 * ns * sizeof(cd_range[3]) +
                       (np + 2 * ns) * sizeof(double) + nd * sizeof(int);
  char *p = r->block = calloc(1, bytes ? bytes : 1);
  r->event = ne ? calloc(ne, sizeof *r->event) : NULL;
  if (!p || (ne && !r->event)) {
    free(p);
    free(r->event);
    r->block = NULL, r->event = NULL;
    return -1;
  }
  cd_summary *s = &r->summary;
  size_t at = 0;
  s->drive = piece(p, &at, nd * sizeof(cd_peak));
  s->drive_step = piece(p, &at, nd * sizeof(cd_peak));
  s->sde = piece(p, &at, ns * sizeof(cd_range[3]));
  s->sde_step = piece(p, &at, ns * sizeof(cd_range[3]));
  s->point_excursion = piece(p, &at, np * sizeof(double));
  s->sde_min_ratio = piece(p, &at, ns * sizeof(double));
  s->t_sde_min_ratio = piece(p, &at, ns * sizeof(double));
  r->drive_link = piece(p, &at, nd * sizeof(int));
  r->max_events = (int)ne;
  for (size_t k = 0; k < ns; k++)
    for (int a = 0; a < 3; a++) {
      s->sde[k][a].min = s->sde_step[k][a].min = INFINITY;
      s->sde[k][a].max = s->sde_step[k][a].max = -INFINITY;
    }
  return 0;
}

/* Frees the series and the summary and leaves r empty (safe to call twice). */
void cd_result_trim_events(cd_result *r) {
  if (r->nevent == r->max_events) return;
  if (r->nevent == 0) {
    free(r->event);
    r->event = NULL;
  } else {
    cd_event *e = realloc(r->event, sizeof *e * (size_t)r->nevent);
    if (!e) return; /* keeps the larger room */
    r->event = e;
  }
  r->max_events = r->nevent;
}

void cd_result_free(cd_result *r) {
  cd_result_free_series(r);
  free(r->event);
  free(r->block);
  memset(r, 0, sizeof *r);
  r->failure.coord = -1;
}

/* ------------------------------------------------------------- buffer */

/* The text grows in one cd_buf (cdutil.h); the short names below are its
 * calls under the names this file's writers use. */
typedef cd_buf buf;
static inline int reserve(buf *b, size_t extra) { return cd_buf_room(b, extra); }
static inline void put(buf *b, const char *s, size_t n) { cd_buf_put(b, s, n); }
static inline void puts_(buf *b, const char *s) { cd_buf_puts(b, s); }
static inline void putc_(buf *b, char c) { cd_buf_putc(b, c); }

/* Appends a number, exact; non-finite as null (JSON) or nothing (CSV). */
static void putnum(buf *b, double x, const char *nonfinite) {
  if (!isfinite(x)) {
    puts_(b, nonfinite);
    return;
  }
  if (!reserve(b, CD_FMT_MAX)) return;
  b->n += (size_t)cd_fmt_double(b->p + b->n, x);
}

/* Appends a JSON string literal with escapes. */
static void putstr(buf *b, const char *s) {
  static const char hex[] = "0123456789abcdef";
  putc_(b, '"');
  for (const unsigned char *c = (const unsigned char *)s; *c; c++) {
    if (*c == '"' || *c == '\\') {
      putc_(b, '\\');
      putc_(b, (char)*c);
    } else if (*c < 0x20) {
      char e[6] = {'\\', 'u', '0', '0', hex[*c >> 4], hex[*c & 15]};
      put(b, e, 6);
    } else {
      putc_(b, (char)*c);
    }
  }
  putc_(b, '"');
}

/* ------------------------------------------------------- JSON writer */

typedef struct {
  buf b;
  int indent, depth;
  int first[16]; /* no member written yet at this depth */
} jw;

/* Newline and indentation when pretty-printing. */
static void newline(jw *w) {
  if (!w->indent) return;
  putc_(&w->b, '\n');
  for (int i = 0; i < w->depth * w->indent; i++) putc_(&w->b, ' ');
}

/* Opens an object or array. */
static void open_(jw *w, char c) {
  putc_(&w->b, c);
  w->depth++;
  w->first[w->depth] = 1;
}

/* Closes an object (members on their own lines when pretty). */
static void close_(jw *w, char c) {
  int empty = w->first[w->depth];
  w->depth--;
  if (!empty) newline(w);
  putc_(&w->b, c);
}

/* Starts the member named k of the open object. */
static void key(jw *w, const char *k) {
  if (!w->first[w->depth]) putc_(&w->b, ',');
  w->first[w->depth] = 0;
  newline(w);
  putstr(&w->b, k);
  putc_(&w->b, ':');
  if (w->indent) putc_(&w->b, ' ');
}

/* Starts the next element of the open array. */
static void elem(jw *w) {
  if (!w->first[w->depth]) putc_(&w->b, ',');
  w->first[w->depth] = 0;
  newline(w);
}

/* Member k: number. */
static void knum(jw *w, const char *k, double x) {
  key(w, k);
  putnum(&w->b, x, "null");
}

/* Member k: string. */
static void kstr(jw *w, const char *k, const char *s) {
  key(w, k);
  putstr(&w->b, s);
}

/* Member k: object; close with close_(w, '}'). */
static void kobj(jw *w, const char *k) {
  key(w, k);
  open_(w, '{');
}

/* Member k: n numbers v[0], v[stride], ... times scale: on one line, or
 * one number a line when pretty-printing. */
static void kseries(jw *w, const char *k, const double *v, int n, size_t stride, double scale) {
  key(w, k);
  /* typical number: up to ~24 characters and a comma (and the indentation) */
  reserve(&w->b, (size_t)n * (25 + (w->indent ? 1 + (size_t)(w->depth + 1) * w->indent : 0)) + 2);
  open_(w, '[');
  for (int i = 0; i < n; i++) {
    elem(w);
    putnum(&w->b, v[(size_t)i * stride] * scale, "null");
  }
  close_(w, ']');
}

/* ---------------------------------------------------------- naming */

/* Scale from internal units to output units of full-pose column c. */
static double coord_scale(const cd_spec *s, int c) {
  if (c < 6) return c >= 3 ? RAD2DEG : 1.0;
  return s->link[c - 5].joint == CD_JOINT_REVOLUTE ? RAD2DEG : 1.0;
}

/* Name of full-pose column c: base coordinate or chain link. */
static const char *coord_name(const cd_spec *s, int c) {
  return c < 6 ? BASE_COORD[c] : s->link[c - 5].name;
}

/* --------------------------------------------------------- sections */

/* "q" or "qd": one series per full-pose column, m and deg (or per s). */
static void write_pose(jw *w, const cd_spec *s, const cd_result *r, const char *name,
                       const double *v) {
  kobj(w, name);
  for (int c = 0; c < r->nfull; c++)
    kseries(w, coord_name(s, c), v ? v + c : NULL, v ? r->n : 0, (size_t)r->nfull,
            coord_scale(s, c));
  close_(w, '}');
}

/* The time series: t, points, q, qd, drives, sdes, energy. */
static void write_series(jw *w, const cd_spec *s, const cd_result *r) {
  int n = r->n;
  kseries(w, "t", r->t, r->t ? n : 0, 1, 1.0);
  kobj(w, "points");
  for (int k = 0; k < r->npoint; k++) {
    kobj(w, s->point[k].name);
    for (int a = 0; a < 3; a++)
      kseries(w, AXIS[a], r->points ? r->points + 3 * k + a : NULL, r->points ? n : 0,
              (size_t)r->npoint * 3, 1.0);
    close_(w, '}');
  }
  close_(w, '}');
  write_pose(w, s, r, "q", r->q);
  write_pose(w, s, r, "qd", r->qd);
  kobj(w, "drives");
  for (int k = 0; k < r->ndrive; k++)
    kseries(w, s->link[r->drive_link[k]].name, r->P ? r->P + k : NULL, r->P ? n : 0,
            (size_t)r->ndrive, 1.0);
  close_(w, '}');
  if (r->nsde > 0) {
    kobj(w, "sdes");
    for (int k = 0; k < r->nsde; k++) {
      kobj(w, s->sde[k].name);
      for (int a = 0; a < 3; a++)
        if (s->sde[k].e[a].present)
          kseries(w, AXIS[a], r->sde ? r->sde + 3 * k + a : NULL, r->sde ? n : 0,
                  (size_t)r->nsde * 3, 1.0);
      close_(w, '}');
    }
    close_(w, '}');
  }
  kobj(w, "energy");
  for (int e = 0; e < CD_NENERGY; e++)
    kseries(w, ENERGY[e], r->energy ? r->energy + e : NULL, r->energy ? n : 0, CD_NENERGY, 1.0);
  close_(w, '}');
}

/* Peak |value| and its time per drive. */
static void write_peaks(jw *w, const cd_spec *s, const cd_result *r, const char *name,
                        const cd_peak *p) {
  kobj(w, name);
  for (int k = 0; k < r->ndrive; k++) {
    kobj(w, s->link[r->drive_link[k]].name);
    knum(w, "peak", p[k].peak);
    knum(w, "t", p[k].t);
    close_(w, '}');
  }
  close_(w, '}');
}

/* Min and max with their times per SDE element present. */
static void write_ranges(jw *w, const cd_spec *s, const cd_result *r, const char *name,
                         const cd_range (*g3)[3]) {
  kobj(w, name);
  for (int k = 0; k < r->nsde; k++) {
    kobj(w, s->sde[k].name);
    for (int a = 0; a < 3; a++) {
      if (!s->sde[k].e[a].present) continue;
      const cd_range *g = &g3[k][a];
      kobj(w, AXIS[a]);
      knum(w, "min", g->min);
      knum(w, "t_min", g->t_min);
      knum(w, "max", g->max);
      knum(w, "t_max", g->t_max);
      close_(w, '}');
    }
    close_(w, '}');
  }
  close_(w, '}');
}

/* Every cd_summary field, by name; angles in degrees. */
static void write_summary(jw *w, const cd_spec *s, const cd_result *r) {
  const cd_summary *u = &r->summary;
  kobj(w, "summary");
  write_peaks(w, s, r, "drives", u->drive);
  write_peaks(w, s, r, "drives_all_steps", u->drive_step);
  if (r->nsde > 0) {
    write_ranges(w, s, r, "sdes", (const cd_range(*)[3])u->sde);
    write_ranges(w, s, r, "sdes_all_steps", (const cd_range(*)[3])u->sde_step);
    kobj(w, "tipping");
    kobj(w, "min_load_ratio");
    for (int k = 0; k < r->nsde; k++) {
      kobj(w, s->sde[k].name);
      knum(w, "ratio", u->sde_min_ratio[k]);
      knum(w, "t", u->t_sde_min_ratio[k]);
      close_(w, '}');
    }
    close_(w, '}');
    knum(w, "min_load_share", u->min_load_share);
    knum(w, "t_min_load_share", u->t_min_load_share);
    knum(w, "tipping_ratio", u->tipping_ratio);
    knum(w, "t_tipping_ratio", u->t_tipping_ratio);
    knum(w, "warn_below", CD_TIPPING_WARN);
    key(w, "flag");
    puts_(&w->b, u->tipping_flag ? "true" : "false");
    key(w, "events");
    open_(w, '[');
    for (int i = 0; i < r->nevent; i++) {
      elem(w);
      open_(w, '{');
      knum(w, "t", r->event[i].t);
      kstr(w, "sde", s->sde[r->event[i].sde].name);
      kstr(w, "axis", AXIS[r->event[i].axis]);
      kstr(w, "kind", r->event[i].liftoff ? "lift-off" : "touch-down");
      close_(w, '}');
    }
    close_(w, ']');
    knum(w, "events_not_listed", r->nevent_dropped);
    close_(w, '}');
  }
  knum(w, "max_tilt", u->max_tilt * RAD2DEG);
  knum(w, "t_max_tilt", u->t_max_tilt);
  kobj(w, "point_excursion");
  for (int k = 0; k < r->npoint; k++) knum(w, s->point[k].name, u->point_excursion[k]);
  close_(w, '}');
  knum(w, "iter_mean", u->iter_mean);
  knum(w, "iter_max", u->iter_max);
  knum(w, "steps", (double)u->steps);
  knum(w, "engine_ms", u->engine_ms);
  knum(w, "equilibrium_residual", u->equilibrium_residual);
  knum(w, "equilibrium_iterations", u->equilibrium_iterations);
  knum(w, "energy_balance_error", u->energy_balance_error);
  knum(w, "energy_scale", u->energy_scale);
  close_(w, '}');
}

/* What failed, when, where. */
static void write_failure(jw *w, const cd_model *m, const cd_result *r) {
  const cd_failure *f = &r->failure;
  kobj(w, "failure");
  kstr(w, "status", cd_status_name(f->status));
  knum(w, "t", f->t);
  key(w, "coordinate");
  if (f->coord >= 0 && f->coord < cd_model_ncoord(m))
    putstr(&w->b, cd_model_coord_name(m, f->coord));
  else
    puts_(&w->b, "null");
  kstr(w, "message", f->message);
  close_(w, '}');
}

/* The build string every result names (meta.build). */
const char *cd_engine_build(void) { return CD_BUILD; }

/* Engine, version, build, spec hash and integrator: enough to trace a
 * figure to its run. */
static void write_meta(jw *w, const cd_spec *s) {
  kobj(w, "meta");
  kstr(w, "engine", "cranedyn");
  kstr(w, "version", CD_VERSION);
  kstr(w, "build", CD_BUILD);
  kstr(w, "spec_hash", s->hash_hex);
  kobj(w, "integrator");
  kstr(w, "method", s->method == CD_METHOD_HHT ? "hht" : "newmark");
  knum(w, "beta", s->beta);
  knum(w, "gamma", s->gamma);
  knum(w, "alpha", s->alpha);
  knum(w, "tol", s->tol);
  knum(w, "max_iter", s->max_iter);
  knum(w, "dt", s->dt);
  close_(w, '}');
  knum(w, "output_dt", s->output_dt);
  close_(w, '}');
}

/* ---------------------------------------------------------- units */

/* Member "<a>.<b>.<c>" (the parts given) with unit u. */
static void kunit(jw *w, const char *a, const char *b, const char *c, const char *u) {
  char k[192];
  snprintf(k, sizeof k, "%s%s%s%s%s", a, b ? "." : "", b ? b : "", c ? "." : "", c ? c : "");
  kstr(w, k, u);
}

/* "units": the unit of every number of the result, by field path. A key
 * is a dot path whose "*" stands for any one key or array index; an exact
 * key comes before a pattern; "1" marks a pure number. Only the sections
 * written are listed (no series when with_series = 0). */
static void write_units(jw *w, const cd_spec *s, const cd_result *r, int series) {
  static const char *const base_rate[6] = {"m/s", "m/s", "m/s", "deg/s", "deg/s", "deg/s"};
  kobj(w, "units");
  if (series) {
    kstr(w, "t", "s");
    kstr(w, "points.*.*", "m");
    for (int c = 0; c < r->nfull; c++) {
      int deg = coord_scale(s, c) != 1.0;
      kunit(w, "q", coord_name(s, c), NULL, deg ? "deg" : "m");
      kunit(w, "qd", coord_name(s, c), NULL, c < 6 ? base_rate[c] : deg ? "deg/s" : "m/s");
    }
    for (int k = 0; k < r->ndrive; k++)
      kunit(w, "drives", s->link[r->drive_link[k]].name, NULL,
            s->link[r->drive_link[k]].joint == CD_JOINT_REVOLUTE ? "N m" : "N");
    if (r->nsde > 0) kstr(w, "sdes.*.*", "N");
    kstr(w, "energy.*", "J");
  }
  static const char *const peaks[2] = {"summary.drives", "summary.drives_all_steps"};
  for (int p = 0; p < 2; p++) {
    for (int k = 0; k < r->ndrive; k++)
      kunit(w, peaks[p], s->link[r->drive_link[k]].name, "peak",
            s->link[r->drive_link[k]].joint == CD_JOINT_REVOLUTE ? "N m" : "N");
    kunit(w, peaks[p], "*", "t", "s");
  }
  if (r->nsde > 0) {
    static const char *const ranges[2] = {"summary.sdes.*.*", "summary.sdes_all_steps.*.*"};
    static const char *const range_key[4] = {"min", "max", "t_min", "t_max"};
    for (int p = 0; p < 2; p++)
      for (int i = 0; i < 4; i++) kunit(w, ranges[p], range_key[i], NULL, i < 2 ? "N" : "s");
    kstr(w, "summary.tipping.min_load_ratio.*.ratio", "1");
    kstr(w, "summary.tipping.min_load_ratio.*.t", "s");
    kstr(w, "summary.tipping.min_load_share", "1");
    kstr(w, "summary.tipping.t_min_load_share", "s");
    kstr(w, "summary.tipping.tipping_ratio", "1");
    kstr(w, "summary.tipping.t_tipping_ratio", "s");
    kstr(w, "summary.tipping.warn_below", "1");
    kstr(w, "summary.tipping.events.*.t", "s");
    kstr(w, "summary.tipping.events_not_listed", "1");
  }
  kstr(w, "summary.max_tilt", "deg");
  kstr(w, "summary.t_max_tilt", "s");
  kstr(w, "summary.point_excursion.*", "m");
  kstr(w, "summary.iter_mean", "1");
  kstr(w, "summary.iter_max", "1");
  kstr(w, "summary.steps", "1");
  kstr(w, "summary.engine_ms", "ms");
  /* the largest generalised force left: N on a length, N m on an angle */
  kstr(w, "summary.equilibrium_residual", "N or N m");
  kstr(w, "summary.equilibrium_iterations", "1");
  kstr(w, "summary.energy_balance_error", "J");
  kstr(w, "summary.energy_scale", "J");
  if (r->failure.status != CD_OK) kstr(w, "failure.t", "s");
  kstr(w, "meta.integrator.beta", "1");
  kstr(w, "meta.integrator.gamma", "1");
  kstr(w, "meta.integrator.alpha", "1");
  /* on the correction of the accelerations: m/s² or rad/s² per coordinate */
  kstr(w, "meta.integrator.tol", "m/s² or rad/s²");
  kstr(w, "meta.integrator.max_iter", "1");
  kstr(w, "meta.integrator.dt", "s");
  kstr(w, "meta.output_dt", "s");
  close_(w, '}');
}

/* Result as JSON text (malloc'd, NUL-terminated), or NULL out of memory. */
char *cd_result_json(const cd_model *m, const cd_result *r, const cd_json_opts *o, size_t *len) {
  const cd_spec *s = cd_model_spec(m);
  jw w;
  memset(&w, 0, sizeof w);
  w.indent = o && o->indent > 0 ? (o->indent > 8 ? 8 : o->indent) : 0;
  int series = !o || o->with_series;
  if (series) {
    size_t count = 1 + 3 * (size_t)r->npoint + 2 * (size_t)r->nfull + (size_t)r->ndrive +
                   3 * (size_t)r->nsde + CD_NENERGY;
    reserve(&w.b, count * (size_t)(r->n > 0 ? r->n : 0) * 22 + 8192);
  }
  open_(&w, '{');
  if (series) write_series(&w, s, r);
  write_summary(&w, s, r);
  if (r->failure.status != CD_OK) write_failure(&w, m, r);
  write_meta(&w, s);
  write_units(&w, s, r, series);
  close_(&w, '}');
  if (w.indent) putc_(&w.b, '\n');
  return cd_buf_take(&w.b, len);
}

/* ---------------------------------------------------------------- CSV */

/* Header: t, pose, points, drive forces, SDE forces, energies, with units. */
/* A header cell made of a name and its suffix, after a comma. A cell that
 * begins with = + - @ tab or CR is one a spreadsheet runs as a formula:
 * it is written quoted behind an apostrophe ("'=HYPERLINK(...)_x_m"), which
 * spreadsheets show as text. Names hold no quote, comma or control byte
 * (rd_name), so nothing else needs quoting; value cells are numbers. */
static void name_cell(buf *b, const char *name, const char *suffix) {
  const int formula = name[0] && strchr("=+-@\t\r", name[0]) != NULL;
  putc_(b, ',');
  if (formula) puts_(b, "\"'");
  puts_(b, name);
  puts_(b, suffix);
  if (formula) putc_(b, '"');
}

static void csv_header(buf *b, const cd_spec *s, const cd_result *r) {
  puts_(b, "t_s");
  for (int c = 0; c < r->nfull; c++)
    name_cell(b, coord_name(s, c), coord_scale(s, c) == 1.0 ? "_m" : "_deg");
  static const char *const axis_m[3] = {"_x_m", "_y_m", "_z_m"};
  static const char *const axis_n[3] = {"_x_N", "_y_N", "_z_N"};
  for (int k = 0; k < r->npoint; k++)
    for (int a = 0; a < 3; a++) name_cell(b, s->point[k].name, axis_m[a]);
  for (int k = 0; k < r->ndrive; k++) {
    const cd_link_spec *L = &s->link[r->drive_link[k]];
    puts_(b, ",P_");
    puts_(b, L->name);
    puts_(b, L->joint == CD_JOINT_REVOLUTE ? "_Nm" : "_N");
  }
  for (int k = 0; k < r->nsde; k++)
    for (int a = 0; a < 3; a++)
      if (s->sde[k].e[a].present) name_cell(b, s->sde[k].name, axis_n[a]);
  for (int e = 0; e < CD_NENERGY; e++) {
    puts_(b, ",E_");
    puts_(b, ENERGY[e]);
    puts_(b, "_J");
  }
  putc_(b, '\n');
}

/* One value cell preceded by a comma (empty when not finite). */
static void cell(buf *b, double x) {
  putc_(b, ',');
  putnum(b, x, "");
}

/* Time series as CSV (malloc'd, NUL-terminated), or NULL out of memory. */
char *cd_result_csv(const cd_model *m, const cd_result *r, size_t *len) {
  const cd_spec *s = cd_model_spec(m);
  buf b = {0};
  size_t cols = 1 + (size_t)r->nfull + 3 * (size_t)r->npoint + (size_t)r->ndrive +
                3 * (size_t)r->nsde + CD_NENERGY;
  reserve(&b, cols * (size_t)(r->n > 0 ? r->n : 0) * 22 + 4096);
  csv_header(&b, s, r);
  for (int j = 0; j < r->n; j++) {
    putnum(&b, r->t[j], "");
    for (int c = 0; c < r->nfull; c++) cell(&b, r->q[(size_t)j * r->nfull + c] * coord_scale(s, c));
    for (int k = 0; k < 3 * r->npoint; k++) cell(&b, r->points[(size_t)j * r->npoint * 3 + k]);
    for (int k = 0; k < r->ndrive; k++) cell(&b, r->P[(size_t)j * r->ndrive + k]);
    for (int k = 0; k < r->nsde; k++)
      for (int a = 0; a < 3; a++)
        if (s->sde[k].e[a].present) cell(&b, r->sde[((size_t)j * r->nsde + k) * 3 + a]);
    for (int e = 0; e < CD_NENERGY; e++) cell(&b, r->energy[(size_t)j * CD_NENERGY + e]);
    putc_(&b, '\n');
  }
  return cd_buf_take(&b, len);
}

/* ------------------------------------------------ CSV from the JSON */

/* The CSV of a stored result is made from its JSON, whose series hold the
 * same numbers in the same writer's text ("null" where the CSV's cell is
 * empty): the series' arrays are found by a reader that converts no
 * number, and their elements are copied a row at a time. */
typedef struct {
  const char *p, *end;
} rd;

static inline int rd_space(char c) { return c == ' ' || c == '\n' || c == '\t' || c == '\r'; }

/* Does c end a scalar? (a table: the CSV is made a byte at a time) */
static const unsigned char RD_STOP[256] = {
    [','] = 1, [']'] = 1,  ['}'] = 1,  ['['] = 1,  ['{'] = 1, ['"'] = 1,
    [' '] = 1, ['\n'] = 1, ['\t'] = 1, ['\r'] = 1, [0] = 1};
static inline int rd_stop(char c) { return RD_STOP[(unsigned char)c]; }

static void rd_ws(rd *r) {
  while (r->p < r->end && rd_space(*r->p)) r->p++;
}

/* Consumes c (after white space) if it is next. */
static int rd_is(rd *r, char c) {
  rd_ws(r);
  if (r->p >= r->end || *r->p != c) return 0;
  r->p++;
  return 1;
}

/* A string at r->p: its text between the quotes (escapes as written). */
static int rd_string(rd *r, const char **s, size_t *n) {
  if (!rd_is(r, '"')) return 0;
  const char *b = r->p;
  while (r->p < r->end && *r->p != '"') r->p += *r->p == '\\' ? 2 : 1;
  if (r->p >= r->end) return 0;
  *s = b, *n = (size_t)(r->p - b);
  r->p++;
  return 1;
}

/* Skips one value of any kind. */
static int rd_skip(rd *r) {
  rd_ws(r);
  int depth = 0;
  do {
    if (r->p >= r->end) return 0;
    const char c = *r->p;
    if (c == '"') {
      const char *s;
      size_t n;
      if (!rd_string(r, &s, &n)) return 0;
    } else if (c == '{' || c == '[') {
      depth++, r->p++;
    } else if (c == '}' || c == ']') {
      if (depth == 0) return 0;
      depth--, r->p++;
    } else if (depth == 0) { /* a scalar: up to the next delimiter */
      while (r->p < r->end && !rd_stop(*r->p)) r->p++;
    } else {
      r->p++;
    }
  } while (depth > 0);
  return 1;
}

typedef struct {
  const char *p; /* next element of the array */
  int n;         /* its elements */
} rd_col;

/* The arrays of the value at r->p, in the order written, into col[*k..max):
 * an array (of numbers or null) is one, an object's members are read in
 * turn. */
static int rd_arrays(rd *r, rd_col *col, int max, int *k) {
  if (rd_is(r, '[')) {
    if (*k >= max) return 0;
    rd_col *c = &col[(*k)++];
    rd_ws(r);
    c->p = r->p;
    c->n = 0;
    if (rd_is(r, ']')) return 1;
    do {
      rd_ws(r);
      const char *b = r->p;
      while (r->p < r->end && !rd_stop(*r->p)) r->p++;
      if (r->p == b) return 0;
      c->n++;
    } while (rd_is(r, ','));
    return rd_is(r, ']');
  }
  if (!rd_is(r, '{')) return 0;
  if (rd_is(r, '}')) return 1;
  do {
    const char *name;
    size_t nl;
    if (!rd_string(r, &name, &nl) || !rd_is(r, ':') || !rd_arrays(r, col, max, k)) return 0;
  } while (rd_is(r, ','));
  return rd_is(r, '}');
}

/* Is the top-level member name[0..n) one of the series (cd_result_json's
 * "t", "points", "q", "qd", "drives", "sdes", "energy")? */
static int series_member(const char *name, size_t n) {
  static const char *const series[] = {"t", "points", "q", "qd", "drives", "sdes", "energy"};
  for (size_t i = 0; i < sizeof series / sizeof *series; i++)
    if (strlen(series[i]) == n && !memcmp(series[i], name, n)) return 1;
  return 0;
}

/* Appends column c's next element as a cell ("null": empty) and moves on. */
static void copy_cell(buf *b, rd_col *c) {
  const char *p = c->p;
  while (rd_space(*p)) p++;
  const char *e = p;
  while (!rd_stop(*e)) e++;
  const size_t n = (size_t)(e - p);
  if (!(n == 4 && !memcmp(p, "null", 4)) && reserve(b, n)) {
    memcpy(b->p + b->n, p, n);
    b->n += n;
  }
  while (rd_space(*e)) e++;
  c->p = e + 1; /* past the comma (or the closing bracket, at the end) */
}

/* cd_result_csv_of_json with shape, m's result without series (its drive
 * links sized, as cd_result_init makes them). */
static char *csv_of_json(const cd_model *m, cd_result shape, const char *json, size_t json_len,
                         size_t *len) {
  const cd_spec *s = cd_model_spec(m);
  const int np = 3 * shape.npoint, nf = shape.nfull;
  int nsde = 0;
  for (int k = 0; k < shape.nsde; k++)
    for (int a = 0; a < 3; a++) nsde += s->sde[k].e[a].present;
  /* as written: t, points, q, qd, drives, sdes, energy */
  const int want = 1 + np + 2 * nf + shape.ndrive + nsde + CD_NENERGY;
  rd_col *col = calloc((size_t)want + 1, sizeof *col);
  if (!col) return NULL;
  rd r = {json, json + json_len};
  int k = 0, found = rd_is(&r, '{') && !rd_is(&r, '}');
  if (found) do {
      const char *name;
      size_t nl;
      found = rd_string(&r, &name, &nl) && rd_is(&r, ':') &&
              (series_member(name, nl) ? rd_arrays(&r, col, want + 1, &k) : rd_skip(&r));
    } while (found && rd_is(&r, ','));
  found = found && rd_is(&r, '}');
  for (int c = 0; found && c < k; c++) found = col[c].n == col[0].n;
  if (!found || k != want) {
    free(col);
    return NULL;
  }
  shape.n = col[0].n;
  /* the CSV's order: t, q, points, drives, SDEs, energies (qd not in it) */
  rd_col **row = malloc((size_t)(want - nf) * sizeof(rd_col *));
  if (!row) {
    free(col);
    return NULL;
  }
  int w = 0;
  row[w++] = &col[0];
  for (int c = 0; c < nf; c++) row[w++] = &col[1 + np + c];
  for (int c = 0; c < np; c++) row[w++] = &col[1 + c];
  for (int c = 1 + np + 2 * nf; c < want; c++) row[w++] = &col[c];
  buf b = {0};
  reserve(&b, json_len / 2 + 4096);
  csv_header(&b, s, &shape);
  for (int j = 0; j < shape.n; j++) {
    copy_cell(&b, row[0]);
    for (int c = 1; c < w; c++) {
      putc_(&b, ',');
      copy_cell(&b, row[c]);
    }
    putc_(&b, '\n');
  }
  free(row);
  free(col);
  return cd_buf_take(&b, len);
}

/* The CSV of m's run from its result JSON (NUL-terminated, malloc'd), or
 * NULL: not a result of m's shape, or out of memory. */
char *cd_result_csv_of_json(const cd_model *m, const char *json, size_t json_len, size_t *len) {
  cd_result shape;
  if (cd_result_init(&shape, m->ndrive, 0, 0, 0) != 0) return NULL;
  cd_result_shape(m, &shape);
  char *csv = csv_of_json(m, shape, json, json_len, len);
  cd_result_free(&shape);
  return csv;
}
