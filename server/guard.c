/* Connection guard: per-client (IPv4 address, IPv6 /64) and global
 * connection limits, absolute deadlines for a request's header and body,
 * and a cap on idle keep-alive connections (the oldest is closed first).
 *
 * libmicrohttpd 0.9.75 has an inactivity timer only (each byte restarts
 * it) and a per-address limit that sees whole IPv6 addresses, so the guard
 * keeps its own record of every connection: made when MHD reports the
 * connection started, updated by the request life cycle (header in, body
 * in, answered), dropped when MHD reports it closed. A connection over a
 * limit or past a deadline is shut down (shutdown(2), never close(2): the
 * descriptor stays MHD's, which sees the end of the stream and cleans up).
 * MHD calls the closed notification before it closes the descriptor, and
 * both run under the guard's lock, so a shutdown never hits a reused one.
 */
#include "http_internal.h"

#include <netinet/in.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>

typedef enum { PH_WAIT, PH_BODY, PH_BUSY } phase;

typedef struct conn_rec {
  struct conn_rec *prev, *next;
  int fd;
  unsigned char key[17]; /* family byte + address (IPv6: /64 prefix) */
  phase ph;
  double since; /* s, monotonic, start of the phase */
  long served;  /* requests answered on this connection */
  int doomed;   /* shut down by the guard */
} conn_rec;

/* An entry whose waiters are woken at a deadline (their job's --max-wall). */
typedef struct watch {
  struct watch *next;
  cd_sim *sim; /* referenced */
  double at;
} watch;

struct cd_guard {
  watch *watches;
  pthread_mutex_t mu;
  pthread_cond_t cv;
  conn_rec *head, *tail; /* oldest first */
  int count, idle;
  int stop;
  pthread_t sweeper;
  int have_sweeper;
  cd_guard_limits lim;
  cd_metrics *metrics;
};

/* Key of a client address: IPv4 whole, IPv6 by its /64 prefix, IPv4
 * mapped into IPv6 as the IPv4 address. */
void cd_guard_client_key(const struct sockaddr *sa, unsigned char key[17]) {
  memset(key, 0, 17);
  if (!sa) return;
  if (sa->sa_family == AF_INET) {
    const struct sockaddr_in *a = (const struct sockaddr_in *)sa;
    key[0] = 4;
    memcpy(key + 1, &a->sin_addr, 4);
  } else if (sa->sa_family == AF_INET6) {
    const struct sockaddr_in6 *a = (const struct sockaddr_in6 *)sa;
    const unsigned char *b = a->sin6_addr.s6_addr;
    static const unsigned char mapped[12] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0xff, 0xff};
    if (memcmp(b, mapped, 12) == 0) {
      key[0] = 4;
      memcpy(key + 1, b + 12, 4);
    } else {
      key[0] = 6;
      memcpy(key + 1, b, 8);
    }
  }
}

/* Is the record an idle keep-alive connection (answered before, waiting)? */
static int is_idle(const conn_rec *r) { return r->ph == PH_WAIT && r->served > 0 && !r->doomed; }

/* Shuts r down (lock held); MHD then sees the end of the stream. */
static void doom_locked(cd_guard *g, conn_rec *r) {
  if (r->doomed) return;
  if (is_idle(r)) g->idle--;
  r->doomed = 1;
  shutdown(r->fd, SHUT_RDWR);
}

/* Closes the oldest idle keep-alive connection (lock held); 0 if none. */
static int evict_idle_locked(cd_guard *g) {
  for (conn_rec *r = g->head; r; r = r->next)
    if (is_idle(r)) {
      doom_locked(g, r);
      cd_metrics_guard(g->metrics, CD_GUARD_IDLE_EVICTED);
      return 1;
    }
  return 0;
}

/* Refuses a new connection: a short 503 (best effort, the socket is new
 * and its buffer empty), then shutdown. */
static void refuse(int fd, const char *why) {
  char msg[256];
  size_t n = (size_t)snprintf(msg, sizeof msg,
                              "HTTP/1.1 503 Service Unavailable\r\nConnection: close\r\n"
                              "Retry-After: 1\r\nContent-Type: text/plain\r\nContent-Length: %zu"
                              "\r\n\r\n%s\n",
                              strlen(why) + 1, why);
  if (n < sizeof msg) (void)send(fd, msg, n, MSG_DONTWAIT | MSG_NOSIGNAL);
  shutdown(fd, SHUT_RDWR);
}

/* MHD connection notification: records and limits new connections,
 * forgets closed ones. */
