/* The report as PDF: A4 pages laid out with cairo. Two passes over the
 * blocks: the first (drawing nothing) counts the pages, the second draws
 * them with "Page i of N". Tables are drawn as rules and text (booktabs
 * style, header repeated on a new page), figures are the PNGs embedded. */
#include "render_int.h"
#include "report_int.h"

#include <cairo-pdf.h>
#include <cairo.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* A4 in points, margins */
static const double PW = 595.276, PH = 841.890;
static const double ML = 62, MR = 62, MT = 66, MB = 66;
#define TW (PW - ML - MR)
static const double BODY = 9.5, LEAD = 13.2;
static const double INK[3] = {0.10, 0.10, 0.12}, BLUE[3] = {0.09, 0.24, 0.45};
static const double GREY[3] = {0.42, 0.42, 0.45};

typedef struct {
  cairo_t *cr;
  int draw; /* second pass */
  int page, npages;
  double y; /* top of the free space */
  const rdoc *d;
  int *page_of;     /* (d->n) page of each block, written in every pass */
  const int *known; /* the first pass's page_of (second pass), or NULL */
} lay;

/* Sets font, size and weight. */
static void font(cairo_t *cr, double size, int bold) {
  cd_font(cr, bold);
  cairo_set_font_size(cr, size);
}

/* Advance width of n bytes of text in the current font. */
static double text_w(cairo_t *cr, const char *t, size_t n) {
  char buf[1024];
  if (n >= sizeof buf) n = sizeof buf - 1;
  memcpy(buf, t, n);
  buf[n] = 0;
  cairo_text_extents_t e;
  cairo_text_extents(cr, buf, &e);
  return e.x_advance;
}

/* Writes n bytes of text with its baseline at (x, y) in colour c. */
static void text_at(const lay *L, double x, double y, const char *t, size_t n, const double c[3]) {
  if (!L->draw) return;
  char buf[1024];
  if (n >= sizeof buf) n = sizeof buf - 1;
  memcpy(buf, t, n);
  buf[n] = 0;
  cairo_set_source_rgb(L->cr, c[0], c[1], c[2]);
  cairo_move_to(L->cr, x, y);
  cairo_show_text(L->cr, buf);
}

/* Lengths of the lines that text breaks into within width (greedy, at
 * spaces; words longer than a line are cut). Returns the count; starts[i]
 * and lens[i] (malloc'd, caller frees) give each line. */
static int wrap(cairo_t *cr, const char *t, double width, int **starts, int **lens) {
  int cap = 8, n = 0;
  *starts = malloc(cap * sizeof(int));
  *lens = malloc(cap * sizeof(int));
  if (!*starts || !*lens) return 0;
  const int len = (int)strlen(t);
  int s = 0;
  while (s < len) {
    while (s < len && t[s] == ' ') s++;
    if (s >= len) break;
    int end = s, good = -1;
    while (end < len) { /* extend word by word */
      int e = end;
      while (e < len && t[e] == ' ') e++;
      while (e < len && t[e] != ' ') e++;
      if (text_w(cr, t + s, (size_t)(e - s)) > width) break;
      good = end = e;
    }
    if (good < 0) { /* a word longer than the line: cut it */
      end = s + 1;
      while (end < len && text_w(cr, t + s, (size_t)(end + 1 - s)) <= width) end++;
      while (end < len && ((unsigned char)t[end] & 0xC0) == 0x80) end++; /* whole UTF-8 */
    }
    if (n == cap) {
      cap *= 2;
      int *a = realloc(*starts, cap * sizeof(int)),
          *b = a ? realloc(*lens, cap * sizeof(int)) : NULL;
      if (a) *starts = a;
      if (!a || !b) return n;
      *lens = b;
    }
    (*starts)[n] = s;
    (*lens)[n++] = end - s;
    s = end;
  }
  return n;
}

