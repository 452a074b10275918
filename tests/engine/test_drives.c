/* Drive profiles: positions and velocities are the exact integrals of the
 * accelerations (checked by an independent fine quadrature), the ends are as
 * the contract says, and the jumps are found at their exact times. */
#include <math.h>
#include <stdlib.h>

#include "model.h"
#include "test.h"

/* Integrates qdd(t) from t = 0 with the midpoint rule on n steps. The error
 * is O(h^2) per unit time (h = 1e-5 s: below 1e-9 here) where the cells do
 * not straddle a jump of qdd: the callers put every jump on a cell boundary. */
static void integrate(const cd_profile *p, double t_end, int n, double *q, double *qd) {
  double x, v, a;
  cd_profile_eval(p, 0, +1, &x, &v, &a);
  const double h = t_end / n;
  for (int i = 0; i < n; i++) {
    double xm, vm, am;
    cd_profile_eval(p, (i + 0.5) * h, +1, &xm, &vm, &am);
    x += v * h + 0.5 * am * h * h;
    v += am * h;
  }
  *q = x, *qd = v;
}

static void check_integral(const cd_profile *p, double t) {
  double q, qd, a, qi, qdi;
  cd_profile_eval(p, t, +1, &q, &qd, &a);
  integrate(p, t, (int)lround(t / 1e-5), &qi, &qdi);
  CHECK_NEAR(q, qi, 1e-8);
  CHECK_NEAR(qd, qdi, 1e-8);
}

TEST(drives_trapezoid_integrals_and_corners) {
  /* t0 = 0.3 and ramp 0.3: corner times not representable exactly */
  cd_profile p = {
      .kind = CD_PROFILE_TRAPEZOID, .from = 1, .to = -2, .t0 = 0.3, .t1 = 7.3, .ramp = 0.3};
  const double T = 7, ta = 0.3 * T, amax = -3 / (ta * (T - ta));
  /* the corners 0.3, 2.4, 5.2, 7.3 and these times are whole multiples of h */
  for (int k = 1; k < 16; k++) check_integral(&p, 0.5 * k);
  double q, qd, al, ar;
  cd_profile_eval(&p, p.t0 + ta, -1, &q, &qd, &al);
  cd_profile_eval(&p, p.t0 + ta, +1, &q, &qd, &ar);
  CHECK_NEAR(al, amax, 1e-15);
  CHECK_NEAR(ar, 0, 0);
  CHECK_NEAR(qd, amax * ta, 1e-12);
  cd_profile_eval(&p, 100, +1, &q, &qd, &ar);
  CHECK_NEAR(q, -2, 1e-12);
  CHECK_NEAR(qd, 0, 1e-12);
  cd_profile_eval(&p, 0.1, +1, &q, &qd, &ar);
  CHECK(q == 1 && qd == 0 && ar == 0);
}

TEST(drives_cycloidal_ends_and_integrals) {
  cd_profile p = {.kind = CD_PROFILE_CYCLOIDAL, .from = 0.5, .to = 2.0, .t0 = 1, .t1 = 4};
  for (double t = 0.5; t < 5; t += 0.61) check_integral(&p, t);
  double q, qd, a;
  cd_profile_eval(&p, 2.5, +1, &q, &qd, &a);
  CHECK_NEAR(q, 1.25, 1e-12);         /* half way: s - sin(2 pi s)/(2 pi) = 1/2 */
  CHECK_NEAR(qd, 1.5 / 3 * 2, 1e-12); /* peak rate 2 D / T */
}

