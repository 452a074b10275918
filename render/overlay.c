/* Text over a rendered scene, drawn with cairo: title, subtitle, time,
 * labels of the paths, a legend, the axes of {O} and the grid step. */
#include "render_int.h"

#include <cairo.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <stdio.h>
#include <string.h>

/* Text with its left edge at x and its vertical centre at y. */
static void text_left(cairo_t *cr, const char *s, double x, double y) {
  cairo_text_extents_t e;
  cairo_text_extents(cr, s, &e);
  cairo_move_to(cr, x - e.x_bearing, y - e.y_bearing - e.height / 2);
  cairo_show_text(cr, s);
}

/* Advance width of text in the current font. */
static double advance(cairo_t *cr, const char *s) {
  cairo_text_extents_t e;
  cairo_text_extents(cr, s, &e);
  return e.x_advance;
}

/* Translucent white box behind text. */
static void backdrop(cairo_t *cr, double x, double y, double w, double h) {
  cairo_rectangle(cr, x, y, w, h);
  cairo_set_source_rgba(cr, 1, 1, 1, 0.82);
  cairo_fill(cr);
}

/* Text with a thin white halo, so that it reads over the picture. */
static void halo_text(cairo_t *cr, const char *s, double x, double y, const double rgb[3],
                      double sc) {
  cairo_text_extents_t e;
  cairo_text_extents(cr, s, &e);
  cairo_move_to(cr, x - e.x_bearing, y - e.y_bearing - e.height / 2);
  cairo_text_path(cr, s);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_set_line_width(cr, 3 * sc);
  cairo_stroke(cr);
  cairo_set_source_rgb(cr, rgb[0], rgb[1], rgb[2]);
  text_left(cr, s, x, y);
}

/* Axes of {O} as a small triad in the bottom-right corner. */
static void triad(cairo_t *cr, const cd_camera *c, double x, double y, double len, double sc) {
  static const char *nm[3] = {"x", "y", "z"};
  static const double col[3][3] = {{0.80, 0.15, 0.15}, {0.15, 0.60, 0.15}, {0.15, 0.30, 0.80}};
  for (int i = 0; i < 3; i++) {
    double a = c->r[i], b = c->u[i]; /* screen components of the axis */
    double ex = x + len * a, ey = y - len * b;
    cairo_set_source_rgb(cr, col[i][0], col[i][1], col[i][2]);
    cairo_set_line_width(cr, 2 * sc);
    cairo_move_to(cr, x, y);
    cairo_line_to(cr, ex, ey);
    cairo_stroke(cr);
    if (hypot(a, b) > 0.2) {
      double lx = x + (len + 9 * sc) * a, ly = y - (len + 9 * sc) * b;
      cairo_text_extents_t e;
      cairo_text_extents(cr, nm[i], &e);
      cairo_move_to(cr, lx - e.x_bearing - e.width / 2, ly - e.y_bearing - e.height / 2);
      cairo_show_text(cr, nm[i]);
    } else { /* pointing at the viewer: a dot */
      cairo_arc(cr, x, y, 3 * sc, 0, 2 * M_PI);
      cairo_fill(cr);
    }
  }
}

/* Paths of the tracked points as projected polylines with a start circle
 * and an end square, over the picture (the crane is ghosted under them). */
static void paths(cairo_t *cr, const cd_scene *s, double sc) {
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  for (int k = 0; k < s->nsh; k++) {
    const cd_shape *h = &s->sh[k];
    if (h->kind != CD_SH_POLYLINE || h->count < 1) continue;
    double x = 0, y = 0, x0 = 0, y0 = 0;
    int pen = 0, any = 0;
    for (int i = 0; i < h->count; i++) {
      double px, py;
      cd_camera_project(&s->cam, s->pts + 3 * (h->first + i), &px, &py, NULL);
      if (!isfinite(px) || !isfinite(py)) { /* a sample that went NaN: lift the pen */
        pen = 0;
        continue;
      }
      if (!any) x0 = px, y0 = py, any = 1;
      if (pen)
        cairo_line_to(cr, px, py);
      else
        cairo_move_to(cr, px, py);
      pen = 1;
      x = px, y = py;
    }
    if (!any) continue;
    cairo_set_source_rgb(cr, h->color[0], h->color[1], h->color[2]);
    cairo_set_line_width(cr, h->width * sc);
    cairo_stroke(cr);
    double m = 5.5 * sc;
    cairo_arc(cr, x0, y0, m, 0, 2 * M_PI);
    cairo_rectangle(cr, x - m, y - m, 2 * m, 2 * m);
    cairo_set_source_rgb(cr, h->color[0], h->color[1], h->color[2]);
    cairo_fill_preserve(cr);
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    cairo_set_line_width(cr, 1.0 * sc);
    cairo_stroke(cr);
  }
}