/* Running head and foot of the current page. */
static void page_marks(lay *L) {
  if (!L->draw) return;
  cairo_t *cr = L->cr;
  font(cr, 7.5, 0);
  if (L->page > 1) {
    const char *r = "cranedyn " CD_VERSION " report";
    /* the running head, cut with an ellipsis where it would meet the right text */
    const double room_w = TW - text_w(cr, r, strlen(r)) - 24;
    const char *h = L->d->header;
    size_t n = strlen(h);
    if (text_w(cr, h, n) > room_w) {
      while (n > 0 && text_w(cr, h, n) + text_w(cr, "...", 3) > room_w) n--;
      while (n > 0 && ((unsigned char)h[n] & 0xC0) == 0x80) n--; /* whole UTF-8 */
      char buf[160];
      snprintf(buf, sizeof buf, "%.*s...", (int)n, h);
      text_at(L, ML, 40, buf, strlen(buf), GREY);
    } else {
      text_at(L, ML, 40, h, n, GREY);
    }
    text_at(L, PW - MR - text_w(cr, r, strlen(r)), 40, r, strlen(r), GREY);
    cairo_set_source_rgb(cr, 0.75, 0.75, 0.78);
    cairo_set_line_width(cr, 0.5);
    cairo_move_to(cr, ML, 45.5);
    cairo_line_to(cr, PW - MR, 45.5);
    cairo_stroke(cr);
  }
  char p[64];
  snprintf(p, sizeof p, "Page %d of %d", L->page, L->npages);
  text_at(L, PW / 2 - text_w(cr, p, strlen(p)) / 2, PH - 36, p, strlen(p), GREY);
  text_at(L, ML, PH - 36, L->d->footer, strlen(L->d->footer), GREY);
  const char *b = cd_engine_build();
  text_at(L, PW - MR - text_w(cr, b, strlen(b)), PH - 36, b, strlen(b), GREY);
}

/* Ends the current page and starts the next. */
static void new_page(lay *L) {
  page_marks(L);
  if (L->draw) cairo_show_page(L->cr);
  L->page++;
  L->y = MT;
}

/* Room left on the page (pt). */
static double room(const lay *L) { return PH - MB - L->y; }

/* Wrapped text at x within width, line by line, breaking pages. */
static void lines(lay *L, const char *t, double x, double width, double size, int bold, double lead,
                  const double c[3]) {
  int *st, *ln;
  font(L->cr, size, bold);
  int n = wrap(L->cr, t, width, &st, &ln);
  for (int i = 0; i < n; i++) {
    if (room(L) < lead) new_page(L), font(L->cr, size, bold);
    text_at(L, x, L->y + lead * 0.75, t + st[i], (size_t)ln[i], c);
    L->y += lead;
  }
  free(st);
  free(ln);
}

/* Height of wrapped text (pt). */
static double lines_h(lay *L, const char *t, double width, double size, int bold, double lead) {
  int *st, *ln;
  font(L->cr, size, bold);
  int n = wrap(L->cr, t, width, &st, &ln);
  free(st);
  free(ln);
  return n * lead;
}

/* Title, subtitle and rule at the top of page 1. */
static void title(lay *L) {
  lines(L, L->d->title, ML, TW, 20, 1, 26, BLUE);
  L->y += 2;
  lines(L, L->d->subtitle, ML, TW, 11.5, 0, 15, INK);
  L->y += 6;
  if (L->draw) {
    cairo_set_source_rgb(L->cr, BLUE[0], BLUE[1], BLUE[2]);
    cairo_set_line_width(L->cr, 1.5);
    cairo_move_to(L->cr, ML, L->y);
    cairo_line_to(L->cr, PW - MR, L->y);
    cairo_stroke(L->cr);
  }
  L->y += 10;
}

/* Room the start of block b needs (a figure whole, a table's first rows,
 * a few lines of anything else): a heading stays with it. */
static double start_need(const rblock *b) {
  if (b->kind == RB_FIGURE && b->pw > 0) {
    const double h = b->width * TW * b->ph / b->pw, maxh = PH - MT - MB - 60;
    return (h < maxh ? h : maxh) + 40;
  }
  if (b->kind == RB_TABLE) { /* as table() keeps it: whole if short (rows at most 8.2 pt x 1.85) */
    const int nrow = b->ncol ? (b->ncell + b->ncol - 1) / b->ncol : 0;
    const double whole = 30 + 8.2 * 1.85 * nrow;
    return whole < 0.5 * (PH - MT - MB) ? whole : 30 + 8.2 * 1.85 * 4;
  }
  return 60;
}

/* Numbered heading, kept with the start of what follows (next, or NULL). */
static void heading(lay *L, const rblock *b, const rblock *next) {
  const double size = b->level == 1 ? 14 : 11, before = b->level == 1 ? 16 : 10;
  double need = before + size * 1.35 + 10 + (next ? start_need(next) : 60);
  if (next && next->kind == RB_HEADING && L->d->b + L->d->n > next + 1)
    need += start_need(next + 1);
  if (room(L) < need)
    new_page(L);
  else if (L->y > MT + 1)
    L->y += before;
  lines(L, b->text, ML, TW, size, 1, size * 1.35, BLUE);
  if (b->level == 1 && L->draw) {
    cairo_set_source_rgb(L->cr, 0.70, 0.76, 0.85);
    cairo_set_line_width(L->cr, 0.6);
    cairo_move_to(L->cr, ML, L->y + 1.5);
    cairo_line_to(L->cr, PW - MR, L->y + 1.5);
    cairo_stroke(L->cr);
  }
  L->y += b->level == 1 ? 8 : 4;
}

