/* The picture of one natural mode as a scene: the crane at the static
 * equilibrium (ghosted) and deformed by the mode shape (solid), the shape
 * scaled so that the largest displacement is a visible share of the
 * crane's size. Pure: no GL. */
#include "render_int.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Largest displacement wanted, as a share of the crane's largest extent. */
static const double AMPLITUDE_SHARE = 0.12;
/* Largest rotation any angle coordinate may get from the scaling (rad):
 * beyond ~30 degrees the linear mode no longer looks like itself. */
static const double MAX_ANGLE = 0.5;

/* 1 if full coordinate i is an angle (base psi..phi, revolute joints). */
static int is_angle(const cd_spec *sp, int i) {
  if (i < 3) return 0;
  if (i < 6) return 1;
  return sp->link[i - 5].joint == CD_JOINT_REVOLUTE;
}

/* Frames and tracked points at full pose q. 1 if all finite. */
static int pose_of(const cd_mode_view *v, const double *q, double (*B)[12], double *pts,
                   const double *B0, float alpha, cd_pose *p) {
  v->frames(v->ctx, q, B);
  for (int k = 0; k < v->spec->npoint; k++) v->point(v->ctx, q, k, pts + 3 * k);
  p->spec = v->spec;
  p->B = (const double(*)[12])B;
  p->points = pts;
  p->B0 = B0;
  p->alpha = alpha;
  int ok = 1;
  for (int k = 0; k < v->spec->nlink; k++)
    for (int j = 0; j < 12; j++) ok &= isfinite(B[k][j]);
  for (int k = 0; k < 3 * v->spec->npoint; k++) ok &= isfinite(pts[k]);
  return ok;
}

/* Largest displacement of a link origin or tracked point between poses a
 * and b. */
static double max_move(const cd_mode_view *v, const double *a, const double *b) {
  double pa[3], pb[3], big = 0;
  double(*Ba)[12] = malloc(sizeof *Ba * (size_t)v->spec->nlink);
  double(*Bb)[12] = malloc(sizeof *Bb * (size_t)v->spec->nlink);
  if (!Ba || !Bb) {
    free(Ba);
    free(Bb);
    return NAN;
  }
  v->frames(v->ctx, a, Ba);
  v->frames(v->ctx, b, Bb);
  for (int k = 0; k < v->spec->nlink; k++) {
    double d2 = 0;
    for (int i = 0; i < 3; i++) d2 += pow(Ba[k][4 * i + 3] - Bb[k][4 * i + 3], 2);
    big = fmax(big, sqrt(d2));
  }
  for (int k = 0; k < v->spec->npoint; k++) {
    v->point(v->ctx, a, k, pa);
    v->point(v->ctx, b, k, pb);
    big = fmax(big, sqrt(pow(pa[0] - pb[0], 2) + pow(pa[1] - pb[1], 2) + pow(pa[2] - pb[2], 2)));
  }
  free(Ba);
  free(Bb);
  return big;
}

/* Scene of mode k; see render_int.h. */
int cd_scene_build_mode(cd_scene *s, const cd_mode_view *v, const double *qeq, const double *shape,
                        double freq_hz, int k, int w, int h, const char *view, double *scale_out) {
  double f[3], u[3];
  if (cd_view_dirs(view, f, u)) return -1;
  return cd_scene_build_mode_phase(s, v, qeq, shape, freq_hz, k, w, h, f, u, view ? view : "iso",
                                   1.0, 0, scale_out);
}

/* Room for the frames of a pose and at the start, its points and two
 * full poses. */
typedef struct {
  double (*B)[12], (*B0)[12], *pts, *q0, *qd;
} mode_room;

