/* Charts with cairo: a figure of panels, each with round ticks, grid,
 * labelled axes with units, a legend, optional zero line; PNG, SVG, PDF. */
#include "render_int.h"

#include <cairo-pdf.h>
#include <cairo-svg.h>
#include <cairo.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Dash pattern of a line style (0 solid .. 3 dash-dot), scaled by sc. */
static void set_dash(cairo_t *cr, int style, double sc) {
  double d[4];
  switch (style % 4) {
  case 1:
    d[0] = 9 * sc, d[1] = 5 * sc;
    cairo_set_dash(cr, d, 2, 0);
    break;
  case 2:
    d[0] = 2 * sc, d[1] = 4 * sc;
    cairo_set_dash(cr, d, 2, 0);
    break;
  case 3:
    d[0] = 10 * sc, d[1] = 4 * sc, d[2] = 2 * sc, d[3] = 4 * sc;
    cairo_set_dash(cr, d, 4, 0);
    break;
  default: cairo_set_dash(cr, NULL, 0, 0); break;
  }
}

/* Text at (x, y): ax/ay in 0..1 say which point of its box sits there. */
static void text_at(cairo_t *cr, const char *s, double x, double y, double ax, double ay) {
  cairo_text_extents_t e;
  cairo_text_extents(cr, s, &e);
  cairo_move_to(cr, x - e.x_bearing - ax * e.width, y - e.y_bearing - ay * e.height);
  cairo_show_text(cr, s);
}

/* Width of text in the current font. */
static double text_w(cairo_t *cr, const char *s) {
  cairo_text_extents_t e;
  cairo_text_extents(cr, s, &e);
  return e.x_advance;
}

/* Range of the panel's data: x over all series, y (scaled) over all. */
static void panel_range(const cd_figure *f, const cd_panel *p, double *x0, double *x1, double *y0,
                        double *y1) {
  *x0 = *y0 = INFINITY;
  *x1 = *y1 = -INFINITY;
  for (int k = p->first; k < p->first + p->count; k++) {
    const cd_series *s = &f->s[k];
    for (int i = 0; i < s->n; i++) {
      double x = s->x[(size_t)i * s->xstride], y = s->y[(size_t)i * s->ystride] * s->scale;
      if (!isfinite(x) || !isfinite(y)) continue;
      if (x < *x0) *x0 = x;
      if (x > *x1) *x1 = x;
      if (y < *y0) *y0 = y;
      if (y > *y1) *y1 = y;
    }
  }
  if (*x0 > *x1 && p->xmax > p->xmin) *x0 = p->xmin, *x1 = p->xmax; /* empty panel */
  if (p->zero_line) {
    if (*y0 > 0) *y0 = 0;
    if (*y1 < 0) *y1 = 0;
  }
}

/* Ticks of a panel in a cell of cw x ch, and the width of its widest y
 * tick label. */
static double panel_ticks(cairo_t *cr, const cd_figure *f, const cd_panel *p, double cw, double ch,
                          double sc, cd_ticks *xt, cd_ticks *yt) {
  double x0, x1, y0, y1;
  panel_range(f, p, &x0, &x1, &y0, &y1);
  /* x (time) ends where the data ends; y gets 3% headroom so that neither
   * a curve nor the zero line runs along the frame */
  cd_ticks_tight(x0, x1, (int)fmax(3, fmin(12, cw / (80 * sc))), xt);
  double pad = 0.03 * (y1 - y0);
  if (p->zero_line && pad == 0) pad = 0.03 * fmax(fabs(y0), fabs(y1));
  cd_ticks_make(y0 - pad, y1 + pad, (int)fmax(5, fmin(9, ch / (45 * sc))), yt);
  cairo_set_font_size(cr, 12.5 * sc);
  char buf[64];
  double lw = 0;
  for (int i = 0; i < yt->n; i++) {
    cd_ticks_label(yt, yt->first + i * yt->step, buf, sizeof buf);
    lw = fmax(lw, text_w(cr, buf));
  }
  return lw;
}

