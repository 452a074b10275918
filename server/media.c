/* The video routes: the manoeuvre as H.264 MP4 or VP9 WebM
 * (GET /api/v1/simulations/{id}/animation.mp4|.webm), the looping clip
 * of a mode (GET /api/v1/simulations/{id}/modes/{k}.mp4|.webm), and the
 * animated 3D scene as glTF binary (GET .../scene.glb?exaggerate=K). Options
 * come in the query (cd_video_opt: fps, size, view, azimuth, elevation,
 * distance, speed, exaggerate, forces, trail). A video is drawn once per
 * set of options by a worker, with progress (frames done / frames), and
 * kept in the entry like the pictures; the job stops at the server's
 * --max-wall. ?async=1 answers 202 with the progress until it is there. */
#include "http_internal.h"

#include <cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define API "/api/v1"

/* Videos kept per entry (each set of options is one): beyond that a new
 * set is refused (503) rather than a kept one dropped while it is sent. */
enum { MAX_VIDEOS = 16, RUN_VIDEO = -1, SCENE_GLB = -2 };

typedef struct video {
  char key[256]; /* kind, format and the resolved options */
  char url[320]; /* path and query as asked first (for the status) */
  cd_video_opts o;
  int mode; /* RUN_VIDEO, SCENE_GLB, or k >= 0: clip of mode k */
  unsigned char *buf;
  size_t len;
  int pending, failed, limit; /* (mu) */
  atomic_int done, total;     /* frames */
  double t0;                  /* s, when the job began */
  double max_wall;
  struct video *next;
} video;

typedef struct {
  video *list; /* (mu) newest first */
  int n;
} media;

/* Frees the videos of an entry (its media). */
static void media_free(void *p) {
  media *md = p;
  for (video *v = md->list; v;) {
    video *next = v->next;
    free(v->buf);
    free(v);
    v = next;
  }
  free(md);
}

/* The entry's videos, made on first use (caller holds s->mu); NULL: no memory. */
static media *media_of(cd_sim *s) {
  if (!s->media) {
    s->media = calloc(1, sizeof(media));
    if (s->media) s->media_free = media_free;
  }
  return s->media;
}

typedef struct {
  cd_video_opts *o;
  cd_errors *errs;
  int glb; /* scene.glb: exaggerate only */
} opt_ctx;

/* Query keys that are not video options. */
static int not_an_option(const char *key) { return !strcmp(key, "async"); }

/* MHD iterator: each query argument as a video option. */
static enum MHD_Result one_opt(void *cls, enum MHD_ValueKind kind, const char *key,
                               const char *value) {
  (void)kind;
  opt_ctx *c = cls;
  char err[200], path[96];
  if (not_an_option(key)) return MHD_YES;
  snprintf(path, sizeof path, "query.%.80s", key);
  if (c->glb && strcmp(key, "exaggerate") != 0) {
    cd_errors_add(c->errs, path, "unknown option (scene.glb takes exaggerate)");
    return MHD_YES;
  }
  int rc = cd_video_opt(c->o, key, value, err, sizeof err);
  if (rc == -1)
    cd_errors_add(c->errs, path,
                  "unknown option (fps, size, view, azimuth, elevation, distance, speed, "
                  "exaggerate, forces, trail)");
  else if (rc)
    cd_errors_add(c->errs, path, "%s", err);
  return MHD_YES;
}

/* The canonical query of resolved options: equal videos share it (and
 * the entry keeps one of them). */
static void video_query(const cd_video_opts *o, char *q, size_t n) {
  char view[96];
  if (o->camera)
    snprintf(view, sizeof view, "%.17g,%.17g,%.17g", o->azimuth, o->elevation, o->distance);
  else if (o->distance > 0)
    snprintf(view, sizeof view, "%s&distance=%.17g", o->view ? o->view : "iso", o->distance);
  else
    snprintf(view, sizeof view, "%s", o->view ? o->view : "iso");
  snprintf(q, n, "fps=%d&size=%dx%d&view=%s&speed=%.17g&exaggerate=%.17g&forces=%d&trail=%d",
           o->fps, o->width, o->height, view, o->speed, o->exaggerate, o->forces, o->trail);
}

/* FNV-1a of a text (the ETag of a video). */
static unsigned long fnv(const char *t) {
  unsigned long h = 2166136261u;
  for (; *t; t++) h = ((h ^ (unsigned char)*t) * 16777619u) & 0xffffffffu;
  return h;
}

typedef struct {
  cd_sim *s;
  video *v;
  cd_metrics *metrics;
} video_arg;

/* Progress hook: counts frames; stops at the wall-time limit. */
static int on_frame(void *ctx, int done, int total) {
  video *v = ctx;
  atomic_store(&v->done, done);
  atomic_store(&v->total, total);
  return v->max_wall > 0 && cd_clock_s() - v->t0 > v->max_wall;
}

