/* cranedyn's small utilities, public to every layer: one growable byte
 * buffer, one file reader, one monotonic clock. */
#ifndef CDUTIL_H
#define CDUTIL_H

#include <stddef.h>

/* A growable byte buffer. Zero-initialise it ({0}); the appenders keep the
 * text NUL-terminated, and a writer may also fill the room cd_buf_room
 * made and advance n itself (cd_buf_take terminates). Out of memory frees the bytes and sets oom,
 * after which every append does nothing (check oom, or cd_buf_take's NULL,
 * once at the end). */
typedef struct {
  char *p;
  size_t n, cap; /* bytes in it, bytes allocated */
  int oom;
} cd_buf;

/* Grows b for extra more bytes (and the NUL); 1 ok, 0 out of memory. */
int cd_buf_grow(cd_buf *b, size_t extra);
/* Room for extra more bytes (and the NUL) at b->p + b->n; 1 ok, 0 oom. */
static inline int cd_buf_room(cd_buf *b, size_t extra) {
  return b->n + extra < b->cap ? 1 : cd_buf_grow(b, extra);
}
/* Appends n bytes. */
void cd_buf_put(cd_buf *b, const void *s, size_t n);
/* Appends a C string. */
void cd_buf_puts(cd_buf *b, const char *s);
/* Appends one byte. */
static inline void cd_buf_putc(cd_buf *b, char c) {
  if (!cd_buf_room(b, 1)) return;
  b->p[b->n++] = c;
  b->p[b->n] = 0;
}
/* Appends printf-formatted text. */
void cd_buf_printf(cd_buf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* The bytes (NUL-terminated, malloc'd to their size; the caller frees
 * them) and their count in *len (may be NULL); NULL when out of memory. b
 * is left empty. */
char *cd_buf_take(cd_buf *b, size_t *len);
/* Frees the bytes; b is left empty. */
void cd_buf_free(cd_buf *b);

/* Reads a whole file ("-": standard input) into a NUL-terminated malloc'd
 * buffer, its length in *len (may be NULL); NULL if it cannot be read. */
char *cd_read_file(const char *path, size_t *len);

/* Seconds of a monotonic clock (CLOCK_MONOTONIC), for durations. */
double cd_clock_s(void);

#endif
