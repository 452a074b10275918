/* The base on its springs: vertical and rocking frequencies of a symmetric
 * layout (free vibration and the eigenproblem at the equilibrium) against
 * the analytic ones, and the flexible base converging to the rigid one as
 * the SDEs stiffen. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "test_physics_util.h"

/* Symmetric layout: base mass MB (com on its z axis at ZB), a column on
 * the same axis (its inertia symmetric about it), held by a drive; four z
 * springs C at (+-SX, +-SY) acting at height ZS in the base frame. No
 * horizontal springs: x, y and psi are free (zero frequency), so a rocking
 * mode turns about the total centre of mass. */
#define MB 10000.0
#define ZB 0.2
#define MC 600.0
#define ZC 0.5 /* column com in the base frame: d = 1.0, com z = -0.5 */
#define SX 1.5
#define SY 2.5
#define ZS -0.5
#define CZ 5e5
#define G 9.81

static const char *const layout_json =
    "{\"gravity\": 9.81,"
    " \"base\": {\"support\": \"flexible\", \"angles\": \"large\", \"mass\": 10000,"
    "  \"com\": [0, 0, 0.2], \"inertia\": [20000, 8000, 25000, 0, 0, 0],"
    "  \"sdes\": ["
    "   {\"name\": \"E1\", \"at\": [1.5, 2.5, -0.3], \"z\": {\"c\": 5e5, \"b\": 0, \"point\": [0, "
    "0, -0.2]}},"
    "   {\"name\": \"E2\", \"at\": [-1.5, 2.5, -0.3], \"z\": {\"c\": 5e5, \"b\": 0, \"point\": [0, "
    "0, -0.2]}},"
    "   {\"name\": \"E3\", \"at\": [-1.5, -2.5, -0.3], \"z\": {\"c\": 5e5, \"b\": 0, \"point\": "
    "[0, 0, -0.2]}},"
    "   {\"name\": \"E4\", \"at\": [1.5, -2.5, -0.3], \"z\": {\"c\": 5e5, \"b\": 0, \"point\": [0, "
    "0, -0.2]}}]},"
    " \"links\": [{\"name\": \"column\", \"joint\": \"revolute\","
    "  \"dh\": {\"a\": 0, \"alpha\": 0, \"d\": 1.0, \"theta\": 0},"
    "  \"mass\": 600, \"com\": [0, 0, -0.5], \"inertia\": [100, 100, 20, 0, 0, 0],"
    "  \"drive\": {\"profile\": \"trapezoid\", \"from\": 30, \"to\": 30, \"t0\": 0, \"t1\": 1, "
    "\"ramp\": 0.25}}],"
    " \"points\": [{\"name\": \"top\", \"link\": \"column\", \"at\": [0, 0, 0]}],"
    " \"simulation\": {\"t_end\": 0.001, \"dt\": 0.001, \"output_dt\": 0.001,"
    "  \"initial_state\": \"equilibrium\"}}";

/* Analytic squared frequencies: vertical sum c / M; rocking about x (y)
 * (sum c y^2 - M g (z_com - z_s)) / I_x,com: the springs' moment less the
 * overturning of the preload (the weight) acting at ZS below the com. */
static void analytic(double w2[3]) {
  const double M = MB + MC, zc = (MB * ZB + MC * ZC) / M;
  const double Ix = 20000 + 100 + MB * (ZB - zc) * (ZB - zc) + MC * (ZC - zc) * (ZC - zc);
  const double Iy = 8000 + 100 + MB * (ZB - zc) * (ZB - zc) + MC * (ZC - zc) * (ZC - zc);
  w2[0] = 4 * CZ / M;
  w2[1] = (4 * CZ * SY * SY - M * G * (zc - ZS)) / Ix; /* phi, about x */
  w2[2] = (4 * CZ * SX * SX - M * G * (zc - ZS)) / Iy; /* theta, about y */
}

