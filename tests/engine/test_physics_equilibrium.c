/* Static equilibrium: forces and moments of the supports against the
 * weight (own masses and positions), stability by the own potential, the
 * stable branch from a start near the upside-down grab, and a neutral
 * direction keeping its given value. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "test_physics_util.h"

/* Equilibrium of the tree (a run of one step); the full pose at t = 0 into
 * qf, the SDE forces into f (nsde x 3) when not NULL. Returns the model. */
static cd_model *equilibrium(cJSON *root, double *qf, double *f) {
  pu_set_num(cJSON_GetObjectItem(root, "simulation"), "t_end", 0.001);
  cd_model *m = pu_model(root);
  if (!m) return NULL;
  cd_data *d = cd_data_new(m);
  cd_result r;
  const cd_status st = cd_simulate(m, d, &r, NULL);
  CHECK(st == CD_OK);
  if (st != CD_OK) fprintf(stderr, "    %s\n", r.failure.message);
  memcpy(qf, r.q, sizeof(double) * r.nfull);
  if (f) memcpy(f, r.sde, sizeof(double) * r.nsde * 3);
  cd_result_free(&r);
  cd_data_free(d);
  return m;
}

static void cross(const double *a, const double *b, double *c) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

TEST(physics_equilibrium_forces_and_moments) {
  cJSON *root = pu_ref_json();
  double qf[T_MAX_COORDS], f[T_MAX_SDES * 3], q[T_MAX_COORDS];
  cd_model *m = equilibrium(root, qf, f);
  cJSON_Delete(root);
  if (!m) return;
  const cd_spec *s = cd_model_spec(m);
  pu_from_full(m, qf, q);
  const double W = pu_total_mass(m) * s->gravity;
  double B[T_MAX_LINKS][12], F[3] = {0}, Mo[3] = {0}, L = 0, fdev = 0;
  pu_frames(m, q, B);
  for (int k = 0; k < s->nsde; k++)
    for (int a = 0; a < 3; a++) {
      if (!s->sde[k].e[a].present) continue;
      /* the reported force against c d from the own deformation: same
       * numbers, rounding of d (1e-16 m) times c */
      const double c = s->sde[k].e[a].c, fr = f[3 * k + a];
      fdev = fmax(fdev, fabs(fr - c * pu_sde_deformation(m, q, k, a)));
      double p[3], r[3], fv[3] = {0}, mo[3];
      for (int i = 0; i < 3; i++) p[i] = s->sde[k].at[i] + s->sde[k].e[a].point[i];
      for (int i = 0; i < 3; i++)
        r[i] = B[0][F(i, 0)] * p[0] + B[0][F(i, 1)] * p[1] + B[0][F(i, 2)] * p[2] + B[0][F(i, 3)];
      fv[a] = -fr; /* on the base: -(c d) along the axis */
      cross(r, fv, mo);
      for (int i = 0; i < 3; i++) F[i] += fv[i], Mo[i] += mo[i];
    }
  for (int p = 0; p < m->nlink; p++) {
    double rc[3], mp, mo[3];
    pu_link_com_world(m, q, p, rc, &mp);
    const double fg[3] = {0, 0, -mp * s->gravity};
    cross(rc, fg, mo);
    for (int i = 0; i < 3; i++) Mo[i] += mo[i];
    L = fmax(L, hypot(rc[0], rc[1]));
  }
  const double Fz = F[2];
  printf("    weight %.4f N, SDE z forces %.4f N (rel. %.1e), horizontal %.1e N, moment residual "
         "%.2e N m (rel. to W L %.1e), reported vs own c d %.1e N\n",
         W, Fz, (Fz - W) / W, hypot(F[0], F[1]),
         sqrt(Mo[0] * Mo[0] + Mo[1] * Mo[1] + Mo[2] * Mo[2]),
         sqrt(Mo[0] * Mo[0] + Mo[1] * Mo[1] + Mo[2] * Mo[2]) / (W * L), fdev);
  CHECK(fdev < 1e-9 * W);
  /* the issue: the z forces carry the whole weight to 1e-9 (the engine's
   * residual bound is 1e-11 W) */
  CHECK_NEAR(Fz, W, 1e-9 * W);
  CHECK(fabs(F[0]) < 1e-9 * W && fabs(F[1]) < 1e-9 * W);
  /* moments about O: the angle residuals (<= 1e-11 W, in N m) map to
   * moments through the angle Jacobian (entries ~1); the lever of the
   * weight is L ~ 8 m: 1e-9 W L */
  for (int i = 0; i < 3; i++) CHECK_NEAR(Mo[i], 0, 1e-9 * W * L);

  /* stability by the own potential: second differences along every free
   * coordinate and random directions are >= 0 up to rounding of V
   * (eps V / h^2 ~ 2e-5 J for V ~ 1e5 J, h = 1e-3); the smallest
   * stiffness (the grab's turn with its off-axis load, ~30 N m/rad) is
   * far above that */
  const double h = 1e-3, V0 = pu_gravity(m, q) + pu_springs(m, q);
  unsigned long long rs = 12345;
  double kmin = INFINITY;
  for (int dir = 0; dir < m->nfree + 10; dir++) {
    double u[T_MAX_COORDS] = {0}, qp[T_MAX_COORDS], qm[T_MAX_COORDS], nrm = 0;
    if (dir < m->nfree)
      u[m->free_q[dir]] = 1;
    else
      for (int f2 = 0; f2 < m->nfree; f2++) u[m->free_q[f2]] = pu_rand(&rs);
    for (int i = 0; i < m->nq; i++) nrm += u[i] * u[i];
    for (int i = 0; i < m->nq; i++) {
      qp[i] = q[i] + h * u[i] / sqrt(nrm);
      qm[i] = q[i] - h * u[i] / sqrt(nrm);
    }
    const double k2 =
        (pu_gravity(m, qp) + pu_springs(m, qp) + pu_gravity(m, qm) + pu_springs(m, qm) - 2 * V0) /
        (h * h);
    kmin = fmin(kmin, k2);
  }
  printf("    smallest second difference of V at the equilibrium %.3g (J per unit^2)\n", kmin);
  CHECK(kmin > 1);
  cd_model_free(m);
}

