/* libmicrohttpd glue: the daemon, the request life cycle (headers, body,
 * final call, completion), suspension on a simulation, graceful stop. */
#include "http_internal.h"
#include "trace.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

/* Defaults of every flag. */
void cd_server_config_defaults(cd_server_config *c) {
  memset(c, 0, sizeof *c);
  c->bind = "127.0.0.1";
  c->port = 8080;
  long n = sysconf(_SC_NPROCESSORS_ONLN);
  c->workers = n > 0 ? (int)n : 1;
  c->queue = 64;
  c->max_body = 1 << 20;
  c->max_steps = 1e6;
  c->max_links = 1000;
  c->max_wall = 60;
  c->store = 64;
  c->static_dir = "static";
  c->http_threads = 2;
  c->conn_timeout = 30;
  c->body_deadline = 30;
  c->max_variants = 1000;
  /* nginx's and HAProxy's habits: a whole header in 10 s (HAProxy's
   * usual "timeout http-request"; its keep-alive wait falls back to it),
   * idle keep-alive connections closed oldest first past a cap */
  c->max_conns = 1024;
  c->max_per_client = 64;
  c->max_idle = 256;
  c->header_timeout = 10;
  c->max_result_bytes = 64.0 * 1024 * 1024;
  c->max_study_bytes = 512.0 * 1024 * 1024;
  c->max_study_wall = 600;
  c->cache_bytes = (size_t)256 << 20;
  c->max_attempts = 3;
  c->lease_s = 10;
  c->keep_grace = 60;
}

/* Adds the CORS headers when the request's Origin is the allowed one. */
static void add_cors(cd_req *rq, struct MHD_Response *r) {
  const char *allowed = rq->srv->cfg.cors;
  if (!allowed) return;
  const char *origin = MHD_lookup_connection_value(rq->conn, MHD_HEADER_KIND, "Origin");
  if (!origin) return;
  if (strcmp(allowed, "*") != 0 && strcmp(allowed, origin) != 0) return;
  MHD_add_response_header(r, "Access-Control-Allow-Origin", strcmp(allowed, "*") ? origin : "*");
  MHD_add_response_header(r, "Vary", "Origin");
  MHD_add_response_header(r, "Access-Control-Expose-Headers", "Location, Retry-After, ETag");
}

/* Queues r with the headers every response carries, then releases it. */
enum MHD_Result cd_http_send(cd_req *rq, int status, struct MHD_Response *r) {
  if (!r) return MHD_NO;
  MHD_add_response_header(r, "X-Content-Type-Options", "nosniff");
  if (rq->location[0]) MHD_add_response_header(r, MHD_HTTP_HEADER_LOCATION, rq->location);
  /* nothing after this request is read: MHD closes once it is sent */
  if (rq->close) MHD_add_response_header(r, MHD_HTTP_HEADER_CONNECTION, "close");
  add_cors(rq, r);
  enum MHD_Result ret = MHD_queue_response(rq->conn, (unsigned)status, r);
  MHD_destroy_response(r);
  rq->answered = 1;
  rq->status = status;
  return ret;
}

/* Queues malloc'd text that MHD frees; API answers are never cached. */
enum MHD_Result cd_http_owned(cd_req *rq, int status, const char *type, char *text, size_t len) {
  if (!text) return cd_http_problem(rq, 500, "out-of-memory", "Out of memory", NULL, NULL, NULL);
  struct MHD_Response *r = MHD_create_response_from_buffer(len, text, MHD_RESPMEM_MUST_FREE);
  if (!r) {
    free(text);
    return MHD_NO;
  }
  MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, type);
  MHD_add_response_header(r, MHD_HTTP_HEADER_CACHE_CONTROL, "no-store");
  return cd_http_send(rq, status, r);
}

/* Queues a problem document; 405 gets Allow, 503 Retry-After, 401
 * WWW-Authenticate. */