/* Job: draws and encodes the video with the worker's renderer. */
static void video_job(void *arg, cd_renderer **r, const int size[2]) {
  (void)size;
  video_arg *a = arg;
  cd_sim *s = a->s;
  video *v = a->v;
  v->t0 = cd_clock_s();
  if (!*r && v->mode != SCENE_GLB) *r = cd_render_new();
  unsigned char *out = NULL;
  size_t len = 0;
  int rc = CD_RENDER_EFAIL;
  cd_video_opts o = v->o;
  o.progress = on_frame;
  o.ctx = v;
  if (cd_sim_need_result(s, 0) != 0) { /* loaded from the durable store without its series */
    rc = CD_RENDER_EFAIL;
  } else if (v->mode == SCENE_GLB) { /* no GL needed */
    rc = cd_render_gltf(s->model, &s->res, o.exaggerate, &out, &len);
  } else if (*r && v->mode == RUN_VIDEO) {
    rc = cd_render_video(*r, s->model, &s->res, &o, &out, &len);
  } else if (*r) {
    double *full = malloc(sizeof(double) * (size_t)cd_model_nfull(s->model)), freq = 0;
    const double *shapes = NULL;
    const int *coord = NULL;
    int nfree = 0;
    if (full && cd_api_modes_kept(s, &nfree, &freq, v->mode, &shapes, &coord) == 0 &&
        cd_render_mode_shape_full(s->model, nfree, shapes, coord, v->mode, full) == 0)
      rc = cd_render_mode_video(*r, s->model, s->res.q, full, freq, v->mode, &o, &out, &len);
    free(full);
  }
  pthread_mutex_lock(&s->mu);
  if (rc == 0 && out) {
    v->buf = out;
    v->len = len;
  } else {
    free(out);
    v->failed = 1;
    v->limit = rc == CD_RENDER_ESTOP;
  }
  v->pending = 0;
  pthread_mutex_unlock(&s->mu);
  cd_metrics_work(a->metrics, CD_WORK_VIDEO, cd_clock_s() - v->t0);
  cd_sim_notify(s);
  cd_sim_unref(s);
  free(a);
}

/* The 202 of a video being drawn: its progress. */
static enum MHD_Result progress_doc(cd_req *rq, cd_sim *s, video *v) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "id", s->id);
  cJSON_AddStringToObject(o, "status", "running");
  cJSON_AddNumberToObject(o, "frames_done", atomic_load(&v->done));
  cJSON_AddNumberToObject(o, "frames", atomic_load(&v->total));
  cJSON_AddStringToObject(o, "url", v->url);
  return cd_http_json(rq, 202, o);
}

/* A single byte range of a len-byte body from a Range header: 1 with
 * [*a, *b] (inclusive), 0 when absent or not one "bytes=" range (the
 * whole body is sent then, as RFC 9110 allows), -1 when unsatisfiable. */
static int byte_range(const char *h, size_t len, size_t *a, size_t *b) {
  if (!h || strncmp(h, "bytes=", 6) != 0 || strchr(h, ',')) return 0;
  const char *p = h + 6;
  char *end;
  if (*p == '-') { /* the last N bytes */
    unsigned long long n = strtoull(p + 1, &end, 10);
    if (*end || end == p + 1) return 0;
    if (n == 0 || len == 0) return -1;
    *a = n >= len ? 0 : len - (size_t)n;
    *b = len - 1;
    return 1;
  }
  unsigned long long x = strtoull(p, &end, 10), y = len ? len - 1 : 0;
  if (end == p || *end != '-') return 0;
  if (end[1]) {
    char *e2;
    y = strtoull(end + 1, &e2, 10);
    if (*e2 || y < x) return 0;
  }
  if (x >= len) return -1;
  *a = (size_t)x;
  *b = y >= len ? len - 1 : (size_t)y;
  return 1;
}

/* Sends kept bytes whole (200) or the one range asked for (206; 416 when
 * it lies beyond them), with Accept-Ranges. */
static enum MHD_Result send_ranged(cd_req *rq, cd_sim *s, const unsigned char *buf, size_t len,
                                   const char *type, const char *etag) {
  size_t a = 0, b = 0;
  char cr[96];
  int r = byte_range(MHD_lookup_connection_value(rq->conn, MHD_HEADER_KIND, MHD_HTTP_HEADER_RANGE),
                     len, &a, &b);
  if (r < 0) {
    snprintf(cr, sizeof cr, "bytes */%zu", len);
    return cd_http_problem(rq, 416, "range-not-satisfiable", "Range Not Satisfiable",
                           "the range lies beyond the video's bytes", NULL, NULL);
  }
  snprintf(cr, sizeof cr, "bytes %zu-%zu/%zu", a, b, len);
  return cd_http_send_kept(
      rq, r ? 206 : 200, s, buf + a, r ? b - a + 1 : len, type,
      (const char *const[]){MHD_HTTP_HEADER_CACHE_CONTROL, "private, max-age=3600",
                            MHD_HTTP_HEADER_ETAG, etag, "Accept-Ranges", "bytes",
                            r ? MHD_HTTP_HEADER_CONTENT_RANGE : NULL, cr, NULL});
}

