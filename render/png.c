/* PNG encoding to memory with libpng (png_set_write_fn). */
#include "render_int.h"

#include <png.h>
#include <setjmp.h>
#include <stdlib.h>
#include <string.h>

/* libpng write callback: appends to the cd_buf. */
static void write_fn(png_structp png, png_bytep data, png_size_t len) {
  cd_buf_put(png_get_io_ptr(png), data, len);
}

static void flush_fn(png_structp png) { (void)png; }

/* Encodes a cairo RGB24 picture (bytes B,G,R,X in memory on little-endian
 * machines) as an 8-bit RGB PNG with the given zlib level and libpng
 * filter mask (PNG_FILTER_*). 0 ok, -3 failure. */
int cd_png_encode_bgrx(const unsigned char *data, int width, int height, int stride, int level,
                       int filters, unsigned char **png, size_t *len) {
  cd_buf b = {0};
  png_structp p = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
  if (!p) return CD_RENDER_EFAIL;
  png_infop info = png_create_info_struct(p);
  if (!info) {
    png_destroy_write_struct(&p, NULL);
    return CD_RENDER_EFAIL;
  }
  if (setjmp(png_jmpbuf(p))) {
    png_destroy_write_struct(&p, &info);
    cd_buf_free(&b);
    return CD_RENDER_EFAIL;
  }
  png_set_write_fn(p, &b, write_fn, flush_fn);
  png_set_compression_level(p, level);
  png_set_filter(p, PNG_FILTER_TYPE_BASE, filters);
  png_set_IHDR(p, info, (png_uint_32)width, (png_uint_32)height, 8, PNG_COLOR_TYPE_RGB,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_BASE, PNG_FILTER_TYPE_BASE);
  png_write_info(p, info);
  png_set_bgr(p);
  png_set_filler(p, 0, PNG_FILLER_AFTER);
  for (int y = 0; y < height; y++) png_write_row(p, (png_const_bytep)(data + (size_t)y * stride));
  png_write_end(p, info);
  png_destroy_write_struct(&p, &info);
  *png = (unsigned char *)cd_buf_take(&b, len);
  return *png ? CD_RENDER_OK : CD_RENDER_EFAIL;
}