void cd_guard_notify(void *cls, struct MHD_Connection *c, void **socket_context,
                     enum MHD_ConnectionNotificationCode toe) {
  cd_server *srv = cls;
  cd_guard *g = srv->guard;
  if (toe == MHD_CONNECTION_NOTIFY_CLOSED) {
    conn_rec *r = *socket_context;
    if (!r) return;
    pthread_mutex_lock(&g->mu);
    if (is_idle(r)) g->idle--;
    if (r->prev)
      r->prev->next = r->next;
    else
      g->head = r->next;
    if (r->next)
      r->next->prev = r->prev;
    else
      g->tail = r->prev;
    g->count--;
    pthread_mutex_unlock(&g->mu);
    free(r);
    *socket_context = NULL;
    return;
  }
  const union MHD_ConnectionInfo *fi =
      MHD_get_connection_info(c, MHD_CONNECTION_INFO_CONNECTION_FD);
  const union MHD_ConnectionInfo *ai =
      MHD_get_connection_info(c, MHD_CONNECTION_INFO_CLIENT_ADDRESS);
  conn_rec *r = calloc(1, sizeof *r);
  if (!r || !fi) {
    free(r);
    if (fi) refuse(fi->connect_fd, "out of memory");
    return;
  }
  r->fd = fi->connect_fd;
  cd_guard_client_key(ai ? ai->client_addr : NULL, r->key);
  r->ph = PH_WAIT;
  r->since = cd_clock_s();
  const char *why = NULL;
  pthread_mutex_lock(&g->mu);
  int same = 0;
  for (conn_rec *o = g->head; o; o = o->next)
    if (!o->doomed && memcmp(o->key, r->key, sizeof r->key) == 0) same++;
  if (g->lim.per_client > 0 && same >= g->lim.per_client) {
    why = "too many connections from this client";
    cd_metrics_guard(g->metrics, CD_GUARD_PER_CLIENT);
  } else {
    /* room for the newcomer: the oldest idle ones go first */
    int live = g->count; /* doomed ones are on their way out */
    for (conn_rec *o = g->head; o; o = o->next) live -= o->doomed;
    while (g->lim.max_idle > 0 && g->idle >= g->lim.max_idle && evict_idle_locked(g)) live--;
    while (g->lim.max_conns > 0 && live >= g->lim.max_conns && evict_idle_locked(g)) live--;
    if (g->lim.max_conns > 0 && live >= g->lim.max_conns) {
      why = "the server has too many connections";
      cd_metrics_guard(g->metrics, CD_GUARD_GLOBAL);
    }
  }
  r->next = NULL;
  r->prev = g->tail;
  if (g->tail)
    g->tail->next = r;
  else
    g->head = r;
  g->tail = r;
  g->count++;
  if (why) {
    r->doomed = 1;
    refuse(r->fd, why);
  }
  pthread_mutex_unlock(&g->mu);
  *socket_context = r;
}

