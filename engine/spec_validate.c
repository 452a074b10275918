/* Rules of a crane spec that need more than one field or some arithmetic:
 * inertia tensors, support stiffness, sampling, step limit, stability. */
#include "cranedyn.h"

#include <math.h>

#include "spec_read.h"

/* Default cap on t_end / dt when the caller gives no limit. */
static const double DEFAULT_MAX_STEPS = 1e8;

/* One Jacobi rotation zeroing a[p][q] of the symmetric 3x3 matrix a. */
static void jacobi_rotate(double a[3][3], int p, int q) {
  if (a[p][q] == 0) return;
  double th = (a[q][q] - a[p][p]) / (2 * a[p][q]);
  double t = fabs(th) > 1e150 ? 1 / (2 * th) : (th >= 0 ? 1 : -1) / (fabs(th) + sqrt(th * th + 1));
  double c = 1 / sqrt(t * t + 1), s = t * c, tau = s / (1 + c);
  double apq = a[p][q];
  a[p][p] -= t * apq;
  a[q][q] += t * apq;
  a[p][q] = a[q][p] = 0;
  for (int r = 0; r < 3; r++) {
    if (r == p || r == q) continue;
    double g = a[r][p], h = a[r][q];
    a[r][p] = a[p][r] = g - s * (h + g * tau);
    a[r][q] = a[q][r] = h + s * (g - h * tau);
  }
}

/* Eigenvalues of [[Ixx,Ixy,Ixz],[Ixy,Iyy,Iyz],[Ixz,Iyz,Izz]], ascending
 * (cyclic Jacobi: converges quadratically, a few sweeps suffice). */
void cd_spec_principal_moments(const double I[6], double lam[3]) {
  double a[3][3] = {{I[0], I[3], I[4]}, {I[3], I[1], I[5]}, {I[4], I[5], I[2]}};
  for (int sweep = 0; sweep < 50; sweep++) {
    double off = fabs(a[0][1]) + fabs(a[0][2]) + fabs(a[1][2]);
    double diag = fabs(a[0][0]) + fabs(a[1][1]) + fabs(a[2][2]);
    if (off == 0 || off <= 1e-300 || off < 1e-18 * diag) break;
    jacobi_rotate(a, 0, 1);
    jacobi_rotate(a, 0, 2);
    jacobi_rotate(a, 1, 2);
  }
  lam[0] = a[0][0];
  lam[1] = a[1][1];
  lam[2] = a[2][2];
  for (int i = 0; i < 2; i++)
    for (int j = 0; j < 2 - i; j++)
      if (lam[j] > lam[j + 1]) {
        double t = lam[j];
        lam[j] = lam[j + 1];
        lam[j + 1] = t;
      }
}

/* Positive (semi-)definite and I1 + I2 >= I3 for the principal moments. */
void cd_spec_check_inertia(rd *r, const char *path, const double I[6], int definite) {
  double lam[3];
  cd_spec_principal_moments(I, lam);
  /* The moments carry the rounding of the Jacobi rotations, a few ulp of the
   * largest; 1e-12 of it (~4500 ulp) lets a tensor exactly on a boundary (a
   * point mass, a flat plate with I3 = I1 + I2) pass and nothing else. */
  double tol = 1e-12 * fabs(lam[2]);
  if (definite ? !(lam[0] > tol) : !(lam[0] >= -tol)) {
    cd_errors_add(r->err, path, "inertia not positive %s (principal moments %.6g, %.6g, %.6g)",
                  definite ? "definite" : "semi-definite", lam[0], lam[1], lam[2]);
    return;
  }
  if (lam[0] + lam[1] < lam[2] - tol)
    cd_errors_add(r->err, path,
                  "inertia violates the triangle inequality (I1 + I2 >= I3 "
                  "for the principal moments; here %.6g + %.6g < %.6g)",
                  lam[0], lam[1], lam[2]);
}

/* Rules between fields; each runs only on fields that were read. */
void cd_spec_check(rd *r, const cd_spec *s, const cd_spec_limits *lim, const sr_given *g) {
  if (s->support == CD_SUPPORT_FLEXIBLE && !g->sdes_bad) {
    int stiff = 0;
    for (int k = 0; k < s->nsde; k++)
      for (int i = 0; i < 3; i++)
        if (s->sde[k].e[i].present && s->sde[k].e[i].c > 0) stiff = 1;
    if (!stiff)
      cd_errors_add(r->err, "base.sdes",
                    "a flexible support needs at least one SDE element with "
                    "c > 0");
  }
  if (s->dt > 0 && s->output_dt > 0 && s->output_dt < s->dt)
    cd_errors_add(r->err, "simulation.output_dt", "must be >= dt");
  if (s->dt > 0 && s->t_end > 0) {
    double limit = lim && lim->max_steps > 0 ? lim->max_steps : DEFAULT_MAX_STEPS;
    double steps = s->t_end / s->dt;
    if (steps > limit)
      cd_errors_add(r->err, "simulation.dt", "t_end / dt = %.0f steps, more than the limit of %.0f",
                    steps, limit);
  }
  /* unconditional stability of Newmark's method (and HHT's) */
  const char *ip = "simulation.integrator";
  if (!(s->gamma >= 0.5)) {
    sr_fail(r, ip, "gamma", "must be >= 1/2 (stability)");
  } else {
    double bmin = (s->gamma + 0.5) * (s->gamma + 0.5) / 4;
    /* HHT's default beta equals this bound exactly in exact arithmetic;
     * the two roundings may leave it an ulp or two below (1e-12 relative) */
    if (!(s->beta >= bmin * (1 - 1e-12)))
      sr_fail(r, ip, "beta", "must be >= (gamma + 1/2)^2 / 4 = %.17g (stability)", bmin);
  }
}