enum MHD_Result cd_http_problem(cd_req *rq, int status, const char *slug, const char *title,
                                const char *detail, const cd_errors *errs, const char *extra) {
  static const char oom[] = "{\"type\":\"urn:cranedyn:problem:out-of-memory\",\"title\":\"Out of "
                            "memory\",\"status\":503}";
  /* running out of memory is the server's trouble, not the client's: 503
   * with Retry-After, counted, and /health says degraded for a while */
  if (slug && !strcmp(slug, "out-of-memory")) {
    status = 503;
    cd_metrics_oom(rq->srv->metrics, 0);
  }
  size_t len = 0;
  char *s = cd_problem_json(status, slug, title, detail, errs, extra, &len);
  struct MHD_Response *r;
  if (s) {
    r = MHD_create_response_from_buffer(len, s, MHD_RESPMEM_MUST_FREE);
    if (!r) free(s);
  } else {
    status = 503;
    cd_metrics_oom(rq->srv->metrics, 0);
    r = MHD_create_response_from_buffer(sizeof oom - 1, (void *)oom, MHD_RESPMEM_PERSISTENT);
  }
  if (!r) return MHD_NO;
  MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, "application/problem+json");
  MHD_add_response_header(r, MHD_HTTP_HEADER_CACHE_CONTROL, "no-store");
  if (status == 405 && rq->route)
    MHD_add_response_header(r, MHD_HTTP_HEADER_ALLOW, cd_http_allow(rq->route->methods));
  if (status == 503) MHD_add_response_header(r, MHD_HTTP_HEADER_RETRY_AFTER, "1");
  if (status == 401)
    MHD_add_response_header(r, MHD_HTTP_HEADER_WWW_AUTHENTICATE, "Bearer realm=\"cranedyn\"");
  return cd_http_send(rq, status, r);
}

/* Waiter hook: resumes the suspended connection (any thread). */
static void wake(cd_waiter *w) {
  cd_req *rq = (cd_req *)w;
  atomic_fetch_sub(&rq->srv->suspended, 1);
  MHD_resume_connection(rq->conn);
}

/* Suspends rq until s changes; s->mu is held so that no wake-up is lost. */
void cd_http_wait(cd_req *rq, cd_sim *s) {
  rq->w.wake = wake;
  atomic_fetch_add(&rq->srv->suspended, 1);
  cd_sim_wait_locked(s, &rq->w);
  cd_sim_ref(s);
  if (rq->waited) cd_sim_unref(rq->waited); /* not reached: cleared when it runs again */
  rq->waited = s;
  MHD_suspend_connection(rq->conn);
}

/* Runs again after a wait: the 410 if the entry it waited on left the
 * store meanwhile (the handler is not called: it would wait again on a job
 * that no process follows any more). Returns 1 when answered. */
static int resumed_gone(cd_req *rq, enum MHD_Result *ret) {
  cd_sim *s = rq->waited;
  if (!s) return 0;
  rq->waited = NULL;
  const int gone = cd_http_answer_gone(rq, s, ret);
  cd_sim_unref(s);
  return gone;
}

/* Method bit of an HTTP method name, 0 for the others. */
static unsigned method_bit(const char *m) {
  if (!strcmp(m, "GET")) return CD_M_GET;
  if (!strcmp(m, "HEAD")) return CD_M_HEAD;
  if (!strcmp(m, "POST")) return CD_M_POST;
  if (!strcmp(m, "OPTIONS")) return CD_M_OPTIONS;
  return 0;
}

/* Constant-time comparison of the Authorization header with the token. */
static int authorized(cd_req *rq) {
  const char *tok = rq->srv->cfg.token;
  if (!tok || !rq->route->auth) return 1;
  const char *h =
      MHD_lookup_connection_value(rq->conn, MHD_HEADER_KIND, MHD_HTTP_HEADER_AUTHORIZATION);
  if (!h || strncasecmp(h, "Bearer ", 7) != 0) return 0;
  h += 7;
  size_t a = strlen(h), b = strlen(tok);
  unsigned char diff = (unsigned char)(a != b);
  for (size_t i = 0; i < a && i < b; i++) diff |= (unsigned char)(h[i] ^ tok[i]);
  return diff == 0;
}