/* Labels next to the path ends, moved down in rows until they overlap
 * neither each other nor the picture's edge. */
static void labels(cairo_t *cr, const cd_scene *s, double sc) {
  /* a box per path end and per label */
  double(*box)[4] = malloc(sizeof *box * (size_t)(s->nsh + s->nlab + 1));
  if (!box) return;
  int nb = 0;
  for (int k = 0; k < s->nsh; k++) { /* the end squares */
    const cd_shape *h = &s->sh[k];
    if (h->kind != CD_SH_POLYLINE || h->count < 1) continue;
    double x, y, m = 7 * sc;
    cd_camera_project(&s->cam, s->pts + 3 * (h->first + h->count - 1), &x, &y, NULL);
    if (!isfinite(x) || !isfinite(y)) continue;
    box[nb][0] = x - m, box[nb][1] = y - m, box[nb][2] = x + m, box[nb][3] = y + m;
    nb++;
  }
  cd_font(cr, 1);
  cairo_set_font_size(cr, 15 * sc);
  for (int i = 0; i < s->nlab; i++) {
    double x, y;
    cd_camera_project(&s->cam, s->lab[i].world, &x, &y, NULL);
    if (!isfinite(x) || !isfinite(y)) continue;
    cairo_text_extents_t e;
    cairo_text_extents(cr, s->lab[i].text, &e);
    double w = e.x_advance + 4 * sc, h = 19 * sc, bx = x + 10 * sc, by = y - h / 2;
    if (bx + w > s->cam.width - 4) bx = x - 10 * sc - w;
    for (int tries = 0; tries < 40; tries++) {
      int clash = 0;
      for (int j = 0; j < nb && !clash; j++)
        clash = bx < box[j][2] && bx + w > box[j][0] && by < box[j][3] && by + h > box[j][1];
      if (!clash) break;
      by += (tries % 2 ? -1 : 1) * (tries + 1) * h; /* below, above, further below ... */
    }
    box[nb][0] = bx, box[nb][1] = by, box[nb][2] = bx + w, box[nb][3] = by + h;
    nb++;
    halo_text(cr, s->lab[i].text, bx, by + h / 2, s->lab[i].color, sc);
  }
  free(box);
}

/* A cairo RGB24 picture, reused when its size fits (render_int.h). */
void *cd_rgb24_pic(void *reuse, int w, int h) {
  cairo_surface_t *surf = reuse;
  if (surf &&
      (cairo_image_surface_get_width(surf) != w || cairo_image_surface_get_height(surf) != h)) {
    cairo_surface_destroy(surf);
    surf = NULL;
  }
  if (!surf) surf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, w, h);
  if (cairo_surface_status(surf) != CAIRO_STATUS_SUCCESS) {
    cairo_surface_destroy(surf);
    return NULL;
  }
  return surf;
}

/* Copies rgba (row 0 = top) into a cairo RGB24 picture and writes the
 * scene's texts on it. The picture `reuse` (a cairo_surface_t from an
 * earlier call, or NULL) is used again when it has the right size, else
 * destroyed: a fresh 5 MB picture costs page faults each time (measured
 * 8-14 ms against 1 ms reused). Returns the picture, NULL on failure. */