/* Largest difference of two full poses, angles wrapped to (-180, 180]
 * degrees; positions in m, angles in deg. */
static void pose_diff(const cd_model *m, const double *a, const double *b, double *dpos,
                      double *dang) {
  *dpos = *dang = 0;
  for (int i = 0; i < m->nfull; i++) {
    const int prism = i >= 6 && m->prismatic[i - 5];
    if (i < 3 || prism)
      *dpos = fmax(*dpos, fabs(a[i] - b[i]));
    else
      *dang = fmax(*dang, fabs(remainder(a[i] - b[i], 2 * M_PI)) / PU_DEG);
  }
}

TEST(physics_equilibrium_stable_branch) {
  cJSON *root = pu_ref_json();
  double q0[T_MAX_COORDS];
  cd_model *m0 = equilibrium(root, q0, NULL);
  cJSON_Delete(root);
  if (!m0) return;
  /* starts near the upside-down grab: the hanger turned 180 deg from its
   * hanging angle, +-3 deg off and (nearly) exactly there */
  const double start[3] = {-95.56 + 180 - 3, -95.56 + 180 + 3, -95.5635525 + 180};
  for (int k = 0; k < 3; k++) {
    root = pu_ref_json();
    pu_set_num(cJSON_GetObjectItem(pu_link(root, "hanger"), "initial"), "q", start[k]);
    double q[T_MAX_COORDS], dp, da;
    cd_model *m = equilibrium(root, q, NULL);
    cJSON_Delete(root);
    if (!m) continue;
    pose_diff(m, q, q0, &dp, &da);
    /* the hanging grab: its centre of mass below the hanger's joint */
    double qg[T_MAX_COORDS], B[T_MAX_LINKS][12], rc[3], mg;
    pu_from_full(m, q, qg);
    pu_frames(m, qg, B);
    pu_link_com_world(m, qg, 6, rc, &mg);
    printf("    start hanger %.4f deg: hanger %.9f grab %.9f deg; vs default start %.1e m, "
           "%.1e deg; grab com %.3f m below the hanger joint\n",
           start[k], q[10] / PU_DEG, q[11] / PU_DEG, dp, da, B[5][F(2, 3)] - rc[2]);
    /* the same minimum: each equilibrium is good to residual / stiffness
     * ~1.4e-6 N m / 30 N m/rad (the grab's weak turn) ~ 3e-6 deg; the
     * positions to 1.4e-6 N / 1e5 N/m */
    CHECK(da < 1e-5);
    CHECK(dp < 1e-9);
    CHECK(B[5][F(2, 3)] - rc[2] > 0.5);
    cd_model_free(m);
  }
  /* the grab turned by 180 deg is not upside down: with its load off its
   * axis it has a second, mirrored minimum (the hanger leans the other
   * way); whatever the engine finds from there must be a minimum of the
   * own potential (second differences as in the test above) */
  root = pu_ref_json();
  pu_set_num(cJSON_GetObjectItem(pu_link(root, "grab"), "initial"), "q", 180);
  double q[T_MAX_COORDS], qg[T_MAX_COORDS];
  cd_model *m = equilibrium(root, q, NULL);
  cJSON_Delete(root);
  if (m) {
    pu_from_full(m, q, qg);
    const double h = 1e-3, V0 = pu_gravity(m, qg) + pu_springs(m, qg);
    double kmin = INFINITY;
    for (int f = 0; f < m->nfree; f++) {
      const int i = m->free_q[f];
      qg[i] += h;
      double Vp = pu_gravity(m, qg) + pu_springs(m, qg);
      qg[i] -= 2 * h;
      Vp += pu_gravity(m, qg) + pu_springs(m, qg);
      qg[i] += h;
      kmin = fmin(kmin, (Vp - 2 * V0) / (h * h));
    }
    pu_from_full(m0, q0, q);
    const double Vd = pu_gravity(m0, q) + pu_springs(m0, q);
    printf("    start grab 180 deg: hanger %.6f grab %.6f deg, V %.6f J vs default %.6f J, "
           "smallest stiffness %.3g\n",
           qg[m->nq - 2] / PU_DEG, qg[m->nq - 1] / PU_DEG, V0, Vd, kmin);
    CHECK(kmin > 1);
    cd_model_free(m);
  }
  cd_model_free(m0);
}

