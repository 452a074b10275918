/* The growable byte buffer and the file reader (cdutil.h). */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cdutil.h"

/* Geometric growth from 4 KiB. */
int cd_buf_grow(cd_buf *b, size_t extra) {
  if (b->oom) return 0;
  if (b->n + extra < b->cap) return 1;
  size_t cap = b->cap ? b->cap : 4096;
  while (cap <= b->n + extra) cap *= 2;
  char *p = realloc(b->p, cap);
  if (!p) {
    cd_buf_free(b);
    b->oom = 1;
    return 0;
  }
  b->p = p;
  b->cap = cap;
  return 1;
}

void cd_buf_put(cd_buf *b, const void *s, size_t n) {
  if (!cd_buf_room(b, n)) return;
  memcpy(b->p + b->n, s, n);
  b->n += n;
  b->p[b->n] = 0;
}

void cd_buf_puts(cd_buf *b, const char *s) { cd_buf_put(b, s, strlen(s)); }

void cd_buf_printf(cd_buf *b, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  char tmp[256];
  const int k = vsnprintf(tmp, sizeof tmp, fmt, ap);
  va_end(ap);
  if (k < 0) return;
  if ((size_t)k < sizeof tmp) {
    cd_buf_put(b, tmp, (size_t)k);
    return;
  }
  if (!cd_buf_room(b, (size_t)k)) return;
  va_start(ap, fmt);
  vsnprintf(b->p + b->n, (size_t)k + 1, fmt, ap);
  va_end(ap);
  b->n += (size_t)k;
}

char *cd_buf_take(cd_buf *b, size_t *len) {
  if (!b->oom && !b->p) cd_buf_room(b, 0); /* an empty text is "" */
  char *p = b->oom ? NULL : b->p;
  if (p) p[b->n] = 0; /* the room always has a byte beyond n */
  /* give back the doubling's spare room (up to half of it): a text that is
   * kept (a study keeps one summary per run) costs its size, not 2x */
  if (p && b->cap - (b->n + 1) > 256) {
    char *q = realloc(p, b->n + 1);
    if (q) p = q;
  }
  if (len) *len = p ? b->n : 0;
  *b = (cd_buf){0};
  return p;
}

void cd_buf_free(cd_buf *b) {
  free(b->p);
  *b = (cd_buf){0};
}

char *cd_read_file(const char *path, size_t *len) {
  FILE *f = strcmp(path, "-") ? fopen(path, "rb") : stdin;
  if (len) *len = 0;
  if (!f) return NULL;
  cd_buf b = {0};
  for (;;) {
    if (!cd_buf_room(&b, 1 << 16)) break;
    const size_t k = fread(b.p + b.n, 1, b.cap - b.n - 1, f);
    if (k == 0) break;
    b.n += k;
    b.p[b.n] = 0;
  }
  const int bad = ferror(f);
  if (f != stdin) fclose(f);
  if (bad) {
    cd_buf_free(&b);
    return NULL;
  }
  return cd_buf_take(&b, len);
}