/* One panel in the cell (cx, cy, cw, ch); lw is the room for y tick
 * labels (the widest of its column, so that stacked plots align). */
static void draw_panel(cairo_t *cr, const cd_figure *f, const cd_panel *p, double cx, double cy,
                       double cw, double ch, double sc, double lw, cd_panel_map *map) {
  cd_ticks xt, yt;
  panel_ticks(cr, f, p, cw, ch, sc, &xt, &yt);
  char buf[64];
  double left = cx + lw + 34 * sc, right = cx + cw - 16 * sc;
  double top = cy + 28 * sc, bottom = cy + ch - 44 * sc;
  double w = right - left, h = bottom - top;
  if (map) {
    map->x0 = left, map->y0 = top, map->w = w, map->h = h;
    map->xt = xt, map->yt = yt;
  }
#define PX(x) (left + ((x)-xt.lo) / (xt.hi - xt.lo) * w)
#define PY(y) (bottom - ((y)-yt.lo) / (yt.hi - yt.lo) * h)
  /* grid */
  cairo_set_line_width(cr, 1);
  cairo_set_source_rgb(cr, 0.88, 0.88, 0.88);
  for (int i = 0; i < xt.n; i++) {
    double x = floor(PX(xt.first + i * xt.step)) + 0.5;
    cairo_move_to(cr, x, top);
    cairo_line_to(cr, x, bottom);
  }
  for (int i = 0; i < yt.n; i++) {
    double y = floor(PY(yt.first + i * yt.step)) + 0.5;
    cairo_move_to(cr, left, y);
    cairo_line_to(cr, right, y);
  }
  cairo_stroke(cr);
  if (p->zero_line && yt.lo < 0 && yt.hi > 0) {
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    cairo_set_line_width(cr, 1.2 * sc);
    double y = PY(0.0);
    cairo_move_to(cr, left, y);
    cairo_line_to(cr, right, y);
    cairo_stroke(cr);
  }
  /* tick labels */
  cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
  for (int i = 0; i < xt.n; i++) {
    double v = xt.first + i * xt.step;
    cd_ticks_label(&xt, v, buf, sizeof buf);
    text_at(cr, buf, PX(v), bottom + 6 * sc, 0.5, 0);
  }
  for (int i = 0; i < yt.n; i++) {
    double v = yt.first + i * yt.step;
    cd_ticks_label(&yt, v, buf, sizeof buf);
    text_at(cr, buf, left - 6 * sc, PY(v), 1, 0.5);
  }
  /* axis labels and title */
  cairo_set_font_size(cr, 13 * sc);
  text_at(cr, p->xlabel, left + w / 2, bottom + 24 * sc, 0.5, 0);
  cairo_save(cr);
  cairo_translate(cr, cx + 4 * sc, top + h / 2);
  cairo_rotate(cr, -M_PI / 2);
  text_at(cr, p->ylabel, 0, 0, 0.5, 0);
  cairo_restore(cr);
  cd_font(cr, 1);
  cairo_set_font_size(cr, 13.5 * sc);
  text_at(cr, p->title, left, top - 8 * sc, 0, 1);
  cd_font(cr, 0);
  /* series, clipped to the plot area */
  cairo_save(cr);
  cairo_rectangle(cr, left, top, w, h);
  cairo_clip(cr);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_set_line_width(cr, 1.7 * sc);
  for (int k = p->first; k < p->first + p->count; k++) {
    const cd_series *s = &f->s[k];
    int pen = 0;
    for (int i = 0; i < s->n; i++) {
      double x = s->x[(size_t)i * s->xstride], y = s->y[(size_t)i * s->ystride] * s->scale;
      if (!isfinite(x) || !isfinite(y)) {
        pen = 0;
        continue;
      }
      if (pen)
        cairo_line_to(cr, PX(x), PY(y));
      else
        cairo_move_to(cr, PX(x), PY(y));
      pen = 1;
    }
    cairo_set_source_rgb(cr, s->color[0], s->color[1], s->color[2]);
    set_dash(cr, s->dash, sc);
    cairo_stroke(cr);
  }
  set_dash(cr, 0, sc);
  cairo_restore(cr);
  if (p->message[0]) { /* an empty panel says why */
    cairo_set_font_size(cr, 15 * sc);
    cairo_set_source_rgb(cr, 0.4, 0.4, 0.4);
    text_at(cr, p->message, left + w / 2, top + h / 2 - 12 * sc, 0.5, 0.5);
  }
  /* frame */
  cairo_set_source_rgb(cr, 0.25, 0.25, 0.25);
  cairo_set_line_width(cr, 1);
  cairo_rectangle(cr, floor(left) + 0.5, floor(top) + 0.5, floor(right) - floor(left),
                  floor(bottom) - floor(top));
  cairo_stroke(cr);
  /* legend: top right inside the plot, entries with a non-empty label */
  int nleg = 0;
  double legw = 0;
  cairo_set_font_size(cr, 12 * sc);
  for (int k = p->first; k < p->first + p->count; k++)
    if (f->s[k].label[0]) nleg++, legw = fmax(legw, text_w(cr, f->s[k].label));
  if (nleg >= 1) {
    double row = 17 * sc, bw = legw + 44 * sc, bh = nleg * row + 8 * sc;
    /* the corner where the legend hides the fewest data points */
    double bx = right - bw - 8 * sc, by = top + 8 * sc;
    long best = -1;
    for (int corner = 0; corner < 4; corner++) {
      double cx0 = corner & 1 ? left + 8 * sc : right - bw - 8 * sc;
      double cy0 = corner & 2 ? bottom - bh - 8 * sc : top + 8 * sc;
      long hits = 0;
      for (int k = p->first; k < p->first + p->count; k++) {
        const cd_series *sr = &f->s[k];
        for (int i = 0; i < sr->n; i++) {
          double X = PX(sr->x[(size_t)i * sr->xstride]),
                 Y = PY(sr->y[(size_t)i * sr->ystride] * sr->scale);
          hits += X >= cx0 && X <= cx0 + bw && Y >= cy0 && Y <= cy0 + bh;
        }
      }
      if (best < 0 || hits < best) best = hits, bx = cx0, by = cy0;
    }
    cairo_rectangle(cr, bx, by, bw, bh);
    cairo_set_source_rgba(cr, 1, 1, 1, 0.88);
    cairo_fill_preserve(cr);
    cairo_set_source_rgb(cr, 0.7, 0.7, 0.7);
    cairo_set_line_width(cr, 1);
    cairo_stroke(cr);
    int r = 0;
    for (int k = p->first; k < p->first + p->count; k++) {
      const cd_series *s = &f->s[k];
      if (!s->label[0]) continue;
      double y = by + 4 * sc + (r + 0.5) * row;
      cairo_set_source_rgb(cr, s->color[0], s->color[1], s->color[2]);
      cairo_set_line_width(cr, 2 * sc);
      set_dash(cr, s->dash, sc);
      cairo_move_to(cr, bx + 6 * sc, y);
      cairo_line_to(cr, bx + 32 * sc, y);
      cairo_stroke(cr);
      set_dash(cr, 0, sc);
      cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
      text_at(cr, s->label, bx + 38 * sc, y, 0, 0.5);
      r++;
    }
  }
#undef PX
#undef PY
}