/* cd_scene_build_mode_phase with room for the poses. */
static int mode_phase(cd_scene *s, const cd_mode_view *v, const double *qeq, const double *shape,
                      double freq_hz, int k, int w, int h, const double f[3], const double u[3],
                      const char *view_name, double phase, int clip, double *scale_out,
                      const mode_room *room) {
  const cd_spec *sp = v->spec;
  const int nfull = v->nfull;
  if (sp->nlink < 1 || nfull != 6 + sp->nlink - 1) return -3;
  double big = 0;
  int dom = 0;
  for (int i = 0; i < nfull; i++) {
    if (!isfinite(qeq[i]) || !isfinite(shape[i])) return -3;
    if (fabs(shape[i]) > big) big = fabs(shape[i]), dom = i;
  }
  if (big == 0 || !isfinite(freq_hz)) return -3;

  double(*B)[12] = room->B, (*B0)[12] = room->B0, *pts = room->pts, *q0 = room->q0, *qd = room->qd;
  memcpy(q0, qeq, sizeof(double) * (size_t)nfull);
  memcpy(q0, sp->base_q0, sizeof(double) * 6); /* pads where the base stood unloaded */
  v->frames(v->ctx, q0, B0);

  /* the equilibrium's size, from its shapes */
  cd_scene_clear(s);
  cd_pose p;
  if (!pose_of(v, qeq, B, pts, B0[0], 1.0f, &p)) return -3;
  cd_scene_add_crane(s, &p);
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  cd_scene_bounds(s, lo, hi);
  double size = fmax(hi[0] - lo[0], fmax(hi[1] - lo[1], hi[2] - lo[2]));

  /* scale: a small probe step gives the displacement per unit of shape */
  const double probe = 1e-4 / big;
  for (int i = 0; i < nfull; i++) qd[i] = qeq[i] + probe * shape[i];
  const double move = max_move(v, qeq, qd);
  double scale = move > 0 ? probe * AMPLITUDE_SHARE * size / move : 0.1 / big;
  for (int i = 0; i < nfull; i++)
    if (is_angle(sp, i) && fabs(scale * shape[i]) > MAX_ANGLE) scale = MAX_ANGLE / fabs(shape[i]);
  if (scale_out) *scale_out = scale;

  /* both poses framed (a clip: both ends of the swing), the equilibrium
   * ghosted under the deformed crane */
  cd_scene_clear(s);
  cd_cloud cl = {NULL, 0, 0, 0};
  int ok = 1;
  if (clip) {
    for (int i = 0; i < nfull; i++) qd[i] = qeq[i] - scale * shape[i];
    ok &= pose_of(v, qd, B, pts, B0[0], 1.0f, &p);
    cd_scene_add_crane(s, &p);
    cd_scene_bounds(s, lo, hi);
    cd_scene_cloud(s, &cl);
    for (int i = 0; i < nfull; i++) qd[i] = qeq[i] + scale * shape[i];
    ok &= pose_of(v, qd, B, pts, B0[0], 1.0f, &p);
    cd_scene_add_crane(s, &p);
    ok &= pose_of(v, qeq, B, pts, B0[0], 1.0f, &p);
    cd_scene_add_crane(s, &p);
    cd_scene_bounds(s, lo, hi);
    cd_scene_cloud(s, &cl);
    cd_scene_clear(s);
  }
  for (int i = 0; i < nfull; i++) qd[i] = qeq[i] + phase * scale * shape[i];
  ok &= pose_of(v, qd, B, pts, B0[0], 1.0f, &p);
  cd_scene_add_crane(s, &p);
  ok &= pose_of(v, qeq, B, pts, B0[0], 0.30f, &p);
  cd_scene_add_crane(s, &p);
  if (!ok) {
    free(cl.p);
    return -3;
  }
  cd_scene_bounds(s, lo, hi);
  if (!clip) cd_scene_cloud(s, &cl);
  double gz = cd_scene_ground_z(sp, B0[0]);
  if (!isfinite(gz)) {
    free(cl.p);
    return -3;
  }
  if (lo[2] > gz) lo[2] = gz;
  cd_scene_add_ground(s, lo, hi, gz);
  if (cl.oom || cl.n == 0)
    cd_camera_fit(&s->cam, f, u, lo, hi, w, h);
  else
    cd_camera_fit_cloud(&s->cam, f, u, cl.p, cl.n, w, h);
  free(cl.p);
  cd_scene ground = {.sh = &s->sh[s->nsh - 1], .nsh = s->oom ? 0 : 1};
  cd_scene_bounds(&ground, lo, hi);
  cd_camera_cover_depth(&s->cam, lo, hi);

  snprintf(s->title, sizeof s->title, "Mode %d: %.4f Hz", k + 1, freq_hz);
  snprintf(s->subtitle, sizeof s->subtitle,
           "%.100s  |  solid: shape x %.3g, ghosted: equilibrium  |  view %.20s", sp->name,
           clip ? phase * scale : scale, view_name);
  snprintf(s->corner, sizeof s->corner, "largest entry: %.40s", v->coord_name(v->ctx, dom));
  return s->oom ? -3 : 0;
}

/* Scene of mode k at a phase of its oscillation; see render_int.h. */
int cd_scene_build_mode_phase(cd_scene *s, const cd_mode_view *v, const double *qeq,
                              const double *shape, double freq_hz, int k, int w, int h,
                              const double f[3], const double u[3], const char *view_name,
                              double phase, int clip, double *scale_out) {
  const cd_spec *sp = v->spec;
  const size_t nl = (size_t)(sp->nlink > 0 ? sp->nlink : 1),
               nf = (size_t)(v->nfull > 6 ? v->nfull : 6);
  mode_room r = {malloc(sizeof *r.B * nl), malloc(sizeof *r.B0 * nl),
                 malloc(sizeof *r.pts * (size_t)(3 * sp->npoint + 1)), malloc(sizeof *r.q0 * nf),
                 malloc(sizeof *r.qd * nf)};
  int rc = r.B && r.B0 && r.pts && r.q0 && r.qd
               ? mode_phase(s, v, qeq, shape, freq_hz, k, w, h, f, u, view_name, phase, clip,
                            scale_out, &r)
               : -3;
  free(r.B);
  free(r.B0);
  free(r.pts);
  free(r.q0);
  free(r.qd);
  return rc;
}
