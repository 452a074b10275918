/* Base64 (RFC 4648, with padding): the PNGs inlined in the HTML report and
 * in the service's ?images=inline answers. */
#include "cdrender.h"

#include <stdlib.h>

/* Writes the base64 of n bytes at p (4 ceil(n / 3) characters), returns
 * the end. */
static char *encode(char *p, const unsigned char *in, size_t n) {
  static const char a[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  size_t i = 0;
  for (; i + 2 < n; i += 3) {
    unsigned v = (unsigned)in[i] << 16 | (unsigned)in[i + 1] << 8 | in[i + 2];
    *p++ = a[v >> 18];
    *p++ = a[(v >> 12) & 63];
    *p++ = a[(v >> 6) & 63];
    *p++ = a[v & 63];
  }
  if (i < n) {
    unsigned v = (unsigned)in[i] << 16 | (i + 1 < n ? (unsigned)in[i + 1] << 8 : 0);
    *p++ = a[v >> 18];
    *p++ = a[(v >> 12) & 63];
    *p++ = i + 1 < n ? a[(v >> 6) & 63] : '=';
    *p++ = '=';
  }
  return p;
}

void cd_base64_put(cd_buf *b, const unsigned char *in, size_t n) {
  if (!cd_buf_room(b, 4 * ((n + 2) / 3))) return;
  char *p = encode(b->p + b->n, in, n);
  *p = 0;
  b->n = (size_t)(p - b->p);
}

char *cd_base64(const unsigned char *in, size_t n, size_t *outlen) {
  cd_buf b = {0};
  cd_base64_put(&b, in, n);
  return cd_buf_take(&b, outlen);
}

char *cd_base64_json(const unsigned char *in, size_t n, size_t *outlen) {
  const size_t len = 4 * ((n + 2) / 3) + 2;
  char *s = malloc(len + 1);
  if (!s) return NULL;
  s[0] = '"';
  char *p = encode(s + 1, in, n);
  p[0] = '"', p[1] = 0;
  if (outlen) *outlen = len;
  return s;
}
