/* The one font of every text the renderer draws (pictures, charts, video
 * frames, PDF reports): DejaVu Sans and DejaVu Sans Bold of Debian's
 * fonts-dejavu-core, loaded from their files with FreeType and handed to
 * cairo's FreeType backend (cairo_ft_font_face_create_for_ft_face), so no
 * fontconfig lookup decides it: a machine whose fontconfig resolves
 * "sans-serif" (or "DejaVu Sans") to another font draws the same bytes.
 * The faces are made once per process (pthread_once) and never change
 * afterwards; cairo locks a face while it uses it. */
#include <cairo-ft.h>
#include <cairo.h>
#include <ft2build.h>
#include FT_FREETYPE_H
#include <pthread.h>

#include "render_int.h"

#ifndef CD_FONT_DIR
#define CD_FONT_DIR "/usr/share/fonts/truetype/dejavu"
#endif

static const char *const FILES[2] = {CD_FONT_DIR "/DejaVuSans.ttf",
                                     CD_FONT_DIR "/DejaVuSans-Bold.ttf"};

static pthread_once_t once = PTHREAD_ONCE_INIT;
static FT_Library lib;
static cairo_font_face_t *faces[2]; /* regular, bold; NULL: file missing */

/* Loads both files (once). */
static void load(void) {
  if (FT_Init_FreeType(&lib)) return;
  for (int b = 0; b < 2; b++) {
    FT_Face f;
    if (FT_New_Face(lib, FILES[b], 0, &f)) continue;
    cairo_font_face_t *c = cairo_ft_font_face_create_for_ft_face(f, 0);
    if (cairo_font_face_status(c) != CAIRO_STATUS_SUCCESS) {
      cairo_font_face_destroy(c);
      FT_Done_Face(f);
      continue;
    }
    faces[b] = c; /* kept for the process's life, like the library */
  }
}

/* Sets the project's font (bold or not) on a cairo context. */
void cd_font(void *cairo, int bold) {
  cairo_t *cr = cairo;
  pthread_once(&once, load);
  if (faces[bold ? 1 : 0])
    cairo_set_font_face(cr, faces[bold ? 1 : 0]);
  else /* the package is missing: say so in the way the text looks, not a crash */
    cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL,
                           bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
}

/* 1 if both font files were loaded. */
int cd_font_loaded(void) {
  pthread_once(&once, load);
  return faces[0] && faces[1];
}
