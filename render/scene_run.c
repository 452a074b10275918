/* The 3D pictures of a run as scenes: the crane at the poses of the
 * result, the paths of the tracked points, the ground, a camera framing the
 * whole motion, titles. Pure: no GL. */
#include "render_int.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { BOUND_SAMPLES = 24 };

/* The pose q with the base's displacement from its initial (unloaded) pose
 * scaled by k: base translation, rotation and so the SDE deflections drawn
 * k times larger; the chain's own coordinates as they are. */
void cd_run_exaggerate(const cd_spec *sp, double k, const double *q, int nfull, double *qe) {
  memcpy(qe, q, sizeof(double) * (size_t)nfull);
  for (int i = 0; i < 6; i++) qe[i] = sp->base_q0[i] + k * (q[i] - sp->base_q0[i]);
}

/* Is the view's exaggeration other than 1 (and can it be drawn)? */
static int exaggerated(const cd_run_view *v) {
  return v->point && v->exaggerate > 0 && v->exaggerate != 1;
}

/* Frames and points of full pose q (exaggerated as the view says), as a
 * pose; pts holds the points when they are computed (exaggerated or no
 * sample given), else the sample's are used. 1 if all finite. */
int cd_run_pose(const cd_run_view *v, const double *q, const double *sample_pts, double (*B)[12],
                double *pts, const double *B0, float alpha, cd_pose *p) {
  const cd_spec *sp = v->spec;
  const double *pp = sample_pts;
  if (exaggerated(v) || !sample_pts) {
    double *qe = malloc(sizeof(double) * (size_t)v->res->nfull);
    if (!qe) return 0;
    cd_run_exaggerate(sp, exaggerated(v) ? v->exaggerate : 1, q, v->res->nfull, qe);
    v->frames(v->ctx, qe, B);
    for (int k = 0; k < v->res->npoint && v->point; k++) v->point(v->ctx, qe, k, pts + 3 * k);
    free(qe);
    pp = pts;
  } else {
    v->frames(v->ctx, q, B);
  }
  p->spec = sp;
  p->B = (const double(*)[12])B;
  p->points = pp;
  p->B0 = B0;
  p->alpha = alpha;
  int ok = 1;
  for (int k = 0; k < sp->nlink; k++)
    for (int j = 0; j < 12; j++) ok &= isfinite(B[k][j]);
  for (int k = 0; k < 3 * v->res->npoint; k++) ok &= isfinite(pp[k]);
  return ok;
}

/* Frames and points of sample i, as a pose (B must hold nlink frames, pts
 * npoint points). 1 if the frames and points are all finite. */
static int pose_at(const cd_run_view *v, int i, double (*B)[12], double *pts, const double *B0,
                   float alpha, cd_pose *p) {
  return cd_run_pose(v, v->res->q + (size_t)i * v->res->nfull,
                     v->res->points + (size_t)i * 3 * v->res->npoint, B, pts, B0, alpha, p);
}

/* Room for the frames of a pose and at the start and for its points. */
typedef struct {
  double (*B)[12], (*B0)[12], *pts;
} pose_room;

static int room_new(pose_room *r, const cd_spec *sp) {
  r->B = malloc(sizeof *r->B * (size_t)sp->nlink);
  r->B0 = malloc(sizeof *r->B0 * (size_t)sp->nlink);
  r->pts = malloc(sizeof *r->pts * (size_t)(3 * sp->npoint + 1));
  return r->B && r->B0 && r->pts ? 0 : -1;
}

static void room_free(pose_room *r) {
  free(r->B);
  free(r->B0);
  free(r->pts);
}

/* cd_scene_run_camera with room for the poses. */
static int run_camera(cd_scene *s, const cd_run_view *v, int w, int h, const double f[3],
                      const double u[3], cd_camera *cam, cd_shape *ground, const pose_room *room) {
  const cd_spec *sp = v->spec;
  const cd_result *res = v->res;
  double(*B)[12] = room->B, (*B0)[12] = room->B0, *pts = room->pts;
  cd_run_base0(v, B0);

  /* bounds of the whole motion: the crane at evenly spread samples and
   * every tracked point; the corners themselves are framed (tighter than
   * their box in oblique views) */
  cd_scene_clear(s);
  cd_cloud cl = {NULL, 0, 0, 0};
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  int nb = res->n < BOUND_SAMPLES ? res->n : BOUND_SAMPLES;
  for (int k = 0; k < nb; k++) {
    int i = nb > 1 ? (int)((long)k * (res->n - 1) / (nb - 1)) : 0;
    cd_pose p;
    if (!pose_at(v, i, B, pts, B0[0], 1.0f, &p)) continue;
    cd_scene_add_crane(s, &p);
    cd_scene_bounds(s, lo, hi);
    cd_scene_cloud(s, &cl);
    cd_scene_clear(s);
  }
  for (int i = 0; i < res->n; i++) {
    const double *x = res->points + (size_t)i * res->npoint * 3;
    if (exaggerated(v)) { /* the exaggerated points, from the pose */
      cd_pose p;
      pose_at(v, i, B, pts, B0[0], 1.0f, &p);
      x = pts;
    }
    for (int k = 0; k < res->npoint; k++) {
      for (int j = 0; j < 3; j++)
        lo[j] = fmin(lo[j], x[3 * k + j]), hi[j] = fmax(hi[j], x[3 * k + j]);
      cd_cloud_add(&cl, x + 3 * k);
    }
  }
  double gz = cd_scene_ground_z(sp, B0[0]);
  if (lo[2] > gz) lo[2] = gz;
  for (int j = 0; j < 3; j++) /* nothing finite to frame: a run that went NaN at once */
    if (!isfinite(lo[j]) || !isfinite(hi[j]) || !isfinite(gz) || lo[j] > hi[j]) {
      free(cl.p);
      return -3;
    }
  cd_scene_add_ground(s, lo, hi, gz);
  if (s->oom) {
    free(cl.p);
    return -3;
  }
  *ground = s->sh[s->nsh - 1];
  cd_scene_clear(s);
  if (cl.oom || cl.n == 0)
    cd_camera_fit(cam, f, u, lo, hi, w, h);
  else
    cd_camera_fit_cloud(cam, f, u, cl.p, cl.n, w, h);
  free(cl.p);
  /* depth: the motion and the ground, the same for every picture of a run */
  cd_scene gs = {.sh = ground, .nsh = 1};
  cd_scene_bounds(&gs, lo, hi);
  cd_camera_cover_depth(cam, lo, hi);
  return 0;
}

