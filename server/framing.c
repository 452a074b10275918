/* Strict request framing, checked at the first handler call before
 * anything is answered (libmicrohttpd 0.9.75 takes what RFC 9112 says to
 * refuse): more than one Content-Length, Content-Length with
 * Transfer-Encoding, a transfer coding other than chunked (501), HTTP/1.1
 * without exactly one Host, a field name that is not a token, control
 * bytes in a field, and line ends other than CRLF.
 *
 * Line ends: MHD parses the header in place in its read buffer and turns
 * each CR and LF of a line end into a NUL, so the handler's strings are
 * followed by their line's terminator bytes: "value\0\0" after a CRLF,
 * "value\0" and the next name after a bare LF (a bare CR MHD keeps inside
 * the value, where the control byte rule sees it; a NUL inside a value
 * cuts it short and leaves a non-NUL after its end, seen the same way).
 * That is how 0.9.75 stores a header, not an API: the framing test of
 * server_guard.py proves it on this build, and fails if a later MHD
 * stores it otherwise. A bare LF at the very end of the header (before
 * the empty line) is seen only when the bytes after it are not zero. */
#include "http_internal.h"

#include <stdio.h>
#include <string.h>
#include <strings.h>

typedef struct {
  int n_cl, n_te, n_host;
  const char *cl, *te;
  const char *last_value;
  int bad;       /* 400 */
  char why[128]; /* the first broken rule */
} scan;

/* Is c a token character of a field name (RFC 9110 5.6.2)? */
static int tchar(unsigned char c) {
  if (c >= '0' && c <= '9') return 1;
  if ((c | 0x20) >= 'a' && (c | 0x20) <= 'z') return 1;
  return c && strchr("!#$%&'*+-.^_`|~", c) != NULL;
}

static void fail(scan *s, const char *why, const char *name) {
  if (s->bad) return;
  s->bad = 1;
  snprintf(s->why, sizeof s->why, why, name);
}

/* One header line, as MHD stores it. */
static enum MHD_Result field(void *cls, enum MHD_ValueKind kind, const char *name,
                             const char *value) {
  (void)kind;
  scan *s = cls;
  if (!name || !*name) {
    fail(s, "an empty field name%s", "");
    return MHD_YES;
  }
  for (const unsigned char *p = (const unsigned char *)name; *p; p++)
    if (!tchar(*p)) {
      fail(s, "the field name \"%.40s\" is not a token", name);
      break;
    }
  const char *v = value ? value : "";
  for (const unsigned char *p = (const unsigned char *)v; *p; p++)
    if ((*p < 0x20 && *p != '\t') || *p == 0x7f) {
      fail(s, "a control byte in the field %.40s", name);
      break;
    }
  /* the line before this one ended with CR LF (two NULs before the name) */
  if (name[-1] != 0 || name[-2] != 0) fail(s, "a line end other than CRLF before %.40s", name);
  if (value) s->last_value = value;
  if (!strcasecmp(name, MHD_HTTP_HEADER_CONTENT_LENGTH)) {
    s->n_cl++;
    s->cl = v;
  } else if (!strcasecmp(name, MHD_HTTP_HEADER_TRANSFER_ENCODING)) {
    s->n_te++;
    s->te = v;
  } else if (!strcasecmp(name, MHD_HTTP_HEADER_HOST)) {
    s->n_host++;
  }
  return MHD_YES;
}

/* Is the list of transfer codings exactly "chunked" (any case, OWS)? */
static int just_chunked(const char *te) {
  while (*te == ' ' || *te == '\t') te++;
  if (strncasecmp(te, "chunked", 7) != 0) return 0;
  te += 7;
  while (*te == ' ' || *te == '\t') te++;
  return *te == 0;
}

/* 0 when the framing is sound; else 400 or 501 with the rule in why. */
int cd_framing_check(struct MHD_Connection *c, const char *version, char *why, size_t n) {
  scan s;
  memset(&s, 0, sizeof s);
  MHD_get_connection_values(c, MHD_HEADER_KIND, field, &s);
  int code = 0;
  if (s.bad) {
    code = 400;
  } else if (s.n_cl > 1) {
    code = 400;
    snprintf(s.why, sizeof s.why, "%d Content-Length fields", s.n_cl);
  } else if (s.n_cl && s.n_te) {
    code = 400;
    snprintf(s.why, sizeof s.why, "both Content-Length and Transfer-Encoding");
  } else if (s.n_cl && (!*s.cl || strspn(s.cl, "0123456789") != strlen(s.cl))) {
    code = 400;
    snprintf(s.why, sizeof s.why, "a Content-Length that is not a number");
  } else if (s.n_te > 1 || (s.n_te && !just_chunked(s.te))) {
    code = 501;
    snprintf(s.why, sizeof s.why, "a transfer coding other than chunked");
  } else if (version && !strcmp(version, MHD_HTTP_VERSION_1_1) && s.n_host != 1) {
    code = 400;
    snprintf(s.why, sizeof s.why, "HTTP/1.1 needs exactly one Host field (%d)", s.n_host);
  } else if (s.last_value) {
    /* the last field line and the empty line: CR LF CR LF, four NULs */
    const char *e = s.last_value + strlen(s.last_value);
    if (e[1] || e[2] || e[3]) {
      code = 400;
      snprintf(s.why, sizeof s.why, "a line end other than CRLF at the end of the header");
    }
  }
  if (code) snprintf(why, n, "%s", s.why);
  return code;
}