void *cd_overlay_scene(const cd_scene *s, const unsigned char *rgba, void *reuse) {
  int w = s->cam.width, h = s->cam.height;
  cairo_surface_t *surf = cd_rgb24_pic(reuse, w, h);
  if (!surf) return NULL;
  cairo_surface_flush(surf);
  unsigned char *d = cairo_image_surface_get_data(surf);
  int stride = cairo_image_surface_get_stride(surf);
  for (int y = 0; y < h; y++) { /* RGBA bytes to native-endian XRGB words */
    const unsigned char *src = rgba + (size_t)y * w * 4;
    unsigned int *dst = (unsigned int *)(void *)(d + (size_t)y * stride);
    for (int x = 0; x < w; x++, src += 4) { /* a word a pixel: A B G R as a little-endian word */
      uint32_t v;
      memcpy(&v, src, 4);
      dst[x] = __builtin_bswap32(v) >> 8; /* 0 R G B */
    }
  }
  cairo_surface_mark_dirty(surf);
  cairo_t *cr = cairo_create(surf);
  double sc = fmax(0.5, fmin(w / 1280.0, h / 960.0));
  static const double ink[3] = {0.08, 0.08, 0.08}, grey[3] = {0.35, 0.35, 0.35};
  /* title block and time on white backdrops, readable over the ground */
  cd_font(cr, 1);
  cairo_set_font_size(cr, 24 * sc);
  double tw = advance(cr, s->title);
  cd_font(cr, 0);
  cairo_set_font_size(cr, 14 * sc);
  tw = fmax(tw, advance(cr, s->subtitle));
  backdrop(cr, 12 * sc, 10 * sc, tw + 20 * sc, 62 * sc);
  cairo_set_font_size(cr, 20 * sc);
  backdrop(cr, 12 * sc, h - 44 * sc, advance(cr, s->corner) + 20 * sc, 32 * sc);
  cd_font(cr, 1);
  cairo_set_font_size(cr, 24 * sc);
  cairo_set_source_rgb(cr, ink[0], ink[1], ink[2]);
  text_left(cr, s->title, 22 * sc, 30 * sc);
  cd_font(cr, 0);
  cairo_set_font_size(cr, 14 * sc);
  cairo_set_source_rgb(cr, grey[0], grey[1], grey[2]);
  text_left(cr, s->subtitle, 22 * sc, 60 * sc);
  /* time, bottom left */
  cairo_set_font_size(cr, 20 * sc);
  cairo_set_source_rgb(cr, ink[0], ink[1], ink[2]);
  text_left(cr, s->corner, 22 * sc, h - 28 * sc);
  /* grid step and axes, bottom right */
  double step = 0;
  for (int k = 0; k < s->nsh; k++)
    if (s->sh[k].kind == CD_SH_GROUND) step = s->sh[k].size[2];
  cairo_set_font_size(cr, 14 * sc);
  char buf[48] = "";
  if (step > 0) snprintf(buf, sizeof buf, "grid %g m", step);
  double gw = advance(cr, buf);
  backdrop(cr, w - 112 * sc - gw, h - 70 * sc, gw + 106 * sc, 64 * sc);
  cairo_set_source_rgb(cr, grey[0], grey[1], grey[2]);
  if (buf[0]) text_left(cr, buf, w - 100 * sc - gw, h - 24 * sc);
  triad(cr, &s->cam, w - 52 * sc, h - 30 * sc, 24 * sc, sc);
  paths(cr, s, sc);
  labels(cr, s, sc);
  /* legend: paths, start and end markers (top right) */
  if (s->legend && s->nlab > 0) {
    cd_font(cr, 0);
    cairo_set_font_size(cr, 14 * sc);
    double lw = 0;
    for (int i = 0; i < s->nlab; i++) {
      cairo_text_extents_t e;
      cairo_text_extents(cr, s->lab[i].text, &e);
      lw = fmax(lw, e.x_advance);
    }
    double row = 21 * sc, bw = fmax(150 * sc, lw + 66 * sc), bh = (s->nlab + 1) * row + 12 * sc;
    double bx = w - bw - 20 * sc, by = 20 * sc;
    cairo_rectangle(cr, bx, by, bw, bh);
    cairo_set_source_rgba(cr, 1, 1, 1, 0.9);
    cairo_fill_preserve(cr);
    cairo_set_source_rgb(cr, 0.7, 0.7, 0.7);
    cairo_set_line_width(cr, 1);
    cairo_stroke(cr);
    for (int i = 0; i < s->nlab; i++) {
      double y = by + 6 * sc + (i + 0.5) * row;
      const double *c = s->lab[i].color;
      cairo_set_source_rgb(cr, c[0], c[1], c[2]);
      cairo_set_line_width(cr, 3 * sc);
      cairo_move_to(cr, bx + 10 * sc, y);
      cairo_line_to(cr, bx + 44 * sc, y);
      cairo_stroke(cr);
      cairo_set_source_rgb(cr, ink[0], ink[1], ink[2]);
      text_left(cr, s->lab[i].text, bx + 52 * sc, y);
    }
    double y = by + 6 * sc + (s->nlab + 0.5) * row;
    cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
    cairo_arc(cr, bx + 16 * sc, y, 5 * sc, 0, 2 * M_PI);
    cairo_fill(cr);
    text_left(cr, "start", bx + 26 * sc, y);
    cairo_rectangle(cr, bx + 92 * sc, y - 5 * sc, 10 * sc, 10 * sc);
    cairo_fill(cr);
    text_left(cr, "end", bx + 108 * sc, y);
  }
  cairo_destroy(cr);
  cairo_surface_flush(surf);
  if (cairo_surface_status(surf) != CAIRO_STATUS_SUCCESS) {
    cairo_surface_destroy(surf);
    return NULL;
  }
  return surf;
}

/* Lays out a few glyphs in both weights on a small picture, so that the
 * font set-up (fontconfig, glyph caches: ~20 ms measured) is paid by
 * cd_render_new and not by the first picture. */
void cd_text_warm_up(void) {
  cairo_surface_t *s = cairo_image_surface_create(CAIRO_FORMAT_RGB24, 64, 64);
  cairo_t *cr = cairo_create(s);
  for (int bold = 0; bold < 2; bold++) {
    cd_font(cr, bold);
    cairo_set_font_size(cr, 14);
    cairo_move_to(cr, 2, 30);
    cairo_show_text(cr, "0123456789 t = s [kN m] -.,()");
  }
  cairo_destroy(cr);
  cairo_surface_destroy(s);
}