/* Lays out the figure: title, note, run legend, then the panel grid. */
int cd_chart_draw(void *crv, const cd_figure *f, int width, int height, cd_panel_map *maps) {
  cairo_t *cr = crv;
  double sc = fmax(0.55, fmin(width / 1200.0, height / 800.0));
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cd_font(cr, 1);
  cairo_set_font_size(cr, 18 * sc);
  cairo_set_source_rgb(cr, 0.05, 0.05, 0.05);
  text_at(cr, f->title, width / 2.0, 12 * sc, 0.5, 0);
  cd_font(cr, 0);
  double top = 40 * sc;
  if (f->note[0]) {
    cairo_set_font_size(cr, 11.5 * sc);
    cairo_set_source_rgb(cr, 0.35, 0.35, 0.35);
    text_at(cr, f->note, width / 2.0, 37 * sc, 0.5, 0);
    top = 56 * sc;
  }
  if (f->nruns > 1) { /* one line style per run */
    cairo_set_font_size(cr, 12 * sc);
    double total = 0;
    for (int r = 0; r < f->nruns; r++) total += 44 * sc + text_w(cr, f->runs[r]) + 18 * sc;
    double x = width / 2.0 - total / 2, y = top + 9 * sc;
    for (int r = 0; r < f->nruns; r++) {
      cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
      cairo_set_line_width(cr, 2 * sc);
      set_dash(cr, r, sc);
      cairo_move_to(cr, x, y);
      cairo_line_to(cr, x + 36 * sc, y);
      cairo_stroke(cr);
      set_dash(cr, 0, sc);
      text_at(cr, f->runs[r], x + 42 * sc, y, 0, 0.5);
      x += 44 * sc + text_w(cr, f->runs[r]) + 18 * sc;
    }
    top += 22 * sc;
  }
  int rows = f->rows > 0 ? f->rows : 1, cols = f->cols > 0 ? f->cols : 1;
  double pad = 10 * sc, cw = (width - 2 * pad) / cols, ch = (height - top - pad) / rows;
  double lw[CD_CHART_MAX_PANELS] = {0};
  for (int k = 0; k < f->npanel && k < rows * cols; k++) {
    cd_ticks xt, yt;
    lw[k % cols] = fmax(lw[k % cols], panel_ticks(cr, f, &f->p[k], cw, ch, sc, &xt, &yt));
  }
  for (int k = 0; k < f->npanel && k < rows * cols; k++) {
    int r = k / cols, c = k % cols;
    draw_panel(cr, f, &f->p[k], pad + c * cw, top + r * ch, cw, ch, sc, lw[c],
               maps ? &maps[k] : NULL);
  }
  return cairo_status(cr) == CAIRO_STATUS_SUCCESS ? 0 : -1;
}