TEST(physics_equilibrium_neutral_direction) {
  /* the load on the grab's axis (P1): the grab's turn is neutral; the
   * other coordinates do not depend on it */
  double qa[T_MAX_COORDS], qb[T_MAX_COORDS];
  const double given[2] = {0, 37};
  cd_model *m[2] = {0};
  for (int k = 0; k < 2; k++) {
    cJSON *root = pu_ref_json();
    pu_set_str(cJSON_GetArrayItem(cJSON_GetObjectItem(root, "loads"), 0), "point", "P1");
    pu_set_num(cJSON_GetObjectItem(pu_link(root, "grab"), "initial"), "q", given[k]);
    m[k] = equilibrium(root, k ? qb : qa, NULL);
    cJSON_Delete(root);
    if (!m[k]) return;
  }
  printf("    neutral grab: given 0 -> %.3e deg, given 37 -> %.12f deg\n", qa[11] / PU_DEG,
         qb[11] / PU_DEG);
  /* kept: only rounding of the angle (1e-16 rad) may change it */
  CHECK_NEAR(qa[11] / PU_DEG, 0, 1e-9);
  CHECK_NEAR(qb[11] / PU_DEG, 37, 1e-9);
  double dp, da;
  qb[11] = qa[11];
  pose_diff(m[0], qa, qb, &dp, &da);
  printf("    other coordinates: %.1e m, %.1e deg apart\n", dp, da);
  /* both equilibria to residual / stiffness (hanger ~3600 N m/rad) */
  CHECK(dp < 1e-9 && da < 1e-7);
  cd_model_free(m[0]);
  cd_model_free(m[1]);
}