/* Camera of a run's 3D pictures and its ground, see render_int.h. */
int cd_scene_run_camera(cd_scene *s, const cd_run_view *v, int w, int h, const double f[3],
                        const double u[3], cd_camera *cam, cd_shape *ground) {
  const cd_spec *sp = v->spec;
  const cd_result *res = v->res;
  if (res->n < 1 || sp->nlink < 1 || res->nfull < 6 + sp->nlink - 1) return -1;
  pose_room room;
  int rc = room_new(&room, sp) ? -3 : run_camera(s, v, w, h, f, u, cam, ground, &room);
  room_free(&room);
  return rc;
}

/* Frames at the base's initial (unloaded) pose, where the pads stand. */
void cd_run_base0(const cd_run_view *v, double (*B0)[12]) {
  double *q0 = malloc(sizeof(double) * (size_t)v->res->nfull);
  if (!q0) { /* nothing finite: the picture fails */
    for (int p = 0; p < v->spec->nlink; p++)
      for (int j = 0; j < 12; j++) B0[p][j] = NAN;
    return;
  }
  memcpy(q0, v->res->q, sizeof(double) * (size_t)v->res->nfull);
  memcpy(q0, v->spec->base_q0, sizeof(double) * 6);
  v->frames(v->ctx, q0, B0);
  free(q0);
}

/* Appends a copy of shape h (the ground) to s. */
void cd_scene_push_copy(cd_scene *s, const cd_shape *h) {
  if (s->nsh == s->cap) {
    int cap = s->cap ? 2 * s->cap : 64;
    cd_shape *n = realloc(s->sh, sizeof *n * (size_t)cap);
    if (!n) {
      s->oom = 1;
      return;
    }
    s->sh = n;
    s->cap = cap;
  }
  s->sh[s->nsh++] = *h;
}

/* Scene of picture `name`; see render_int.h. */
int cd_scene_build_run(cd_scene *s, const cd_run_view *v, const char *name, int w, int h,
                       const char *view) {
  static const char *names[4] = {"initial", "final", "configurations", "trajectory"};
  int which = -1;
  for (int i = 0; i < 4; i++)
    if (!strcmp(name, names[i])) which = i;
  double f[3], u[3];
  if (which < 0 || cd_view_dirs(view, f, u)) return -1;
  cd_camera cam;
  cd_shape ground;
  int rc = cd_scene_run_camera(s, v, w, h, f, u, &cam, &ground);
  if (rc) return rc;
  const cd_spec *sp = v->spec;
  const cd_result *res = v->res;
  pose_room room;
  if (room_new(&room, sp)) {
    room_free(&room);
    return -3;
  }
  double(*B)[12] = room.B, (*B0)[12] = room.B0, *pts = room.pts;
  cd_run_base0(v, B0);
  cd_pose p;
  double t0 = res->t[0], t1 = res->t[res->n - 1];
  int ok = 1; /* the poses shown are finite */
  snprintf(s->subtitle, sizeof s->subtitle, "%.150s  |  view %s", sp->name, view ? view : "iso");
  switch (which) {
  case 0:
    ok &= pose_at(v, 0, B, pts, B0[0], 1.0f, &p);
    cd_scene_add_crane(s, &p);
    snprintf(s->title, sizeof s->title, "Initial configuration");
    snprintf(s->corner, sizeof s->corner, "t = %.2f s", t0);
    break;
  case 1:
    ok &= pose_at(v, res->n - 1, B, pts, B0[0], 1.0f, &p);
    cd_scene_add_crane(s, &p);
    snprintf(s->title, sizeof s->title, "Final configuration");
    snprintf(s->corner, sizeof s->corner, "t = %.2f s", t1);
    break;
  case 2:
    ok &= pose_at(v, res->n - 1, B, pts, B0[0], 1.0f, &p);
    cd_scene_add_crane(s, &p);
    ok &= pose_at(v, 0, B, pts, B0[0], 0.32f, &p);
    cd_scene_add_crane(s, &p);
    snprintf(s->title, sizeof s->title, "Initial (ghosted) and final configuration");
    snprintf(s->corner, sizeof s->corner, "t = %.2f s and t = %.2f s", t0, t1);
    break;
  default:
    ok &= pose_at(v, 0, B, pts, B0[0], 0.30f, &p);
    cd_scene_add_crane(s, &p);
    for (int k = 0; k < res->npoint && k < sp->npoint; k++)
      cd_scene_add_path(s, res->points + 3 * k, res->n, 3 * res->npoint, sp->point[k].name, k);
    s->legend = 1;
    snprintf(s->title, sizeof s->title, "Paths of the tracked points");
    snprintf(s->corner, sizeof s->corner, "t = %.2f s to %.2f s (crane ghosted at t = %.2f s)", t0,
             t1, t0);
    break;
  }
  room_free(&room);
  if (!ok) return -3;
  cd_scene_push_copy(s, &ground);
  s->cam = cam;
  return s->oom ? -3 : 0;
}