/* Figure as PNG bytes, via an opaque RGB24 cairo picture. */
int cd_chart_png(const cd_figure *f, int width, int height, cd_png_enc *enc, void **reuse,
                 unsigned char **png, size_t *len, cd_panel_map *maps) {
  cairo_surface_t *s = cd_rgb24_pic(reuse ? *reuse : NULL, width, height);
  if (reuse) *reuse = NULL;
  if (!s) return CD_RENDER_EFAIL;
  cairo_t *cr = cairo_create(s);
  int rc = cd_chart_draw(cr, f, width, height, maps);
  cairo_destroy(cr);
  cairo_surface_flush(s);
  if (rc == 0)
    rc = cd_png_encode_bgrx(enc, cairo_image_surface_get_data(s), width, height,
                            cairo_image_surface_get_stride(s), CD_PNG_LEVEL, CD_PNG_FILTER, png,
                            len);
  else
    rc = CD_RENDER_EFAIL;
  /* kept for the next chart unless it is large (as the 3D pictures' buffers) */
  if (reuse && (long)width * height <= 2 * 1280L * 960)
    *reuse = s;
  else
    cairo_surface_destroy(s);
  return rc;
}

/* cairo write callback of every vector output (charts, reports): appends
 * to the cd_buf closure, or discards with a NULL closure. */