TEST(drives_table_jumps_and_integrals) {
  double kt[] = {0.5, 1.5, 1.5, 3.0, 4.0};
  double ka[] = {0.0, 2.0, -1.0, -1.0, 0.5};
  cd_profile p = {.kind = CD_PROFILE_TABLE, .from = 0.2, .nknots = 5, .kt = kt, .kacc = ka};
  for (int k = 1; k < 12; k++) check_integral(&p, 0.5 * k);
  double q, qd, al, ar;
  cd_profile_eval(&p, 1.5, -1, &q, &qd, &al);
  cd_profile_eval(&p, 1.5, +1, &q, &qd, &ar);
  CHECK_NEAR(al, 2.0, 1e-15);
  CHECK_NEAR(ar, -1.0, 1e-15);
  cd_profile_eval(&p, 4.0, -1, &q, &qd, &al);
  cd_profile_eval(&p, 4.0, +1, &q, &qd, &ar);
  CHECK_NEAR(al, 0.5, 1e-15);
  CHECK_NEAR(ar, 0.0, 0);
  /* after the last knot it coasts at the final rate */
  double q5, qd5, a5;
  cd_profile_eval(&p, 5.0, +1, &q5, &qd5, &a5);
  CHECK_NEAR(qd5, qd, 1e-12);
  CHECK_NEAR(q5, q + qd, 1e-12);
}

/* The tabulated evaluation (bisection, O(log n)) gives the same bits as
 * integrating from the first knot, on both sides of every knot. */
TEST(drives_table_tabulated_equals_direct) {
  enum { N = 2001 };
  static double kt[N], ka[N];
  for (int i = 0; i < N; i++) {
    kt[i] = 0.2 + 0.004 * i - (i % 7 == 3 ? 0.004 : 0); /* some repeated knots */
    ka[i] = sin(0.37 * i) * (i % 5 ? 1.0 : -2.0);
  }
  for (int i = 1; i < N; i++)
    if (kt[i] < kt[i - 1]) kt[i] = kt[i - 1];
  cd_profile direct = {.kind = CD_PROFILE_TABLE, .from = 0.3, .nknots = N, .kt = kt, .kacc = ka};
  cd_profile tab = direct;
  CHECK(cd_profile_prepare(&tab) == 0 && tab.kx && tab.kv);
  int same = 1;
  for (int i = 0; i < N; i += 13)
    for (int side = -1; side <= 1; side += 2)
      for (int k = 0; k < 3; k++) {
        const double t = kt[i] + (k - 1) * 1e-3;
        double q1, v1, a1, q2, v2, a2;
        cd_profile_eval(&direct, t, side, &q1, &v1, &a1);
        cd_profile_eval(&tab, t, side, &q2, &v2, &a2);
        same &= q1 == q2 && v1 == v2 && a1 == a2;
      }
  double q1, v1, a1, q2, v2, a2;
  cd_profile_eval(&direct, 100, 1, &q1, &v1, &a1);
  cd_profile_eval(&tab, 100, 1, &q2, &v2, &a2);
  CHECK(same && q1 == q2 && v1 == v2 && a2 == 0);
  free(tab.kx);
  free(tab.kv);
}

TEST(drives_jump_list) {
  cd_spec s;
  CHECK(cd_spec_defaults(&s) == 0 && cd_spec_resize(&s, 3, 0, 0, 0) == 0);
  s.link[1].driven = 1;
  s.link[1].drive = (cd_profile){
      .kind = CD_PROFILE_TRAPEZOID, .from = 0, .to = 1, .t0 = 0, .t1 = 10, .ramp = 0.25};
  s.link[2].driven = 1;
  double kt[] = {1.0, 2.0, 2.0, 3.0};
  double ka[] = {1.0, 1.0, 0.0, 0.0};
  s.link[2].drive = (cd_profile){.kind = CD_PROFILE_TABLE, .nknots = 4, .kt = kt, .kacc = ka};
  double *j = NULL;
  const int n = cd_drives_jumps(&s, 9.0, &j);
  /* trapezoid: 2.5, 7.5 (0 is the start, 10 after t_end); table: 1 (0 -> 1),
   * 2 (1 -> 0); the knot at 3 carries no jump */
  const double want[] = {1.0, 2.0, 2.5, 7.5};
  CHECK(n == 4);
  for (int i = 0; i < n && i < 4; i++) CHECK_NEAR(j[i], want[i], 0);
  free(j);
  s.link[2].drive.kt = s.link[2].drive.kacc = NULL; /* the test's own */
  cd_spec_free(&s);
}