/* Is the Content-Type application/json (parameters allowed)? */
static int is_json_type(const char *ct) {
  if (!ct) return 0;
  while (*ct == ' ') ct++;
  size_t n = strlen("application/json");
  if (strncasecmp(ct, "application/json", n) != 0) return 0;
  return ct[n] == 0 || ct[n] == ';' || ct[n] == ' ';
}

/* Answers a preflight (or plain OPTIONS): 204 with Allow and CORS. */
static enum MHD_Result preflight(cd_req *rq) {
  struct MHD_Response *r = MHD_create_response_from_buffer(0, (void *)"", MHD_RESPMEM_PERSISTENT);
  if (!r) return MHD_NO;
  const char *allow = cd_http_allow(rq->route->methods);
  MHD_add_response_header(r, MHD_HTTP_HEADER_ALLOW, allow);
  if (rq->srv->cfg.cors) {
    MHD_add_response_header(r, "Access-Control-Allow-Methods", allow);
    MHD_add_response_header(r, "Access-Control-Allow-Headers", "Content-Type, Authorization");
    MHD_add_response_header(r, "Access-Control-Max-Age", "600");
  }
  return cd_http_send(rq, 204, r);
}

/* First call (headers only): route, method, auth, content type and the
 * early 413. Returns without a response to go on to the body. */
static enum MHD_Result first_call(cd_req *rq, const char *url, const char *method) {
  rq->route = cd_http_match(url, rq->par);
  rq->method = method_bit(method);
  if (!rq->route)
    return cd_http_problem(rq, 404, "not-found", "Not Found", "no such route", NULL, NULL);
  if (rq->method == CD_M_OPTIONS) return preflight(rq);
  if (!(rq->route->methods & rq->method)) {
    char d[96];
    snprintf(d, sizeof d, "%s is not allowed here", method);
    return cd_http_problem(rq, 405, "method-not-allowed", "Method Not Allowed", d, NULL, NULL);
  }
  if (!authorized(rq))
    return cd_http_problem(rq, 401, "unauthorized", "Unauthorized",
                           "a valid bearer token is required", NULL, NULL);
  if (rq->method == CD_M_POST) {
    const char *ct =
        MHD_lookup_connection_value(rq->conn, MHD_HEADER_KIND, MHD_HTTP_HEADER_CONTENT_TYPE);
    if (!is_json_type(ct))
      return cd_http_problem(rq, 415, "unsupported-media-type", "Unsupported Media Type",
                             "the body must be application/json", NULL, NULL);
    const char *cl =
        MHD_lookup_connection_value(rq->conn, MHD_HEADER_KIND, MHD_HTTP_HEADER_CONTENT_LENGTH);
    if (cl) {
      char *end;
      unsigned long long n = strtoull(cl, &end, 10);
      if (n > rq->srv->cfg.max_body) {
        char d[96];
        snprintf(d, sizeof d, "the body of %llu bytes exceeds --max-body %zu", n,
                 rq->srv->cfg.max_body);
        return cd_http_problem(rq, 413, "body-too-large", "Content Too Large", d, NULL, NULL);
      }
    }
  }
  return MHD_YES;
}

/* Appends a body chunk (NUL-terminated, grown as a cd_buf); past the cap,
 * or out of memory, it only counts. */
static void append(cd_req *rq, const char *data, size_t n) {
  if (rq->too_large || rq->len + n > rq->srv->cfg.max_body) {
    rq->too_large = 1;
    return;
  }
  cd_buf b = {rq->body, rq->len, rq->cap, 0};
  cd_buf_put(&b, data, n);
  rq->too_large = b.oom;
  rq->body = b.p, rq->len = b.n, rq->cap = b.cap;
}

/* MHD access handler: called for the headers, for each body chunk, for the
 * end of the body, and again after each resume. */