/* Paragraph; warnings in a tinted box. */
static void para(lay *L, const rblock *b) {
  if (!b->warn) {
    lines(L, b->text, ML, TW, BODY, 0, LEAD, INK);
    L->y += 5;
    return;
  }
  const double h = lines_h(L, b->text, TW - 16, BODY, 1, LEAD) + 10;
  if (room(L) < h) new_page(L);
  if (L->draw) {
    cairo_set_source_rgb(L->cr, 1.0, 0.93, 0.86);
    cairo_rectangle(L->cr, ML, L->y, TW, h);
    cairo_fill(L->cr);
    cairo_set_source_rgb(L->cr, 0.80, 0.35, 0.10);
    cairo_rectangle(L->cr, ML, L->y, 3, h);
    cairo_fill(L->cr);
  }
  L->y += 5;
  static const double RED[3] = {0.55, 0.15, 0.05};
  lines(L, b->text, ML + 10, TW - 16, BODY, 1, LEAD, RED);
  L->y += 11;
}

/* The title block: names in bold on the left, values wrapped beside. */
static void fields(lay *L, const rblock *b) {
  const double NAMEW = 96;
  for (int i = 0; i + 1 < b->ncell; i += 2) {
    const double h = lines_h(L, b->cell[i + 1], TW - NAMEW - 8, 9, 0, 12.5) + 6;
    if (room(L) < h) new_page(L);
    const double y0 = L->y;
    L->y += 3;
    font(L->cr, 9, 1);
    text_at(L, ML + 4, L->y + 12.5 * 0.75, b->cell[i], strlen(b->cell[i]), BLUE);
    lines(L, b->cell[i + 1], ML + NAMEW, TW - NAMEW - 8, 9, 0, 12.5, INK);
    L->y = y0 + h;
    if (L->draw) {
      cairo_set_source_rgb(L->cr, 0.82, 0.84, 0.88);
      cairo_set_line_width(L->cr, 0.5);
      cairo_move_to(L->cr, ML, L->y);
      cairo_line_to(L->cr, PW - MR, L->y);
      cairo_stroke(L->cr);
    }
  }
  L->y += 10;
}

/* A horizontal rule across a table. */
static void rule(lay *L, double x, double w, double lw) {
  if (!L->draw) return;
  cairo_set_source_rgb(L->cr, 0.15, 0.15, 0.2);
  cairo_set_line_width(L->cr, lw);
  cairo_move_to(L->cr, x, L->y);
  cairo_line_to(L->cr, x + w, L->y);
  cairo_stroke(L->cr);
}

/* The caption of a table (above it). */
static void table_caption(lay *L, const char *text, int cont) {
  char buf[1200];
  snprintf(buf, sizeof buf, "%s%s", text, cont ? " (continued)" : "");
  lines(L, buf, ML, TW, 8.5, 1, 11.5, INK);
  L->y += 3;
}

/* One table row (header bold) at the current y. */
static void table_row(lay *L, const rblock *b, int row, const double *cw, double x0, double fs,
                      double rh, int shade) {
  if (L->draw && shade) {
    cairo_set_source_rgb(L->cr, 0.95, 0.96, 0.97);
    double tw = 0;
    for (int c = 0; c < b->ncol; c++) tw += cw[c];
    cairo_rectangle(L->cr, x0, L->y, tw, rh);
    cairo_fill(L->cr);
  }
  font(L->cr, fs, row == 0);
  double x = x0;
  for (int c = 0; c < b->ncol; c++) {
    const int i = row * b->ncol + c;
    const char *t = i < b->ncell ? b->cell[i] : "";
    const double w = text_w(L->cr, t, strlen(t)), pad = 0.5 * fs;
    const double tx = b->align[c] == 'r' ? x + cw[c] - pad - w : x + pad;
    text_at(L, tx, L->y + rh * 0.68, t, strlen(t), INK);
    x += cw[c];
  }
  L->y += rh;
}

/* A table: columns as wide as their widest cell (the font shrinks to fit
 * the text width), centred; rows continue on the next page under the
 * repeated header. */
