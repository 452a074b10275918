/* libFuzzer target: the server's HTTP request handling. A real daemon
 * (cd_server_start: libmicrohttpd, the routes, the pool) listens on an
 * ephemeral loopback port; every input is sent as raw bytes on a fresh
 * connection and the answer is read. The request target of the input's
 * first line also goes straight to the route matcher and the static path
 * resolver. Findings beyond the sanitizers': a 500 (no client input may
 * cause one) and the first line of /etc/passwd in an answer to an input
 * that does not hold it (a file outside the static root was served). */
#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "cdserver.h"

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static int port;
static char static_root[64];
static char passwd_line[256]; /* the first line of /etc/passwd */

/* A static root with a page, an asset and two symlinks leading out of it. */
static void make_static(void) {
  snprintf(static_root, sizeof static_root, "/tmp/cd-fuzz-static-XXXXXX");
  if (!mkdtemp(static_root)) abort();
  char p[128];
  snprintf(p, sizeof p, "%s/index.html", static_root);
  FILE *f = fopen(p, "w");
  if (!f) abort();
  fputs("<!doctype html><title>fuzz</title>", f);
  fclose(f);
  snprintf(p, sizeof p, "%s/passwd", static_root);
  if (symlink("/etc/passwd", p)) abort();
  snprintf(p, sizeof p, "%s/etc", static_root);
  if (symlink("/etc", p)) abort();
}

/* Starts the daemon once: 1 worker, short runs, short timeouts. */
int LLVMFuzzerInitialize(int *argc, char ***argv) {
  (void)argc;
  (void)argv;
  signal(SIGPIPE, SIG_IGN);
  FILE *pw = fopen("/etc/passwd", "r");
  if (pw) {
    if (fgets(passwd_line, sizeof passwd_line, pw)) passwd_line[strcspn(passwd_line, "\n")] = 0;
    fclose(pw);
  }
  make_static();
  cd_server_config c;
  cd_server_config_defaults(&c);
  c.port = 0;
  c.workers = 1;
  c.queue = 4;
  c.max_body = 65536;
  c.max_steps = 2000;
  c.max_wall = 0.2;
  c.store = 8;
  c.static_dir = static_root;
  c.token = NULL;
  c.conn_timeout = 2;
  c.body_deadline = 2;
  char err[256];
  cd_server *s = cd_server_start(&c, err, sizeof err);
  if (!s) {
    fprintf(stderr, "fuzz_http: %s\n", err);
    abort();
  }
  port = cd_server_port(s);
  return 0; /* the server lives until the process ends */
}

/* Milliseconds on the monotonic clock. */
static long now_ms(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec * 1000L + t.tv_nsec / 1000000L;
}

/* 1 once buf holds a whole answer: headers, then Content-Length bytes or
 * the last chunk (no body after HEAD, 204 or 304). */
static int complete(const char *buf, size_t n, int head_only) {
  const char *end = memmem(buf, n, "\r\n\r\n", 4);
  if (!end) return 0;
  size_t head = (size_t)(end - buf) + 4;
  if (head_only || (n > 12 && (!memcmp(buf + 9, "204", 3) || !memcmp(buf + 9, "304", 3)))) return 1;
  const char *cl = memmem(buf, head, "Content-Length: ", 16);
  if (cl) return n - head >= strtoul(cl + 16, NULL, 10);
  if (memmem(buf, head, "chunked", 7)) return n >= 5 && !memcmp(buf + n - 5, "0\r\n\r\n", 5);
  return 0;
}

/* Sends the input, half-closes, reads the answer (at most 3 s). */
static size_t exchange(const uint8_t *data, size_t size, char *buf, size_t cap) {
  int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) abort();
  struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons((uint16_t)port)};
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  /* a signal (libFuzzer's timer) may interrupt connect: the connection
   * then goes on by itself, and connect says so (EALREADY, EISCONN) */
  while (connect(fd, (struct sockaddr *)&a, sizeof a) != 0 && errno != EISCONN) {
    if (errno == EINTR || errno == EALREADY) {
      struct pollfd w = {.fd = fd, .events = POLLOUT};
      poll(&w, 1, 100);
      continue;
    }
    fprintf(stderr, "fuzz_http: connect: %s\n", strerror(errno));
    abort(); /* the server died */
  }
  for (size_t off = 0; off < size;) {
    ssize_t w = send(fd, data + off, size - off, MSG_NOSIGNAL);
    if (w <= 0) break; /* the server closed early: fine */
    off += (size_t)w;
  }
  size_t n = 0;
  long t0 = now_ms(), idle_from = -1;
  while (n < cap - 1 && now_ms() - t0 < 3000) {
    struct pollfd p = {.fd = fd, .events = POLLIN};
    if (poll(&p, 1, 20) == 0) {
      /* nothing for 20 ms: the request is incomplete (half-close so the
       * server sees the end) or the answer has no length */
      if (idle_from < 0) {
        shutdown(fd, SHUT_WR);
        idle_from = now_ms();
      } else if (n && now_ms() - idle_from > 200) {
        break;
      }
      continue;
    }
    ssize_t r = recv(fd, buf + n, cap - 1 - n, 0);
    if (r <= 0) break;
    n += (size_t)r;
    if (complete(buf, n, size >= 5 && !memcmp(data, "HEAD ", 5))) break;
  }
  close(fd);
  buf[n] = 0;
  return n;
}

/* The request target of the first line, NUL terminated, into out. */
static void target(const uint8_t *data, size_t size, char *out, size_t cap) {
  size_t i = 0, k = 0;
  while (i < size && data[i] != ' ' && data[i] != '\n') i++;
  if (i < size && data[i] == ' ') i++;
  while (i < size && data[i] != ' ' && data[i] != '\r' && data[i] != '\n' && k + 1 < cap)
    out[k++] = data[i] ? (char)data[i] : '_';
  out[k] = 0;
}

/* One input: direct calls on its target, then the whole input over TCP. */
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  char url[4096], par[2][128];
  target(data, size, url, sizeof url);
  cd_http_match(url, par);
  int st = 0;
  char *path = cd_static_resolve(static_root, url, &st);
  if (path && strncmp(path, static_root, strlen(static_root))) abort(); /* outside the root */
  free(path);

  static char buf[1 << 22];
  size_t n = exchange(data, size, buf, sizeof buf);
  if (n > 12 && !memcmp(buf, "HTTP/1.", 7) && !memcmp(buf + 9, "500", 3)) abort();
  /* /etc/passwd was served: its first line is in the answer but not in
   * the input (answers may quote the request, e.g. the method of a 405) */
  if (passwd_line[0] && memmem(buf, n, passwd_line, strlen(passwd_line)) &&
      !memmem(data, size, passwd_line, strlen(passwd_line)))
    abort();
  return 0;
}