TEST(physics_base_frequencies) {
  cd_model *m = pu_model_text(layout_json);
  if (!m) return;
  cd_data *d = cd_data_new(m);
  cd_result r;
  CHECK(cd_simulate(m, d, &r, NULL) == CD_OK);
  double w2[3];
  analytic(w2);
  const double zc = (MB * ZB + MC * ZC) / (MB + MC);
  /* equilibrium state (t = 0 of the run) */
  double qe[T_MAX_COORDS];
  pu_from_full(m, r.q, qe);
  cd_result_free(&r);

  /* eigenproblem at the equilibrium, drives locked: three zeros (x, y,
   * psi) and the three modes; K by central differences (1e-10 relative) */
  double K[T_MAX_COORDS * T_MAX_COORDS], M[T_MAX_COORDS * T_MAX_COORDS];
  double w[T_MAX_COORDS], V[T_MAX_COORDS * T_MAX_COORDS];
  cd_equilibrium_matrices(m, d, qe, K, M);
  CHECK(m->nfree == 6);
  CHECK(cd_gen_eig(K, M, m->nfree, w, V, d->eig) == 0);
  /* zero modes: |w| below rounding of K (1e-9 of the largest entry ~1e7,
   * over masses ~1e4) */
  for (int i = 0; i < 3; i++) CHECK_MSG(fabs(w[i]) < 1e-6, "zero mode %d: w = %.3g", i, w[i]);
  /* ascending: vertical (189), rocking about y (543), about x (616) */
  const double we[3] = {w[3], w[5], w[4]};

  /* free vibration from the equilibrium: small velocities of z, phi and
   * theta; the base's x, y rates cancel the com's drift (w x z_com) */
  const double vz = 0.01, vphi = 0.01, vth = 0.01, h = 1e-3;
  memcpy(d->q, qe, sizeof(double) * m->nq);
  memset(d->qd, 0, sizeof(double) * m->nq);
  d->qd[2] = vz, d->qd[5] = vphi, d->qd[4] = vth;
  d->qd[1] = vphi * zc, d->qd[0] = -vth * zc;
  d->t = 0;
  cd_solve_acc(m, d, 0, +1);
  enum { NSTEP = 5000 };
  double *t = malloc(sizeof(double) * (NSTEP + 1)), *y = malloc(sizeof(double) * 3 * (NSTEP + 1));
  cd_failure fail = {0};
  t[0] = 0, y[0] = d->q[2], y[1] = d->q[5], y[2] = d->q[4];
  for (int k = 1; k <= NSTEP; k++) {
    CHECK(cd_newmark_step(m, d, k * h, &fail) == CD_OK);
    t[k] = d->t, y[3 * k] = d->q[2], y[3 * k + 1] = d->q[5], y[3 * k + 2] = d->q[4];
  }
  const double y0[3] = {qe[2], qe[5], qe[4]};
  static const char *const name[3] = {"vertical", "rocking x", "rocking y"};
  for (int i = 0; i < 3; i++) {
    int nc;
    const double T = pu_period(t, y + i, NSTEP + 1, 3, y0[i], &nc);
    /* Newmark (1/4, 1/2) has the exact discrete frequency tan(W h/2) =
     * w h/2 for a linear oscillator: undo it */
    const double wrun = 2 / h * tan(M_PI / T * h);
    const double wa = sqrt(w2[i]);
    printf("    %-9s analytic %.6f Hz, eigen %.6f Hz (%.1e), run %.6f Hz (%.1e, %d cycles)\n",
           name[i], wa / (2 * M_PI), sqrt(we[i]) / (2 * M_PI), sqrt(we[i]) / wa - 1,
           wrun / (2 * M_PI), wrun / wa - 1, nc);
    /* eigen: K to 1e-10 relative, so w to 1e-7 with margin */
    CHECK_NEAR(sqrt(we[i]), wa, 1e-7 * wa);
    /* run: amplitudes ~4e-4 rad and 0.7 mm make nonlinear shifts ~1e-7;
     * linear zero-crossing interpolation over 1 ms errs ~(w h)^2 h / 6 per
     * crossing (~1e-7 s over >= 8 cycles): 1e-5 */
    CHECK(nc >= 8);
    CHECK_NEAR(wrun, wa, 1e-5 * wa);
  }
  free(t);
  free(y);
  cd_data_free(d);
  cd_model_free(m);
}

/* Reference manoeuvre over 6 s with the SDE stiffness scaled by cs
 * (cs = 0: rigid base). Returns the points (n x npoint x 3), *n samples. */
static double *manoeuvre_points(double cs, int *n, int *np) {
  cJSON *root = pu_ref_json();
  if (cs > 0)
    pu_scale_sdes(root, cs, 0);
  else
    pu_set_str(cJSON_GetObjectItem(root, "base"), "support", "rigid");
  pu_set_num(cJSON_GetObjectItem(root, "simulation"), "t_end", 6);
  cd_model *m = pu_model(root);
  cJSON_Delete(root);
  if (!m) return NULL;
  cd_data *d = cd_data_new(m);
  cd_result r;
  CHECK(cd_simulate(m, d, &r, NULL) == CD_OK);
  *n = r.n, *np = r.npoint;
  double *p = malloc(sizeof(double) * r.n * r.npoint * 3);
  memcpy(p, r.points, sizeof(double) * r.n * r.npoint * 3);
  cd_result_free(&r);
  cd_data_free(d);
  cd_model_free(m);
  return p;
}

TEST(physics_stiff_supports_converge_to_rigid) {
  int n0, np, n;
  double *rigid = manoeuvre_points(0, &n0, &np);
  const double scale[3] = {10, 100, 1000};
  double err[3];
  for (int s = 0; s < 3; s++) {
    double *p = manoeuvre_points(scale[s], &n, &np);
    CHECK(n == n0);
    err[s] = 0;
    for (int i = 0; i < n * np; i++) {
      const double dx = p[3 * i] - rigid[3 * i], dy = p[3 * i + 1] - rigid[3 * i + 1],
                   dz = p[3 * i + 2] - rigid[3 * i + 2];
      err[s] = fmax(err[s], sqrt(dx * dx + dy * dy + dz * dz));
    }
    free(p);
  }
  printf("    max point distance to the rigid base: c x10 %.3e m, x100 %.3e m, x1000 %.3e m; "
         "ratios %.2f, %.2f\n",
         err[0], err[1], err[2], err[0] / err[1], err[1] / err[2]);
  /* deflections (static and dynamic) are force / c, so the distance falls
   * as 1/c: ratio 10 per decade, within 20 % for the O(1/c^2) part and
   * the phase of the undamped support vibration at the sampled peak */
  CHECK(err[0] / err[1] > 8 && err[0] / err[1] < 12);
  CHECK(err[1] / err[2] > 8 && err[1] / err[2] < 12);
  free(rigid);
}