/* The record of a connection (the socket context), or NULL. */
static conn_rec *rec_of(struct MHD_Connection *c) {
  const union MHD_ConnectionInfo *i =
      MHD_get_connection_info(c, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
  return i ? i->socket_context : NULL;
}

/* Moves the connection's record to phase p. */
static void set_phase(cd_server *srv, struct MHD_Connection *c, phase p, int answered) {
  cd_guard *g = srv->guard;
  conn_rec *r = rec_of(c);
  if (!r) return;
  pthread_mutex_lock(&g->mu);
  if (is_idle(r)) g->idle--;
  r->ph = p;
  r->since = cd_clock_s();
  r->served += answered;
  if (is_idle(r)) g->idle++;
  pthread_mutex_unlock(&g->mu);
}

void cd_guard_headers_in(cd_server *srv, struct MHD_Connection *c) {
  set_phase(srv, c, PH_BODY, 0);
}

void cd_guard_body_in(cd_server *srv, struct MHD_Connection *c) { set_phase(srv, c, PH_BUSY, 0); }

void cd_guard_request_done(cd_server *srv, struct MHD_Connection *c) {
  set_phase(srv, c, PH_WAIT, 1);
}

/* Was the connection refused or cut off by the guard? */
int cd_guard_doomed(cd_server *srv, struct MHD_Connection *c) {
  conn_rec *r = rec_of(c);
  if (!r) return 0;
  pthread_mutex_lock(&srv->guard->mu);
  int d = r->doomed;
  pthread_mutex_unlock(&srv->guard->mu);
  return d;
}

/* Wakes s's waiters at time at (monotonic s): a request suspended on a job
 * answers its limit then even if the job goes on. */
struct watch *cd_guard_watch(cd_guard *g, cd_sim *s, double at) {
  watch *w = malloc(sizeof *w);
  if (!w) return NULL; /* the request then waits for its job's end */
  cd_sim_ref(s);
  w->sim = s;
  w->at = at;
  pthread_mutex_lock(&g->mu);
  w->next = g->watches;
  g->watches = w;
  pthread_mutex_unlock(&g->mu);
  return w;
}

/* Drops a watch that has not fired (its request is complete): whoever
 * takes it off the list frees it. */
void cd_guard_unwatch(cd_guard *g, struct watch *w) {
  if (!w) return;
  int found = 0;
  pthread_mutex_lock(&g->mu);
  for (watch **p = &g->watches; *p; p = &(*p)->next)
    if (*p == w) {
      *p = w->next;
      found = 1;
      break;
    }
  pthread_mutex_unlock(&g->mu);
  if (!found) return;
  cd_sim_unref(w->sim);
  free(w);
}

/* Takes the watches that are due (all when stopping) off the list (lock
 * held); the caller wakes and frees them without the lock. */
static watch *due_locked(cd_guard *g, double now) {
  watch *due = NULL;
  for (watch **p = &g->watches; *p;) {
    watch *w = *p;
    if (g->stop || now >= w->at) {
      *p = w->next;
      w->next = due;
      due = w;
    } else {
      p = &w->next;
    }
  }
  return due;
}

static void fire(watch *w) {
  while (w) {
    watch *n = w->next;
    cd_sim_notify(w->sim);
    cd_sim_unref(w->sim);
    free(w);
    w = n;
  }
}

/* Sweeper: every 100 ms, shuts down connections past their deadline and
 * wakes the requests whose job is past its wall time. */
static void *sweeper(void *arg) {
  cd_guard *g = arg;
  pthread_mutex_lock(&g->mu);
  while (!g->stop) {
    watch *due = due_locked(g, cd_clock_s());
    if (due) {
      pthread_mutex_unlock(&g->mu);
      fire(due);
      pthread_mutex_lock(&g->mu);
    }
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    ts.tv_nsec += 100000000L;
    if (ts.tv_nsec >= 1000000000L) {
      ts.tv_sec++;
      ts.tv_nsec -= 1000000000L;
    }
    pthread_cond_timedwait(&g->cv, &g->mu, &ts);
    double now = cd_clock_s();
    for (conn_rec *r = g->head; r; r = r->next) {
      if (r->doomed) continue;
      if (r->ph == PH_WAIT && g->lim.header_s > 0 && now - r->since > g->lim.header_s) {
        cd_metrics_guard(g->metrics, r->served ? CD_GUARD_KEEPALIVE : CD_GUARD_HEADER_DEADLINE);
        doom_locked(g, r);
      } else if (r->ph == PH_BODY && g->lim.body_s > 0 && now - r->since > g->lim.body_s) {
        cd_metrics_guard(g->metrics, CD_GUARD_BODY_DEADLINE);
        doom_locked(g, r);
      }
    }
  }
  watch *rest = due_locked(g, 0);
  pthread_mutex_unlock(&g->mu);
  fire(rest);
  return NULL;
}

cd_guard *cd_guard_new(const cd_guard_limits *lim, cd_metrics *m) {
  cd_guard *g = calloc(1, sizeof *g);
  if (!g) return NULL;
  g->lim = *lim;
  g->metrics = m;
  pthread_mutex_init(&g->mu, NULL);
  pthread_cond_init(&g->cv, NULL);
  if (pthread_create(&g->sweeper, NULL, sweeper, g) != 0) {
    cd_guard_free(g);
    return NULL;
  }
  g->have_sweeper = 1;
  return g;
}

/* Stops the sweeper; the records left are freed by MHD's closed
 * notifications (the daemon is stopped after this). */
void cd_guard_stop(cd_guard *g) {
  if (!g || !g->have_sweeper) return;
  pthread_mutex_lock(&g->mu);
  g->stop = 1;
  pthread_cond_signal(&g->cv);
  pthread_mutex_unlock(&g->mu);
  pthread_join(g->sweeper, NULL);
  g->have_sweeper = 0;
}

void cd_guard_free(cd_guard *g) {
  if (!g) return;
  cd_guard_stop(g);
  /* watches a request set after the sweeper stopped (the daemon is gone
   * now: nobody waits on them) */
  watch *w = g->watches;
  g->watches = NULL;
  while (w) {
    watch *n = w->next;
    cd_sim_unref(w->sim);
    free(w);
    w = n;
  }
  while (g->head) {
    conn_rec *n = g->head->next;
    free(g->head);
    g->head = n;
  }
  pthread_cond_destroy(&g->cv);
  pthread_mutex_destroy(&g->mu);
  free(g);
}