static enum MHD_Result handler(void *cls, struct MHD_Connection *conn, const char *url,
                               const char *method, const char *version, const char *upload_data,
                               size_t *upload_data_size, void **con_cls) {
  cd_server *srv = cls;
  cd_req *rq = *con_cls;
  if (!rq) {
    rq = calloc(1, sizeof *rq);
    if (!rq) return MHD_NO;
    rq->srv = srv;
    rq->conn = conn;
    rq->t0 = cd_clock_s();
    *con_cls = rq;
    atomic_fetch_add(&srv->active, 1);
    if (cd_guard_doomed(srv, conn)) return MHD_NO;
    cd_guard_headers_in(srv, conn);
    char why[160];
    int bad = cd_framing_check(conn, version, why, sizeof why);
    enum MHD_Result ret;
    if (bad) {
      rq->close = 1;
      cd_metrics_guard(srv->metrics, CD_GUARD_FRAMING);
      ret = cd_http_problem(rq, bad, bad == 501 ? "not-implemented" : "bad-framing",
                            bad == 501 ? "Not Implemented" : "Bad Request", why, NULL, NULL);
    } else {
      ret = first_call(rq, url, method);
    }
    if (rq->answered) cd_guard_body_in(srv, conn);
    return ret;
  }
  if (*upload_data_size) {
    /* a client that drips its body is cut off (slowloris) */
    if (cd_clock_s() - rq->t0 > srv->cfg.body_deadline) {
      cd_metrics_guard(srv->metrics, CD_GUARD_BODY_DEADLINE);
      return MHD_NO;
    }
    if (!rq->answered) append(rq, upload_data, *upload_data_size);
    *upload_data_size = 0;
    return MHD_YES;
  }
  if (rq->answered) return MHD_YES;
  if (!rq->body_in) {
    rq->body_in = 1;
    cd_guard_body_in(srv, conn);
  }
  if (rq->too_large) {
    char d[96];
    snprintf(d, sizeof d, "the body exceeds --max-body %zu", srv->cfg.max_body);
    return cd_http_problem(rq, 413, "body-too-large", "Content Too Large", d, NULL, NULL);
  }
  enum MHD_Result ret;
  if (resumed_gone(rq, &ret)) return ret;
  return cd_api_dispatch(rq);
}

/* Completion (also for aborted requests): metrics, references, memory. */
static void completed(void *cls, struct MHD_Connection *conn, void **con_cls,
                      enum MHD_RequestTerminationCode toe) {
  cd_server *srv = cls;
  cd_guard_request_done(srv, conn);
  cd_req *rq = *con_cls;
  if (!rq) return;
  *con_cls = NULL;
  for (int k = 0; k < 2; k++) cd_guard_unwatch(srv->guard, rq->watch[k]);
  cd_metrics_request(srv->metrics, rq->route ? rq->route->route : CD_ROUTE_NONE,
                     rq->answered ? rq->status
                                  : (toe == MHD_REQUEST_TERMINATED_COMPLETED_OK ? 0 : 499));
  if (rq->waited) { /* it waited on this one (rq->sim or another) */
    pthread_mutex_lock(&rq->waited->mu);
    cd_sim_unwait_locked(rq->waited, &rq->w);
    pthread_mutex_unlock(&rq->waited->mu);
    cd_sim_unref(rq->waited);
  }
  if (rq->sim) {
    CD_TRACE_SINCE(rq->t0, rq->sim->id, "request");
    pthread_mutex_lock(&rq->sim->mu);
    cd_sim_unwait_locked(rq->sim, &rq->w);
    pthread_mutex_unlock(&rq->sim->mu);
    cd_sim_unref(rq->sim);
  }
  free(rq->body);
  free(rq);
  atomic_fetch_sub(&srv->active, 1);
}

