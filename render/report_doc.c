/* The report's document: a growing list of blocks with numbered headings,
 * tables and figures; the number formats every report uses; the public
 * cd_report_* calls (content builder + back end). */
#include "report_int.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Empty document. */
void rdoc_init(rdoc *d) { memset(d, 0, sizeof *d); }

/* Frees every block. */
void rdoc_free(rdoc *d) {
  for (int i = 0; i < d->n; i++) {
    rblock *b = &d->b[i];
    free(b->text);
    for (int c = 0; c < b->ncell; c++) free(b->cell[c]);
    free(b->cell);
    free(b->png);
  }
  free(d->b);
  memset(d, 0, sizeof *d);
}

/* vsnprintf into a fresh malloc'd string (NULL out of memory). */
static char *vfmt(const char *fmt, va_list ap) {
  va_list aq;
  va_copy(aq, ap);
  const int n = vsnprintf(NULL, 0, fmt, aq);
  va_end(aq);
  char *s = n >= 0 ? malloc((size_t)n + 1) : NULL;
  if (s) vsnprintf(s, (size_t)n + 1, fmt, ap);
  return s;
}

/* A new block of a kind at the end (NULL out of memory, d->oom set). */
static rblock *push(rdoc *d, rb_kind kind) {
  if (d->oom) return NULL;
  if (d->n == d->cap) {
    int cap = d->cap ? 2 * d->cap : 64;
    rblock *b = realloc(d->b, (size_t)cap * sizeof *b);
    if (!b) {
      d->oom = 1;
      return NULL;
    }
    d->b = b, d->cap = cap;
  }
  rblock *b = &d->b[d->n++];
  memset(b, 0, sizeof *b);
  b->kind = kind;
  return b;
}

/* Text of a block, prefixed: "2.1 " headings, "Table 3: " captions. */
static void set_text(rdoc *d, rblock *b, const char *prefix, const char *fmt, va_list ap) {
  char *t = vfmt(fmt, ap);
  size_t n = t ? strlen(prefix) + strlen(t) + 1 : 0;
  b->text = t ? malloc(n) : NULL;
  if (b->text)
    snprintf(b->text, n, "%s%s", prefix, t);
  else
    d->oom = 1;
  free(t);
}

/* A numbered heading ("2.1  Drives"). */
void rdoc_heading(rdoc *d, int level, const char *fmt, ...) {
  rblock *b = push(d, RB_HEADING);
  if (!b) return;
  char pre[32];
  if (level <= 1)
    snprintf(pre, sizeof pre, "%d  ", ++d->nsec), d->nsub = 0;
  else
    snprintf(pre, sizeof pre, "%d.%d  ", d->nsec, ++d->nsub);
  b->level = level <= 1 ? 1 : 2;
  va_list ap;
  va_start(ap, fmt);
  set_text(d, b, pre, fmt, ap);
  va_end(ap);
}

/* A paragraph, or a warning when warn. */
void rdoc_para(rdoc *d, int warn, const char *fmt, ...) {
  rblock *b = push(d, RB_PARA);
  if (!b) return;
  b->warn = warn;
  va_list ap;
  va_start(ap, fmt);
  set_text(d, b, "", fmt, ap);
  va_end(ap);
}

/* A table with a numbered caption; cells follow. */
void rdoc_table(rdoc *d, const char *align, const char *fmt, ...) {
  rblock *b = push(d, RB_TABLE);
  if (!b) return;
  b->ncol = (int)strlen(align);
  if (b->ncol > RD_MAX_COLS) b->ncol = RD_MAX_COLS;
  memcpy(b->align, align, (size_t)b->ncol);
  char pre[32];
  snprintf(pre, sizeof pre, "Table %d: ", ++d->ntab);
  va_list ap;
  va_start(ap, fmt);
  set_text(d, b, pre, fmt, ap);
  va_end(ap);
}

/* A list of name / value pairs; cells follow. */
void rdoc_fields(rdoc *d) {
  rblock *b = push(d, RB_FIELDS);
  if (!b) return;
  b->ncol = 2;
  memcpy(b->align, "ll", 2);
}

/* The place of the contents. */
void rdoc_toc(rdoc *d) { push(d, RB_TOC); }

/* One more cell of the last table or field list. */
void rdoc_cell(rdoc *d, const char *fmt, ...) {
  if (d->oom || d->n == 0) return;
  rblock *b = &d->b[d->n - 1];
  if (b->kind != RB_TABLE && b->kind != RB_FIELDS) return;
  if ((b->ncell & (b->ncell - 1)) == 0) { /* grow at powers of two */
    char **c = realloc(b->cell, (size_t)(b->ncell ? 2 * b->ncell : 1) * sizeof *c);
    if (!c) {
      d->oom = 1;
      return;
    }
    b->cell = c;
  }
  va_list ap;
  va_start(ap, fmt);
  char *t = vfmt(fmt, ap);
  va_end(ap);
  if (!t) {
    d->oom = 1;
    return;
  }
  b->cell[b->ncell++] = t;
}

