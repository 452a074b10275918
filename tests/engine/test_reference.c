/* The reference crane against the figures of data/paper-crane.expected.md,
 * computed independently with the same method. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "util.h"

#define DEG (M_PI / 180)

/* Every figure of the file, to the digits it prints: the tolerance is half a
 * unit of the last printed digit (the file was computed with the same method,
 * dt and tolerances, so nothing else separates the two). */
TEST(reference_equilibrium_and_trajectory) {
  cd_model *m = tu_reference_model();
  if (!m) return;
  cd_data *d = cd_data_new(m);
  cd_result r;
  cd_status st = cd_simulate(m, d, &r, NULL);
  CHECK(st == CD_OK);
  if (st != CD_OK) fprintf(stderr, "    %s\n", r.failure.message);
  const double *q = r.q;
  /* equilibrium: q = [x y z psi theta phi column boom arm telescope hanger grab] */
  CHECK_NEAR(q[0], 0.007478051, 0.5e-9);
  CHECK_NEAR(q[1], -0.000422163, 0.5e-9);
  CHECK_NEAR(q[2], -0.071340359, 0.5e-9);
  CHECK_NEAR(q[3] / DEG, 0.001167945, 0.5e-9);
  CHECK_NEAR(q[4] / DEG, 1.225069857, 0.5e-9);
  CHECK_NEAR(q[5] / DEG, 0.069241540, 0.5e-9);
  CHECK_NEAR(q[10] / DEG, -95.563552527, 0.5e-9);
  /* the grab's own rotation is the softest direction (its centre lies close
   * to its axis): 2e-8 deg is 3e-10 m at the grab's tips */
  CHECK_NEAR(q[11] / DEG, 0.585612126, 5e-8);
  /* SDE z forces at t = 0 and their sum, the weight */
  const double fz[4] = {-52833.044, -49329.216, -17259.406, -20763.234};
  double sum = 0;
  for (int k = 0; k < 4; k++) {
    CHECK_NEAR(r.sde[3 * k + 2], fz[k], 0.5e-3);
    sum += r.sde[3 * k + 2];
  }
  CHECK_NEAR(-sum, 140184.9, 0.05);
  /* driving forces at t = 0 (value just after the starting jump) */
  const double P0[4] = {1895.0653, 94289.9975, 37701.8924, -236.0529};
  for (int k = 0; k < 4; k++) CHECK_NEAR(r.P[k], P0[k], 0.5e-4);
  /* trajectory of Pk1 (point 0) and C7 (point 4) */
  const double ts[5] = {0, 2.5, 5, 10, 12};
  const double pk1[5][3] = {{8.408889, -0.005840, -0.700329},
                            {6.937532, 1.339095, -0.482932},
                            {3.806384, 3.227701, 0.744950},
                            {0.514397, 1.469120, 3.752677},
                            {-0.566962, 0.999485, 3.759830}};
  const double c7[5][3] = {{8.041097, -0.002106, -0.527062},
                           {7.043502, 1.699345, -0.327058},
                           {3.432788, 3.218144, 0.905078},
                           {0.184400, 1.272183, 3.885432},
                           {-0.200463, 1.120257, 3.887886}};
  CHECK(r.n == 1201);
  for (int i = 0; i < 5 && r.n == 1201; i++) {
    const int j = (int)lround(ts[i] / 0.01);
    CHECK_NEAR(r.t[j], ts[i], 1e-12);
    const double *p = r.points + (size_t)j * r.npoint * 3;
    for (int c = 0; c < 3; c++) {
      CHECK_NEAR(p[c], pk1[i][c], 0.5e-6);
      CHECK_NEAR(p[12 + c], c7[i][c], 0.5e-6);
    }
  }
  /* peaks of the driving forces over the samples */
  const double peak[4] = {-7350.91, 95379.52, 38084.67, -8384.69};
  const double tpeak[4] = {3.67, 0.41, 0.38, 10.70};
  for (int k = 0; k < 4; k++) {
    CHECK_NEAR(r.summary.drive[k].peak, peak[k], 0.5e-2);
    CHECK_NEAR(r.summary.drive[k].t, tpeak[k], 1e-9);
  }
  printf("    iterations %.3f (max %d), engine %.1f ms, equilibrium residual %.3g\n",
         r.summary.iter_mean, r.summary.iter_max, r.summary.engine_ms,
         r.summary.equilibrium_residual);
  cd_result_free(&r);
  cd_data_free(d);
  cd_model_free(m);
}

/* Natural frequencies of paper-crane.expected.md (drives locked), given to
 * 5 decimals: the finite-difference Hessian is accurate to ~1e-8 relative,
 * so they must agree to the printed digits (half a unit of the last). */
TEST(reference_natural_frequencies) {
  cd_model *m = tu_reference_model();
  if (!m) return;
  cd_data *d = cd_data_new(m);
  const double want[8] = {0.24600, 0.36584, 0.83137, 0.86556, 1.14431, 1.16261, 2.01516, 3.34632};
  int n = 0;
  double f[T_MAX_COORDS];
  cd_failure fail = {0};
  CHECK(cd_modes(m, d, &n, f, NULL, NULL, &fail) == CD_OK);
  CHECK(n == 8);
  for (int k = 0; k < n && k < 8; k++) CHECK_NEAR(f[k], want[k], 0.5e-5);
  cd_data_free(d);
  cd_model_free(m);
}
