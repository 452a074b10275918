/* A slow (quasi-static) drive needs the gravity moment of what it carries:
 * the driving forces of a long cycloidal luffing of the boom against the
 * moments of the outboard weights about each joint axis, computed here from
 * the spec's masses and the centres of mass at the sampled states. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "test_physics_util.h"

/* Generalised gravity force of the joint of link p at generalised q:
 * sum over links i >= p of m_i g dz_ci/dq (revolute: (u x (r_ci - o))_z,
 * prismatic: u_z, u the joint axis, o the joint origin). */
static double gravity_moment(const cd_model *m, const double *q, int p, double *IO) {
  double B[T_MAX_LINKS][12];
  pu_frames(m, q, B);
  const double u[3] = {B[p][F(0, 2)], B[p][F(1, 2)], B[p][F(2, 2)]};
  const double o[3] = {B[p][F(0, 3)], B[p][F(1, 3)], B[p][F(2, 3)]};
  const double g = cd_model_spec(m)->gravity;
  double M = 0;
  *IO = 0;
  for (int i = p; i < m->nlink; i++) {
    double rc[3], mi;
    pu_link_com_world(m, q, i, rc, &mi);
    const double r[3] = {rc[0] - o[0], rc[1] - o[1], rc[2] - o[2]};
    if (m->prismatic[p])
      M += mi * g * u[2];
    else
      M += mi * g * (u[0] * r[1] - u[1] * r[0]);
    *IO += mi * (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
  }
  return M;
}

/* The reference crane, every drive held but the boom, luffing by DLUFF deg
 * with a cycloidal profile over T s. Largest |P - gravity moment| of each
 * drive into dev, the largest moment into scale. */
#define DLUFF 40.0
static void luffing(double T, double *dev, double *scale, double *IOmax, int *nd, double *D) {
  cJSON *root = pu_ref_json();
  pu_hold_drives(root);
  cJSON *dr = cJSON_GetObjectItem(pu_link(root, "boom"), "drive");
  pu_set_str(dr, "profile", "cycloidal");
  pu_set_num(dr, "to", cJSON_GetObjectItem(dr, "from")->valuedouble + DLUFF);
  pu_set_num(dr, "t1", T);
  cJSON_DeleteItemFromObject(dr, "ramp");
  cJSON *sim = cJSON_GetObjectItem(root, "simulation");
  pu_set_num(sim, "t_end", T);
  pu_set_num(sim, "dt", 5e-3);
  pu_set_num(sim, "output_dt", T / 100);
  cd_model *m = pu_model(root);
  cJSON_Delete(root);
  if (!m) return;
  cd_data *d = cd_data_new(m);
  cd_result r;
  CHECK(cd_simulate(m, d, &r, NULL) == CD_OK);
  *nd = r.ndrive;
  *IOmax = 0;
  for (int k = 0; k < r.ndrive; k++) dev[k] = scale[k] = 0;
  for (int j = 0; j < r.n; j++) {
    double q[T_MAX_COORDS], IO;
    pu_from_full(m, r.q + (size_t)j * r.nfull, q);
    for (int k = 0; k < r.ndrive; k++) {
      const double Mg = gravity_moment(m, q, r.drive_link[k], &IO);
      D[j * 4 + k] = r.P[(size_t)j * r.ndrive + k] - Mg;
      dev[k] = fmax(dev[k], fabs(D[j * 4 + k]));
      scale[k] = fmax(scale[k], fabs(Mg));
      if (r.drive_link[k] == 2) *IOmax = fmax(*IOmax, IO);
    }
  }
  cd_result_free(&r);
  cd_data_free(d);
  cd_model_free(m);
}

TEST(physics_quasi_static_drive) {
  static const char *const name[4] = {"column", "boom", "arm", "telescope"};
  double dev[2][T_MAX_LINKS], sc[2][T_MAX_LINKS], IO[2];
  int nd = 0;
  const double T[2] = {40, 80};
  double D[2][101 * 4];
  for (int k = 0; k < 2; k++) luffing(T[k], dev[k], sc[k], &IO[k], &nd, D[k]);
  CHECK(nd == 4);
  if (nd != 4) return;
  for (int k = 0; k < 4; k++) {
    /* scale: the boom's gravity moment (the largest, N m); the
     * telescope's own force (N) for the telescope */
    const double Ms = k == 3 ? sc[0][3] : sc[0][1];
    /* P - M_g = c(s)/T^2 + ... at the same phase s = t/T of both runs:
     * Richardson removes the inertial part, leaving the static mismatch */
    double R = 0;
    for (int j = 0; j < 101; j++) R = fmax(R, fabs(4 * D[1][j * 4 + k] - D[0][j * 4 + k]) / 3);
    const char *unit = k == 3 ? "N" : "N m";
    printf("    %-9s max |P - gravity moment|: T 40 s %.3e %s (moment %.3e), T 80 s %.3e, "
           "ratio %.2f; extrapolated to T -> oo %.2e (%.1e of the scale)\n",
           name[k], dev[0][k], unit, sc[0][k], dev[1][k], dev[0][k] / dev[1][k], R, R / Ms);
    /* the issue: quasi-static, P is the gravity moment; at T = 80 s the
     * inertia left is I q''max ~ 6.8e4 kg m^2 x 6.9e-4 rad/s^2 ~ 47 N m,
     * 5e-4 of the boom's moment: 1e-3 */
    CHECK(dev[1][k] < 1e-3 * Ms);
    /* what Richardson leaves: the next terms, (T_swing / T)^2 ~ 1e-2 of
     * the inertial part (2e-3 of the moment at 40 s), the swing the start
     * excites and Newmark's error at 5 ms: ~2e-5 of the moment; 1e-4 */
    CHECK(R < 1e-4 * Ms);
    /* the part that is not static is inertia: 1/T^2, ratio 4, +-10 % for
     * the next terms (the column's tiny moment comes from the base tilt
     * and its mismatch from the coupling to the moving boom: skipped) */
    if (k > 0) CHECK(dev[0][k] / dev[1][k] > 3.6 && dev[0][k] / dev[1][k] < 4.4);
  }
  printf("    boom's outboard sum m r^2 %.1f kg m^2\n", IO[0]);
}
