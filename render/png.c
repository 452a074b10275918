/* PNG encoding to memory: the rows filtered here from cairo's pixels, the
 * zlib stream made by libdeflate in one call over the whole image, the
 * chunks written with libdeflate's CRC-32. A quarter less CPU than libpng
 * streaming through zlib, and smaller files (render/README.md). */
#include "render_int.h"

#include <libdeflate.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* Frees an encoder's memory (the struct itself is the caller's). */
void cd_png_enc_free(cd_png_enc *e) {
  if (!e) return;
  if (e->c) libdeflate_free_compressor(e->c);
  cd_buf_free(&e->raw);
  cd_buf_free(&e->out);
  memset(e, 0, sizeof *e);
}

/* Big-endian 32 bits at p. */
static void be32(unsigned char *p, uint32_t v) {
  p[0] = (unsigned char)(v >> 24), p[1] = (unsigned char)(v >> 16);
  p[2] = (unsigned char)(v >> 8), p[3] = (unsigned char)v;
}

/* A chunk's 4-byte type at p. */
static void tag(unsigned char *p, const char t[4]) {
  for (int i = 0; i < 4; i++) p[i] = (unsigned char)t[i];
}

/* Finishes the chunk whose 4-byte length and type start at p, with n bytes
 * of data after them: length, then the CRC of type and data after the data. */
static void close_chunk(unsigned char *p, size_t n) {
  be32(p, (uint32_t)n);
  be32(p + 8 + n, libdeflate_crc32(0, p + 4, 4 + n));
}

/* Row y of the picture as PNG filter type `filter` (0 none, 1 sub, 2 up)
 * over RGB: out gets the filter byte and 3 w bytes. */
static void filter_row(const unsigned char *data, int w, int stride, int y, int filter,
                       unsigned char *out) {
  const unsigned char *s = data + (size_t)y * stride, *u = y > 0 ? s - stride : NULL;
  if (filter == 2 && !u) filter = 0; /* the first row has nothing above: as NONE */
  out[0] = (unsigned char)filter;
  unsigned char *o = out + 1;
  if (filter == 0) { /* the pictures' filter: a word a pixel, not three bytes */
    for (int x = 0; x < w - 1; x++, o += 3) {
      uint32_t v; /* B, G, R, X in memory: X R G B as a little-endian word */
      memcpy(&v, s + 4 * x, 4);
      v = __builtin_bswap32(v) >> 8; /* 0 B G R: R, G, B, 0 in memory */
      memcpy(o, &v, 4);              /* its 0 is overwritten by the next pixel */
    }
    const unsigned char *p = s + 4 * (w - 1); /* the last one: no byte past the row */
    o[0] = p[2], o[1] = p[1], o[2] = p[0];
    return;
  }
  for (int x = 0; x < w; x++, o += 3) {
    /* cairo's RGB24 is B, G, R, X in memory on little-endian machines */
    const unsigned char *p = s + 4 * x;
    o[0] = p[2], o[1] = p[1], o[2] = p[0];
    if (filter == 1 && x > 0)
      o[0] -= p[-2], o[1] -= p[-3], o[2] -= p[-4];
    else if (filter == 2)
      o[0] -= u[4 * x + 2], o[1] -= u[4 * x + 1], o[2] -= u[4 * x];
  }
}

/* Encodes a cairo RGB24 picture (bytes B,G,R,X in memory on little-endian
 * machines) as an 8-bit RGB PNG with libdeflate's level (1..12) and one
 * filter type for every row (0 none, 1 sub, 2 up). e keeps the memory
 * from call to call (NULL: a one-off encoder). 0 ok, -3 failure. */
int cd_png_encode_bgrx(cd_png_enc *e, const unsigned char *data, int width, int height, int stride,
                       int level, int filter, unsigned char **png, size_t *len) {
  cd_png_enc one = {0};
  if (!e) e = &one;
  *png = NULL;
  *len = 0;
  int rc = CD_RENDER_EFAIL;
  const size_t row = 1 + 3 * (size_t)width, nraw = row * (size_t)height;
  if (width < 1 || height < 1 || level < 1 || level > 12 || filter < 0 || filter > 2) goto out;
  if (e->c && e->level != level) {
    libdeflate_free_compressor(e->c);
    e->c = NULL;
  }
  if (!e->c && !(e->c = libdeflate_alloc_compressor(level))) goto out;
  e->level = level;
  e->raw.oom = e->out.oom = 0; /* a growth that failed before freed it: try again */
  if (!cd_buf_room(&e->raw, nraw)) goto out;
  for (int y = 0; y < height; y++)
    filter_row(data, width, stride, y, filter, (unsigned char *)e->raw.p + row * (size_t)y);
  /* signature, IHDR (8 + 13 + 4), IDAT's length and type, the stream, its
   * CRC, IEND (12) */
  static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  const size_t head = 8 + 25 + 8, bound = libdeflate_zlib_compress_bound(e->c, nraw);
  if (!cd_buf_room(&e->out, head + bound + 4 + 12)) goto out;
  unsigned char *b = (unsigned char *)e->out.p;
  size_t z = libdeflate_zlib_compress(e->c, e->raw.p, nraw, b + head, bound);
  if (z == 0 || z > 0x7fffffff) goto out;
  memcpy(b, sig, 8);
  tag(b + 8 + 4, "IHDR");
  be32(b + 16, (uint32_t)width);
  be32(b + 20, (uint32_t)height);
  /* 8 bits, colour type 2 (RGB), deflate, adaptive filtering, no interlace */
  b[24] = 8, b[25] = 2, b[26] = b[27] = b[28] = 0;
  close_chunk(b + 8, 13);
  tag(b + 33 + 4, "IDAT");
  close_chunk(b + 33, z);
  unsigned char *end = b + head + z + 4;
  tag(end + 4, "IEND");
  close_chunk(end, 0);
  *len = head + z + 4 + 12;
  *png = malloc(*len);
  if (*png) {
    memcpy(*png, b, *len);
    rc = CD_RENDER_OK;
  } else {
    *len = 0;
  }
out:
  cd_png_enc_free(&one);
  return rc;
}