cairo_status_t cd_cairo_write(void *closure, const unsigned char *data, unsigned int len) {
  cd_buf *b = closure;
  if (!b) return CAIRO_STATUS_SUCCESS;
  cd_buf_put(b, data, len);
  return b->oom ? CAIRO_STATUS_WRITE_ERROR : CAIRO_STATUS_SUCCESS;
}

/* cairo numbers the SVG surfaces with a counter global to the process
 * ("surface6" in the second SVG made), so the same figure would not give
 * the same bytes. Renumbers every "surface<N>" token by first appearance.
 * 0 ok, -1 no memory. */
static int canon_svg_ids(cd_buf *b) {
  static const char key[] = "surface";
  const size_t kl = sizeof key - 1;
  long seen[256];
  int nseen = 0;
  /* a token of at least 8 bytes becomes at most 10: twice the size holds it */
  char *out = malloc(2 * b->n + 16);
  if (!out) return -1;
  size_t o = 0;
  for (size_t i = 0; i < b->n;) {
    if (i + kl < b->n && !memcmp(b->p + i, key, kl) && b->p[i + kl] >= '0' && b->p[i + kl] <= '9') {
      size_t j = i + kl;
      long v = 0;
      while (j < b->n && b->p[j] >= '0' && b->p[j] <= '9')
        v = (v * 10 + (b->p[j++] - '0')) % 1000000007L;
      int k = 0;
      while (k < nseen && seen[k] != v) k++;
      if (k == nseen) {
        if (nseen == 256) { /* more surfaces than a chart makes: leave as is */
          free(out);
          return 0;
        }
        seen[nseen++] = v;
      }
      o += (size_t)sprintf(out + o, "%s%d", key, k + 1);
      i = j;
    } else {
      out[o++] = b->p[i++];
    }
  }
  free(b->p);
  b->cap = 2 * b->n + 16;
  b->p = out;
  b->n = o;
  return 0;
}

/* Figure as SVG (pdf = 0) or PDF (pdf = 1) bytes. The PDF's dates are
 * fixed so that the same figure gives the same bytes. */
int cd_chart_vector(const cd_figure *f, int width, int height, int pdf, unsigned char **out,
                    size_t *len) {
  cd_buf b = {0};
  cairo_surface_t *s = pdf ? cairo_pdf_surface_create_for_stream(cd_cairo_write, &b, width, height)
                           : cairo_svg_surface_create_for_stream(cd_cairo_write, &b, width, height);
  if (cairo_surface_status(s) != CAIRO_STATUS_SUCCESS) {
    cairo_surface_destroy(s);
    cd_buf_free(&b);
    return CD_RENDER_EFAIL;
  }
  if (pdf) {
    cairo_pdf_surface_set_metadata(s, CAIRO_PDF_METADATA_CREATOR, "cranedyn " CD_VERSION);
    cairo_pdf_surface_set_metadata(s, CAIRO_PDF_METADATA_CREATE_DATE, "2000-01-01T00:00:00Z");
    cairo_pdf_surface_set_metadata(s, CAIRO_PDF_METADATA_MOD_DATE, "2000-01-01T00:00:00Z");
    cairo_pdf_surface_set_metadata(s, CAIRO_PDF_METADATA_TITLE, f->title);
  }
  cairo_t *cr = cairo_create(s);
  int rc = cd_chart_draw(cr, f, width, height, NULL);
  cairo_destroy(cr);
  cairo_surface_finish(s);
  if (cairo_surface_status(s) != CAIRO_STATUS_SUCCESS || b.oom) rc = -1;
  cairo_surface_destroy(s);
  if (rc == 0 && !pdf && canon_svg_ids(&b)) rc = -1;
  if (rc) {
    cd_buf_free(&b);
    return CD_RENDER_EFAIL;
  }
  *out = (unsigned char *)cd_buf_take(&b, len);
  return *out ? CD_RENDER_OK : CD_RENDER_EFAIL;
}