/* Value of a hex digit, -1 if it is none. */
static int hexval(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

/* Percent-decodes in place, as MHD's own unescaper does, except that %00
 * becomes 0x01: a NUL would silently cut the path short ("/%00/x" would be
 * "/"), while a control byte makes the path invalid (400 for files). */
static size_t unescape(void *cls, struct MHD_Connection *c, char *s) {
  (void)cls, (void)c;
  char *w = s;
  for (const char *r = s; *r; r++) {
    int hi, lo;
    if (r[0] == '%' && (hi = hexval(r[1])) >= 0 && (lo = hexval(r[2])) >= 0) {
      int v = hi * 16 + lo;
      *w++ = (char)(v ? v : 1);
      r += 2;
    } else {
      *w++ = *r;
    }
  }
  *w = 0;
  return (size_t)(w - s);
}

/* Raises the soft limit of open files so that max connections, MHD's
 * slack and the server's own files fit; returns the connections that fit. */
static int room_for_connections(int want) {
  struct rlimit rl;
  if (getrlimit(RLIMIT_NOFILE, &rl) != 0) return want;
  rlim_t need = (rlim_t)want + 256;
  if (rl.rlim_cur != RLIM_INFINITY && rl.rlim_cur < need) {
    rl.rlim_cur = rl.rlim_max == RLIM_INFINITY || rl.rlim_max > need ? need : rl.rlim_max;
    setrlimit(RLIMIT_NOFILE, &rl);
    getrlimit(RLIMIT_NOFILE, &rl);
  }
  if (rl.rlim_cur != RLIM_INFINITY && rl.rlim_cur < need)
    return rl.rlim_cur > 512 ? (int)(rl.rlim_cur - 256) : (int)(rl.rlim_cur / 2);
  return want;
}

/* Frees what cd_server_start built. */
static void destroy(cd_server *s) {
  cd_guard_stop(s->guard);
  if (s->daemon) MHD_stop_daemon(s->daemon);
  cd_guard_free(s->guard);
  cd_persist_quiesce(s->persist); /* no more feeding of the pool */
  cd_pool_free(s->pool);          /* the last jobs still write their ends */
  cd_persist_close(s->persist);
  cd_store_free(s->store);
  cd_store_free(s->studies);
  cd_metrics_free(s->metrics);
  free(s);
}

/* Socket address of bind:port, IPv4 or IPv6. */
static int make_addr(const char *bind, int port, struct sockaddr_storage *ss, int *v6) {
  memset(ss, 0, sizeof *ss);
  struct sockaddr_in *a4 = (struct sockaddr_in *)ss;
  struct sockaddr_in6 *a6 = (struct sockaddr_in6 *)ss;
  if (inet_pton(AF_INET, bind, &a4->sin_addr) == 1) {
    a4->sin_family = AF_INET;
    a4->sin_port = htons((unsigned short)port);
    *v6 = 0;
    return 0;
  }
  if (inet_pton(AF_INET6, bind, &a6->sin6_addr) == 1) {
    a6->sin6_family = AF_INET6;
    a6->sin6_port = htons((unsigned short)port);
    *v6 = 1;
    return 0;
  }
  return -1;
}

/* Starts pool, store and daemon. */
cd_server *cd_server_start(const cd_server_config *c, char *err, size_t errlen) {
  cd_server *s = calloc(1, sizeof *s);
  if (!s) {
    snprintf(err, errlen, "out of memory");
    return NULL;
  }
  s->cfg = *c;
  struct sockaddr_storage ss;
  int v6 = 0;
  if (make_addr(c->bind, c->port, &ss, &v6) != 0) {
    snprintf(err, errlen, "--bind %s is not an IPv4 or IPv6 address", c->bind);
    free(s);
    return NULL;
  }
  s->persist = cd_persist_open(c, err, errlen);
  if (!s->persist && err[0]) {
    free(s);
    return NULL;
  }
  cd_pool_opts po = {c->max_wall, 960, 720, s->persist};
  s->metrics = cd_metrics_new();
  s->cfg.max_conns = room_for_connections(c->max_conns);
  cd_guard_limits gl = {s->cfg.max_conns, c->max_per_client, c->max_idle, c->header_timeout,
                        c->body_deadline};
  s->guard = s->metrics ? cd_guard_new(&gl, s->metrics) : NULL;
  /* with the durable store the entries are only a cache: bounded in bytes */
  s->store = cd_store_new(s->persist ? 1 << 30 : c->store, c->cache_bytes);
  /* a study run keeps every variant's series: fewer of them are kept */
  s->studies = cd_store_new(c->store < 8 ? c->store : 8, c->cache_bytes);
  s->pool = s->metrics ? cd_pool_new(c->workers, c->queue, &po, s->metrics) : NULL;
  if (!s->metrics || !s->guard || !s->store || !s->studies || !s->pool) {
    snprintf(err, errlen, "cannot start the worker pool");
    destroy(s);
    return NULL;
  }
  if (s->persist &&
      cd_persist_attach(s->persist, s->pool, s->store, s->studies, s->metrics, err, errlen) != 0) {
    destroy(s);
    return NULL;
  }
  unsigned flags = MHD_USE_AUTO_INTERNAL_THREAD | MHD_ALLOW_SUSPEND_RESUME | MHD_USE_ERROR_LOG;
  if (v6) flags |= MHD_USE_IPv6;
  unsigned threads = c->http_threads > 1 ? (unsigned)c->http_threads : 1;
  /* MHD's own limit (split among its threads) stays above the guard's,
   * which refuses with a 503 and makes room by closing idle connections */
  unsigned mhd_limit = (unsigned)s->cfg.max_conns + 64u * threads;
  s->daemon = MHD_start_daemon(
      flags, (uint16_t)c->port, NULL, NULL, handler, s, MHD_OPTION_SOCK_ADDR,
      (struct sockaddr *)&ss, MHD_OPTION_THREAD_POOL_SIZE, threads, MHD_OPTION_CONNECTION_TIMEOUT,
      (unsigned)c->conn_timeout, MHD_OPTION_CONNECTION_LIMIT, mhd_limit,
      MHD_OPTION_NOTIFY_COMPLETED, completed, s, MHD_OPTION_NOTIFY_CONNECTION, cd_guard_notify, s,
      MHD_OPTION_UNESCAPE_CALLBACK, unescape, NULL, MHD_OPTION_END);
  if (!s->daemon) {
    snprintf(err, errlen, "cannot listen on %s:%d", c->bind, c->port);
    destroy(s);
    return NULL;
  }
  const union MHD_DaemonInfo *di = MHD_get_daemon_info(s->daemon, MHD_DAEMON_INFO_BIND_PORT);
  s->port = di ? di->port : c->port;
  return s;
}

/* Port the daemon listens on. */
int cd_server_port(cd_server *s) { return s->port; }

/* Stops accepting, finishes every accepted job, lets the answers go out
 * (up to grace_s), then frees everything. */
long cd_server_stop(cd_server *s, double grace_s, long *finished) {
  /* the quiesced listening socket is closed only after MHD_stop_daemon:
   * MHD's thread takes it out of its epoll set lazily, and a number
   * closed before that and reused (a database reconnecting meanwhile)
   * makes that removal fail, which libmicrohttpd 0.9.75 answers with an
   * abort ("Failed to remove listen FD from epoll set"); shutdown(2)
   * stops the kernel taking new connections at once (they are refused)
   * while the number stays ours */
  MHD_socket ls = MHD_quiesce_daemon(s->daemon);
  if (ls != MHD_INVALID_SOCKET) shutdown(ls, SHUT_RDWR);
  cd_pool_drain(s->pool);
  long fin = 0, acc = cd_pool_accepted(s->pool, &fin);
  double t0 = cd_clock_s();
  while (atomic_load(&s->active) > 0 && cd_clock_s() - t0 < grace_s) usleep(5000);
  /* no request can still be suspended: every job has ended and woken its
   * waiters, and a closed pool refuses new ones */
  if (finished) *finished = fin;
  destroy(s);
  if (ls != MHD_INVALID_SOCKET) close(ls);
  return acc;
}
