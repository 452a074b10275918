/* The frames of a video of a run as scenes: the crane at any time of the
 * run (poses interpolated between the output samples), optionally with the
 * base's motion exaggerated, the support forces as arrows and the paths of
 * the tracked points up to that time; one camera for every frame (the one
 * of the run's pictures). Pure: no GL. */
#include "render_int.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Arrow length of the static load, as a share of the view's half height. */
static const double ARROW_SHARE = 0.22;
/* Field of view that turns a camera distance into the orthographic view's
 * height (the height a 40 degree perspective camera would see there). */
static const double FOV_DEG = 40;

static const double COL_FORCE[3] = {0.80, 0.10, 0.12};

/* Frames and points at time t, interpolated linearly between the samples
 * that bracket it (the pose is exactly a sample's at its time). */
static int pose_at_time(cd_anim *a, double t, double (*B)[12], double *pts, cd_pose *p,
                        int *sample) {
  const cd_result *res = a->v.res;
  int i = a->hint;
  if (i >= res->n || res->t[i] > t) i = 0;
  while (i + 1 < res->n && res->t[i + 1] <= t) i++;
  a->hint = i;
  *sample = i;
  double *q = a->q;
  const int nf = res->nfull;
  const double *q0 = res->q + (size_t)i * nf;
  if (i + 1 >= res->n || t <= res->t[i])
    return cd_run_pose(&a->v, q0, res->points + (size_t)i * 3 * res->npoint, B, pts, a->B0[0], 1.0f,
                       p);
  const double *q1 = q0 + nf;
  double w = (t - res->t[i]) / (res->t[i + 1] - res->t[i]);
  for (int j = 0; j < nf; j++) q[j] = q0[j] + w * (q1[j] - q0[j]);
  return cd_run_pose(&a->v, q, NULL, B, pts, a->B0[0], 1.0f, p);
}

/* Support forces at time t (interpolated), as forces on the base in {O}. */
static void forces_at(const cd_anim *a, int i, double t, double *F) {
  const cd_result *res = a->v.res;
  const int ns = res->nsde;
  const double *f0 = res->sde + (size_t)i * ns * 3;
  double w = 0;
  if (i + 1 < res->n && t > res->t[i]) w = (t - res->t[i]) / (res->t[i + 1] - res->t[i]);
  for (int j = 0; j < 3 * ns; j++) {
    double f1 = i + 1 < res->n ? f0[3 * ns + j] : f0[j];
    F[j] = -(f0[j] + w * (f1 - f0[j])); /* the reported c d + b d' acts as -(..) on the base */
  }
}

/* Where support k's arrow starts: the point of its z element (else its
 * location) at the base frame B. */
static void arrow_root(const cd_spec *sp, int k, const double *B, double w[3]) {
  const cd_sde *d = &sp->sde[k];
  double p[3] = {d->at[0], d->at[1], d->at[2]};
  if (d->e[2].present)
    for (int i = 0; i < 3; i++) p[i] += d->e[2].point[i];
  for (int i = 0; i < 3; i++)
    w[i] = B[4 * i] * p[0] + B[4 * i + 1] * p[1] + B[4 * i + 2] * p[2] + B[4 * i + 3];
}

/* Fills a: the camera of the run's pictures (of the exaggerated motion),
 * the paths of the exaggerated points and the arrow scale. */
int cd_anim_init(cd_anim *a, cd_scene *scratch, const cd_run_view *v, const cd_anim_view *o) {
  memset(a, 0, sizeof *a);
  a->v = *v;
  a->o = *o;
  const cd_result *res = v->res;
  const cd_spec *sp = v->spec;
  if (res->n < 1 || !v->point) return -1;
  a->B0 = malloc(sizeof *a->B0 * (size_t)sp->nlink);
  a->B = malloc(sizeof *a->B * (size_t)sp->nlink);
  a->pts = malloc(sizeof *a->pts * (3 * (size_t)sp->npoint + 1));
  a->q = malloc(sizeof *a->q * (size_t)res->nfull);
  a->F = calloc(3 * (size_t)sp->nsde + 1, sizeof *a->F);
  if (!a->B0 || !a->B || !a->pts || !a->q || !a->F) return -3;
  int rc =
      cd_scene_run_camera(scratch, &a->v, o->width, o->height, o->f, o->u, &a->cam, &a->ground);
  if (rc) return rc;
  if (o->distance > 0) { /* the view's height that distance gives, centre kept */
    double aspect = (double)o->width / o->height;
    a->cam.hh = o->distance * tan(0.5 * FOV_DEG * M_PI / 180);
    a->cam.hw = a->cam.hh * aspect;
  }
  cd_run_base0(&a->v, a->B0);
  a->t0 = res->t[0];
  a->t1 = res->t[res->n - 1];
  if (o->trail && res->npoint > 0) {
    a->trail = malloc(sizeof(double) * 3 * (size_t)res->npoint * (size_t)res->n);
    if (!a->trail) return -3;
    double(*B)[12] = a->B;
    for (int i = 0; i < res->n; i++) {
      cd_pose p;
      double *pts = a->trail + (size_t)i * 3 * res->npoint;
      cd_run_pose(&a->v, res->q + (size_t)i * res->nfull, res->points + (size_t)i * 3 * res->npoint,
                  B, pts, a->B0[0], 1.0f, &p);
      if (p.points != pts) memcpy(pts, p.points, sizeof(double) * 3 * (size_t)res->npoint);
    }
  }
  if (o->forces && res->nsde > 0 && res->sde && sp->support == CD_SUPPORT_FLEXIBLE) {
    double *F = a->F, sum = 0;
    forces_at(a, 0, a->t0, F);
    for (int k = 0; k < res->nsde; k++)
      sum += sqrt(F[3 * k] * F[3 * k] + F[3 * k + 1] * F[3 * k + 1] + F[3 * k + 2] * F[3 * k + 2]);
    a->static_load = sum / res->nsde;
    if (a->static_load > 0 && isfinite(a->static_load))
      a->arrow_scale = ARROW_SHARE * a->cam.hh / a->static_load;
  }
  return 0;
}