/* Serves the video of rq->sim for the options of the query, drawing it
 * first (RUN_VIDEO, SCENE_GLB: the 3D scene, or the clip of mode `mode`). */
static enum MHD_Result serve(cd_req *rq, int mode, int webm) {
  cd_sim *s = rq->sim;
  cd_video_opts o = {0};
  cd_errors errs;
  cd_errors_init(&errs);
  opt_ctx c = {&o, &errs, mode == SCENE_GLB};
  MHD_get_connection_values(rq->conn, MHD_GET_ARGUMENT_KIND, one_opt, &c);
  o.webm = webm;
  /* frames from the run's time span (the samples' times may not be loaded) */
  cd_result span = {0};
  double tt[2] = {0, s->spec.t_end};
  span.n = 2, span.t = tt;
  int nf = mode == RUN_VIDEO   ? cd_video_frame_count(&span, &o)
           : mode == SCENE_GLB ? 1
                               : cd_video_mode_frame_count(&o);
  if (errs.n == 0 && nf < 1)
    cd_errors_add(&errs, "query",
                  "the video would have more than 20000 frames (lower fps or raise speed)");
  if (errs.n) {
    char d[96];
    snprintf(d, sizeof d, "%d video option%s broken", errs.n, errs.n == 1 ? " is" : "s are");
    enum MHD_Result ret = cd_http_problem(rq, 400, "bad-option", "Bad Option", d, &errs, NULL);
    cd_errors_free(&errs);
    return ret;
  }
  cd_errors_free(&errs);
  /* defaults filled in, so that equal videos share one key */
  if (!o.width) o.width = 960, o.height = 720;
  if (!o.fps) o.fps = 25;
  if (o.speed == 0) o.speed = 1;
  if (o.exaggerate == 0) o.exaggerate = 1;
  char query[200], key[256];
  video_query(&o, query, sizeof query);
  if (mode == SCENE_GLB) snprintf(query, sizeof query, "exaggerate=%.17g", o.exaggerate);
  const char *ext = mode == SCENE_GLB ? "glb" : webm ? "webm" : "mp4";
  snprintf(key, sizeof key, "%d|%s|%s", mode, ext, query);
  int async = cd_http_flag(rq, "async");
  pthread_mutex_lock(&s->mu);
  media *md = media_of(s);
  video *v = md ? md->list : NULL;
  while (v && strcmp(v->key, key) != 0) v = v->next;
  if (!md || (!v && md->n >= MAX_VIDEOS)) {
    pthread_mutex_unlock(&s->mu);
    return cd_http_problem(rq, 503, "busy", "Service Unavailable",
                           md ? "this run keeps 16 videos already (other options): the store "
                                "drops them with the run"
                              : "out of memory",
                           NULL, NULL);
  }
  if (!v) {
    v = calloc(1, sizeof *v);
    if (!v) {
      pthread_mutex_unlock(&s->mu);
      return cd_http_problem(rq, 500, "out-of-memory", "Out of memory", NULL, NULL, NULL);
    }
    snprintf(v->key, sizeof v->key, "%s", key);
    v->o = o;
    v->mode = mode;
    v->max_wall = rq->srv->cfg.max_wall;
    atomic_store(&v->total, nf);
    if (mode == SCENE_GLB)
      snprintf(v->url, sizeof v->url, API "/simulations/%s/scene.glb?%s", s->id, query);
    else if (mode == RUN_VIDEO)
      snprintf(v->url, sizeof v->url, API "/simulations/%s/animation.%s?%s", s->id, ext, query);
    else
      snprintf(v->url, sizeof v->url, API "/simulations/%s/modes/%d.%s?%s", s->id, mode + 1, ext,
               query);
    v->next = md->list;
    md->list = v;
    md->n++;
  }
  char etag[80];
  snprintf(etag, sizeof etag, "\"%.16s-v%08lx\"", s->id, fnv(key));
  for (;;) {
    if (v->buf) {
      pthread_mutex_unlock(&s->mu);
      return send_ranged(rq, s, v->buf, v->len,
                         mode == SCENE_GLB ? "model/gltf-binary"
                         : webm            ? "video/webm"
                                           : "video/mp4",
                         etag);
    }
    if (v->failed) {
      pthread_mutex_unlock(&s->mu);
      if (v->limit) {
        char d[160];
        snprintf(d, sizeof d, "the video was stopped by the server's limit (--max-wall %g s)",
                 v->max_wall);
        return cd_http_problem(rq, 422, "limit-exceeded", "Limit Exceeded", d, NULL, NULL);
      }
      return cd_http_problem(rq, 500, "render-failed", "Render Failed",
                             "the renderer could not draw this video", NULL, NULL);
    }
    if (v->pending) {
      if (async) {
        pthread_mutex_unlock(&s->mu);
        return progress_doc(rq, s, v);
      }
      cd_http_wait(rq, s);
      pthread_mutex_unlock(&s->mu);
      return MHD_YES;
    }
    v->pending = 1;
    pthread_mutex_unlock(&s->mu);
    video_arg *a = malloc(sizeof *a);
    if (a) {
      *a = (video_arg){s, v, rq->srv->metrics};
      cd_sim_ref(s);
    }
    if (!a || cd_pool_call(rq->srv->pool, video_job, a) != 0) {
      if (a) cd_sim_unref(s);
      free(a);
      pthread_mutex_lock(&s->mu);
      v->pending = 0;
      pthread_mutex_unlock(&s->mu);
      cd_sim_notify(s);
      return cd_http_problem(rq, 503, "busy", "Service Unavailable",
                             "the job queue is full; retry later", NULL, NULL);
    }
    pthread_mutex_lock(&s->mu);
  }
}