static void table(lay *L, const rblock *b) {
  if (b->ncol < 1) return;
  const int nrow = (b->ncell + b->ncol - 1) / b->ncol;
  double fs = 8.2, cw[RD_MAX_COLS], total = 0;
  for (int pass = 0; pass < 2; pass++) {
    total = 0;
    for (int c = 0; c < b->ncol; c++) {
      cw[c] = 0;
      for (int r = 0; r < nrow; r++) {
        const int i = r * b->ncol + c;
        if (i >= b->ncell) continue;
        font(L->cr, fs, r == 0);
        const double w = text_w(L->cr, b->cell[i], strlen(b->cell[i]));
        if (w > cw[c]) cw[c] = w;
      }
      cw[c] += fs * 1.6;
      total += cw[c];
    }
    if (total <= TW || pass == 1) break;
    fs *= TW / total;
    if (fs < 5) fs = 5;
  }
  if (total < 0.55 * TW) { /* small tables get some air */
    for (int c = 0; c < b->ncol; c++) cw[c] += (0.55 * TW - total) / b->ncol;
    total = 0.55 * TW;
  }
  const double x0 = total < TW ? ML + (TW - total) / 2 : ML, rh = fs * 1.85;
  const double caph = lines_h(L, b->text, TW, 8.5, 1, 11.5) + 3;
  /* short tables stay on one page; long ones start with at least 3 rows */
  const double whole = caph + rh * nrow + 4;
  if ((whole > room(L) && whole < 0.5 * (PH - MT - MB)) ||
      room(L) < caph + rh * (nrow < 4 ? nrow : 4) + 4)
    new_page(L);
  table_caption(L, b->text, 0);
  rule(L, x0, total, 1.0);
  table_row(L, b, 0, cw, x0, fs, rh, 0);
  rule(L, x0, total, 0.5);
  for (int r = 1; r < nrow; r++) {
    if (room(L) < rh + 2) {
      rule(L, x0, total, 1.0);
      new_page(L);
      table_caption(L, b->text, 1);
      rule(L, x0, total, 1.0);
      table_row(L, b, 0, cw, x0, fs, rh, 0);
      rule(L, x0, total, 0.5);
    }
    table_row(L, b, r, cw, x0, fs, rh, r % 2 == 0);
  }
  rule(L, x0, total, 1.0);
  L->y += 12;
}

/* Reads PNG bytes for cairo. */
typedef struct {
  const unsigned char *p;
  size_t n, at;
} png_src;

/* cairo read callback over PNG bytes. */
static cairo_status_t png_read(void *ctx, unsigned char *data, unsigned int len) {
  png_src *s = ctx;
  if (s->at + len > s->n) return CAIRO_STATUS_READ_ERROR;
  memcpy(data, s->p + s->at, len);
  s->at += len;
  return CAIRO_STATUS_SUCCESS;
}

/* A figure: the PNG scaled to its share of the text width (smaller if the
 * page is too short), framed, its caption under it. */
static int figure(lay *L, const rblock *b) {
  if (b->pw <= 0 || b->ph <= 0) return 0;
  double w = b->width * TW, h = w * b->ph / b->pw;
  const double caph = lines_h(L, b->text, w, 8.5, 0, 11.5) + 16;
  const double maxh = PH - MT - MB - caph - 10;
  if (h > maxh) w *= maxh / h, h = maxh;
  if (room(L) < h + caph + 8) new_page(L);
  const double x = ML + (TW - w) / 2;
  L->y += 4;
  if (L->draw) {
    png_src src = {b->png, b->len, 0};
    cairo_surface_t *img = cairo_image_surface_create_from_png_stream(png_read, &src);
    if (cairo_surface_status(img) != CAIRO_STATUS_SUCCESS) {
      cairo_surface_destroy(img);
      return -1;
    }
    cairo_save(L->cr);
    cairo_translate(L->cr, x, L->y);
    cairo_scale(L->cr, w / b->pw, h / b->ph);
    cairo_set_source_surface(L->cr, img, 0, 0);
    cairo_pattern_set_filter(cairo_get_source(L->cr), CAIRO_FILTER_GOOD);
    cairo_paint(L->cr);
    cairo_restore(L->cr);
    cairo_surface_destroy(img);
    cairo_set_source_rgb(L->cr, 0.75, 0.76, 0.80);
    cairo_set_line_width(L->cr, 0.5);
    cairo_rectangle(L->cr, x, L->y, w, h);
    cairo_stroke(L->cr);
  }
  L->y += h + 5;
  lines(L, b->text, x, w, 8.5, 0, 11.5, GREY);
  L->y += 12;
  return 0;
}

/* The contents: every heading with a dotted leader to its page (the page
 * numbers of the first pass; the layout does not depend on them). */