/* A figure of PNG bytes with a numbered caption (non-PNG bytes are dropped). */
void rdoc_figure(rdoc *d, unsigned char *png, size_t len, double width, const char *fmt, ...) {
  rblock *b = push(d, RB_FIGURE);
  if (!b || len < 24 || memcmp(png, "\x89PNG", 4) != 0) {
    free(png);
    if (b) d->n--;
    return;
  }
  b->png = png;
  b->len = len;
  /* IHDR: width and height, big-endian, at bytes 16 and 20 */
  b->pw = (png[16] << 24) | (png[17] << 16) | (png[18] << 8) | png[19];
  b->ph = (png[20] << 24) | (png[21] << 16) | (png[22] << 8) | png[23];
  b->width = width;
  char pre[32];
  snprintf(pre, sizeof pre, "Figure %d: ", ++d->nfig);
  va_list ap;
  va_start(ap, fmt);
  set_text(d, b, pre, fmt, ap);
  va_end(ap);
}

/* ------------------------------------------------------------- numbers */

const char *const rdoc_conventions =
    "Conventions: SI units; forces are given in kN and torques in kN m with 3 decimals "
    "(to 1 N or 1 N m), times in s, lengths in m, angles in degrees and ratios with 3 "
    "decimals, deviations in mm with 2 decimals, stiffness and damping with 4 significant "
    "digits, frequencies in Hz with 4 decimals. The numbers are the doubles of the API's "
    "JSON result (its \"summary\", in N, N m, s, m and degrees), rounded; support forces "
    "are the SDE forces c d + b d' as the result gives them (negative in compression).";

/* N or N m as kN with 3 decimals. */
const char *rdoc_kn(char *buf, double v) {
  if (!isfinite(v)) return memcpy(buf, "-", sizeof "-");
  snprintf(buf, RD_NUM, "%.3f", v / 1000);
  if (!strcmp(buf, "-0.000")) memcpy(buf, "0.000", sizeof "0.000");
  return buf;
}

/* 3 decimals. */
const char *rdoc_f3(char *buf, double v) {
  if (!isfinite(v)) return memcpy(buf, "-", sizeof "-");
  snprintf(buf, RD_NUM, "%.3f", v);
  if (!strcmp(buf, "-0.000")) memcpy(buf, "0.000", sizeof "0.000");
  return buf;
}

/* 4 significant digits, exponent outside 0.01..1e5. */
const char *rdoc_g4(char *buf, double v) {
  if (!isfinite(v)) return memcpy(buf, "-", sizeof "-");
  if (v == 0) return memcpy(buf, "0", sizeof "0");
  if (fabs(v) >= 0.01 && fabs(v) < 1e5)
    snprintf(buf, RD_NUM, "%.4g", v);
  else
    snprintf(buf, RD_NUM, "%.3e", v);
  return buf;
}

/* ------------------------------------------------------------- public */

/* Builds the document of a run and writes it in one format. */
static int run_report(int html, cd_renderer *r, const cd_model *m, const cd_result *res,
                      const cd_report_modes *modes, const cd_report_opts *o, unsigned char **out,
                      size_t *len) {
  *out = NULL;
  *len = 0;
  if (!m || !res) return CD_RENDER_EFAIL;
  rdoc d;
  rdoc_init(&d);
  int rc = rdoc_build_run(&d, r, m, res, modes, o);
  if (rc == 0) rc = html ? rdoc_html(&d, out, len) : rdoc_pdf(&d, out, len);
  rdoc_free(&d);
  return rc;
}

/* Builds the document of a study and writes it in one format. */
static int study_report(int html, cd_renderer *r, const cd_study *st, const cd_study_item *items,
                        const cd_study_item *twins, const cd_report_opts *o, unsigned char **out,
                        size_t *len) {
  *out = NULL;
  *len = 0;
  if (!st || !items) return CD_RENDER_EFAIL;
  rdoc d;
  rdoc_init(&d);
  int rc = rdoc_build_study(&d, r, st, items, twins, o);
  if (rc == 0) rc = html ? rdoc_html(&d, out, len) : rdoc_pdf(&d, out, len);
  rdoc_free(&d);
  return rc;
}

/* PDF report of a run; see cdrender.h. */
int cd_report_pdf(cd_renderer *r, const cd_model *m, const cd_result *res,
                  const cd_report_modes *modes, const cd_report_opts *o, unsigned char **out,
                  size_t *len) {
  return run_report(0, r, m, res, modes, o, out, len);
}

/* HTML report of a run; see cdrender.h. */
int cd_report_html(cd_renderer *r, const cd_model *m, const cd_result *res,
                   const cd_report_modes *modes, const cd_report_opts *o, unsigned char **out,
                   size_t *len) {
  return run_report(1, r, m, res, modes, o, out, len);
}

/* PDF report of a study; see cdrender.h. */
int cd_report_study_pdf(cd_renderer *r, const cd_study *st, const cd_study_item *items,
                        const cd_study_item *twins, const cd_report_opts *o, unsigned char **out,
                        size_t *len) {
  return study_report(0, r, st, items, twins, o, out, len);
}

/* HTML report of a study; see cdrender.h. */
int cd_report_study_html(cd_renderer *r, const cd_study *st, const cd_study_item *items,
                         const cd_study_item *twins, const cd_report_opts *o, unsigned char **out,
                         size_t *len) {
  return study_report(1, r, st, items, twins, o, out, len);
}