/* Is the route's pattern the .webm one? */
static int is_webm(const cd_req *rq) {
  size_t n = strlen(rq->route->pattern);
  return n > 5 && !strcmp(rq->route->pattern + n - 5, ".webm");
}

/* GET /api/v1/simulations/{id}/animation.mp4 and .webm */
enum MHD_Result cd_api_animation(cd_req *rq) {
  enum MHD_Result ret;
  if (!cd_http_lookup(rq, rq->srv->store, "simulation", &ret)) return ret;
  if (!cd_http_ended_or_wait(rq, rq->sim)) return MHD_YES;
  if (rq->sim->samples == 0)
    return cd_http_problem(rq, 404, "not-found", "Not Found", "the run has no samples to draw",
                           NULL, NULL);
  return serve(rq, RUN_VIDEO, is_webm(rq));
}

/* GET /api/v1/simulations/{id}/scene.glb */
enum MHD_Result cd_api_scene(cd_req *rq) {
  enum MHD_Result ret;
  if (!cd_http_lookup(rq, rq->srv->store, "simulation", &ret)) return ret;
  if (!cd_http_ended_or_wait(rq, rq->sim)) return MHD_YES;
  if (rq->sim->samples == 0)
    return cd_http_problem(rq, 404, "not-found", "Not Found", "the run has no samples", NULL, NULL);
  return serve(rq, SCENE_GLB, 0);
}

/* GET /api/v1/simulations/{id}/modes/{k}.mp4 and .webm */
enum MHD_Result cd_api_mode_video(cd_req *rq) {
  enum MHD_Result ret;
  if (!cd_http_lookup(rq, rq->srv->store, "simulation", &ret)) return ret;
  if (!cd_http_ended_or_wait(rq, rq->sim)) return MHD_YES;
  int nfree = 0;
  int rc = cd_api_modes_wait(rq, &nfree, &ret);
  if (rc <= 0) return ret;
  int k = cd_api_mode_number(rq->par[1], nfree);
  if (k < 0)
    return cd_http_problem(rq, 404, "not-found", "Not Found",
                           "no mode with this number (1 = the lowest)", NULL, NULL);
  if (rq->sim->samples == 0)
    return cd_http_problem(rq, 404, "not-found", "Not Found",
                           "the run has no samples (the clip's pose is its first)", NULL, NULL);
  return serve(rq, k, is_webm(rq));
}

/* Adds "videos" (each kept or running video: url, frames done, frames,
 * state) to a status document of s. */
void cd_media_status(cd_sim *s, void *cjson) {
  cJSON *a = cJSON_CreateArray();
  pthread_mutex_lock(&s->mu);
  media *md = s->media;
  for (video *v = md ? md->list : NULL; v; v = v->next) {
    cJSON *e = cJSON_CreateObject();
    cJSON_AddStringToObject(e, "url", v->url);
    cJSON_AddStringToObject(e, "state",
                            v->buf       ? "done"
                            : v->failed  ? "failed"
                            : v->pending ? "running"
                                         : "queued");
    cJSON_AddNumberToObject(e, "frames_done", atomic_load(&v->done));
    cJSON_AddNumberToObject(e, "frames", atomic_load(&v->total));
    cJSON_AddItemToArray(a, e);
  }
  pthread_mutex_unlock(&s->mu);
  cJSON_AddItemToObject(cjson, "videos", a);
}