void cd_anim_free(cd_anim *a) {
  free(a->trail);
  free(a->B0);
  free(a->B);
  free(a->pts);
  free(a->q);
  free(a->F);
  a->trail = a->pts = a->q = a->F = NULL;
  a->B0 = a->B = NULL;
}

/* Adds the arrow of force F (N) at point r, arrow_scale m per N. */
static void add_arrow(cd_scene *s, const cd_anim *a, const double r[3], const double F[3]) {
  double n = sqrt(F[0] * F[0] + F[1] * F[1] + F[2] * F[2]), L = n * a->arrow_scale;
  if (!(L > 1e-6) || !isfinite(L)) return;
  double d[3] = {F[0] / n, F[1] / n, F[2] / n};
  double rad = 0.012 * a->cam.hh, head = fmin(0.08 * a->cam.hh, 0.5 * L);
  double m[3], tip[3];
  for (int i = 0; i < 3; i++) m[i] = r[i] + (L - head) * d[i], tip[i] = r[i] + L * d[i];
  cd_scene_add_cylinder(s, CD_PART_FORCE, COL_FORCE, r, m, rad);
  cd_scene_add_cone(s, CD_PART_FORCE, COL_FORCE, m, tip, 2.4 * rad);
}

/* Scene of the frame at time t; see render_int.h. */
int cd_anim_frame(cd_anim *a, cd_scene *s, double t) {
  const cd_result *res = a->v.res;
  const cd_spec *sp = a->v.spec;
  double(*B)[12] = a->B, *pts = a->pts;
  cd_pose p;
  int i;
  cd_scene_clear(s);
  if (!pose_at_time(a, t, B, pts, &p, &i)) return -3;
  cd_scene_add_crane(s, &p);
  if (a->trail) {
    for (int k = 0; k < res->npoint && k < sp->npoint; k++)
      cd_scene_add_path(s, a->trail + 3 * k, i + 1, 3 * res->npoint, sp->point[k].name, k);
    s->legend = 1;
  }
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  if (a->arrow_scale > 0) {
    double *F = a->F;
    forces_at(a, i, t, F);
    int first = s->nsh;
    for (int k = 0; k < res->nsde && k < sp->nsde; k++) {
      double r[3];
      arrow_root(sp, k, B[0], r);
      add_arrow(s, a, r, F + 3 * k);
    }
    cd_scene part = {.sh = s->sh + first, .nsh = s->nsh - first};
    if (!s->oom) cd_scene_bounds(&part, lo, hi);
  }
  cd_scene_push_copy(s, &a->ground);
  s->cam = a->cam;
  s->fast = 1;
  if (lo[0] <= hi[0]) cd_camera_cover_depth(&s->cam, lo, hi); /* arrows beyond the motion */
  snprintf(s->title, sizeof s->title, "%.150s", sp->name);
  char ex[48] = "", fo[64] = "";
  if (a->v.exaggerate > 0 && a->v.exaggerate != 1)
    snprintf(ex, sizeof ex, "  |  base motion x %g", a->v.exaggerate);
  if (a->arrow_scale > 0)
    snprintf(fo, sizeof fo, "  |  arrow %.2f m = static load %.1f kN", ARROW_SHARE * a->cam.hh,
             a->static_load / 1000);
  snprintf(s->subtitle, sizeof s->subtitle, "spec %.12s  |  view %.20s%s%s", sp->hash_hex,
           a->o.view_name, ex, fo);
  if (a->o.speed != 1)
    snprintf(s->corner, sizeof s->corner, "t = %.2f s of %.2f s (%gx)", t, a->t1, a->o.speed);
  else
    snprintf(s->corner, sizeof s->corner, "t = %.2f s of %.2f s", t, a->t1);
  return s->oom ? -3 : 0;
}