static void toc(lay *L) {
  if (room(L) < 120) new_page(L);
  lines(L, "Contents", ML, TW, 11, 1, 15, BLUE);
  L->y += 2;
  for (int i = 0; i < L->d->n; i++) {
    const rblock *b = &L->d->b[i];
    if (b->kind != RB_HEADING) continue;
    const double size = b->level == 1 ? 9.5 : 9, lead = b->level == 1 ? 14 : 12.5;
    const double x = ML + (b->level == 1 ? 0 : 16);
    if (room(L) < lead) new_page(L);
    char pg[16];
    snprintf(pg, sizeof pg, "%d", L->known ? L->known[i] : 0);
    font(L->cr, size, b->level == 1);
    const double base = L->y + lead * 0.75, tw = text_w(L->cr, b->text, strlen(b->text));
    const double pw = text_w(L->cr, pg, strlen(pg));
    text_at(L, x, base, b->text, strlen(b->text), INK);
    text_at(L, PW - MR - pw, base, pg, strlen(pg), INK);
    if (L->draw) { /* dotted leader */
      cairo_set_source_rgb(L->cr, 0.6, 0.6, 0.65);
      const double x0 = x + tw + 6;
      for (int j = 0; x0 + 4.0 * j < PW - MR - pw - 6; j++) {
        cairo_arc(L->cr, x0 + 4.0 * j, base - 1, 0.45, 0, 6.2832);
        cairo_fill(L->cr);
      }
    }
    L->y += lead;
  }
  L->y += 10;
}

/* One pass over the document. 0 ok. */
static int layout(lay *L) {
  L->page = 1;
  L->y = MT;
  title(L);
  for (int i = 0; i < L->d->n; i++) {
    const rblock *b = &L->d->b[i];
    switch (b->kind) {
    case RB_HEADING:
      heading(L, b, i + 1 < L->d->n ? &L->d->b[i + 1] : NULL);
      L->page_of[i] = L->page; /* where it ended up (after a page break) */
      break;
    case RB_TOC: toc(L); break;
    case RB_PARA: para(L, b); break;
    case RB_FIELDS: fields(L, b); break;
    case RB_TABLE: table(L, b); break;
    case RB_FIGURE:
      if (figure(L, b)) return -1;
      break;
    }
  }
  page_marks(L);
  return 0;
}

/* A growing byte buffer, cairo's write target. */
/* A PDF surface with fixed dates (the same input gives the same bytes);
 * b NULL: the bytes are discarded. */
static cairo_surface_t *pdf_surface(cd_buf *b, const rdoc *d) {
  cairo_surface_t *s = cairo_pdf_surface_create_for_stream(cd_cairo_write, b, PW, PH);
  cairo_pdf_surface_set_metadata(s, CAIRO_PDF_METADATA_CREATOR, "cranedyn " CD_VERSION);
  cairo_pdf_surface_set_metadata(s, CAIRO_PDF_METADATA_CREATE_DATE, "2000-01-01T00:00:00Z");
  cairo_pdf_surface_set_metadata(s, CAIRO_PDF_METADATA_MOD_DATE, "2000-01-01T00:00:00Z");
  cairo_pdf_surface_set_metadata(s, CAIRO_PDF_METADATA_TITLE, d->title);
  cairo_pdf_surface_set_metadata(s, CAIRO_PDF_METADATA_SUBJECT, d->subtitle);
  return s;
}

/* The document as A4 PDF pages. */
int rdoc_pdf(const rdoc *d, unsigned char **out, size_t *len) {
  *out = NULL;
  *len = 0;
  cd_buf b = {0};
  int npages = 0, rc = 0;
  int *pages = calloc((size_t)(d->n > 0 ? d->n : 1), sizeof(int));
  int *first = calloc((size_t)(d->n > 0 ? d->n : 1), sizeof(int));
  if (!pages || !first) rc = -1;
  for (int pass = 0; pass < 2 && rc == 0; pass++) {
    /* pass 0 counts the pages and finds the headings', pass 1 draws them */
    cairo_surface_t *s = pdf_surface(pass ? &b : NULL, d);
    lay L = {.d = d,
             .draw = pass,
             .npages = npages,
             .page_of = pass ? pages : first,
             .known = pass ? first : NULL};
    L.cr = cairo_create(s);
    rc = layout(&L);
    npages = L.page;
    cairo_destroy(L.cr);
    cairo_surface_finish(s);
    if (cairo_surface_status(s) != CAIRO_STATUS_SUCCESS) rc = -1;
    cairo_surface_destroy(s);
  }
  free(pages);
  free(first);
  if (rc || b.oom) {
    cd_buf_free(&b);
    return CD_RENDER_EFAIL;
  }
  *out = (unsigned char *)cd_buf_take(&b, len);
  return *out ? 0 : CD_RENDER_EFAIL;
}
