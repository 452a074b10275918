/* Drive profiles (the kinematic inputs of eq. 4): position, velocity and
 * acceleration of a prescribed coordinate, and the times where the
 * acceleration jumps (step boundaries of the integrator). */
#include "model.h"

#include <math.h>
#include <stdlib.h>

/* Is t in the segment that ends at b (side < 0) rather than the next one? */
static int before(double t, double b, int side) { return side < 0 ? t <= b : t < b; }

/* Corner times of a trapezoid: start, end of acceleration, start of
 * deceleration, end. The jump list uses the same expressions, so that a step
 * boundary at a corner compares equal to it. */
static void trapezoid_corners(const cd_profile *p, double c[4]) {
  const double ta = p->ramp * (p->t1 - p->t0);
  c[0] = p->t0, c[1] = p->t0 + ta, c[2] = p->t1 - ta, c[3] = p->t1;
}

/* Trapezoid: constant acceleration for ramp*T, coasting, constant
 * deceleration for ramp*T; a_max = (to - from) / (ramp T (T - ramp T)). */
static double trapezoid_peak(const cd_profile *p) {
  const double T = p->t1 - p->t0, ta = p->ramp * T;
  return (p->to - p->from) / (ta * (T - ta));
}

static void trapezoid(const cd_profile *p, double t, int side, double *q, double *qd, double *qdd) {
  const double ta = p->ramp * (p->t1 - p->t0), a = trapezoid_peak(p);
  double c[4];
  trapezoid_corners(p, c);
  if (before(t, c[0], side)) {
    *q = p->from, *qd = 0, *qdd = 0;
  } else if (before(t, c[1], side)) {
    const double s = t - p->t0;
    *q = p->from + 0.5 * a * s * s, *qd = a * s, *qdd = a;
  } else if (before(t, c[2], side)) {
    const double s = t - p->t0;
    *q = p->from + 0.5 * a * ta * ta + a * ta * (s - ta), *qd = a * ta, *qdd = 0;
  } else if (before(t, c[3], side)) {
    const double r = p->t1 - t;
    *q = p->to - 0.5 * a * r * r, *qd = a * r, *qdd = -a;
  } else {
    *q = p->to, *qd = 0, *qdd = 0;
  }
}

/* Cycloidal: s - sin(2 pi s) / (2 pi), s = (t - t0) / T; no jumps. */
static void cycloidal(const cd_profile *p, double t, double *q, double *qd, double *qdd) {
  const double T = p->t1 - p->t0, D = p->to - p->from;
  if (t <= p->t0) {
    *q = p->from, *qd = 0, *qdd = 0;
  } else if (t >= p->t1) {
    *q = p->to, *qd = 0, *qdd = 0;
  } else {
    const double s = (t - p->t0) / T, w = 2 * M_PI;
    *q = p->from + D * (s - sin(w * s) / w);
    *qd = D / T * (1 - cos(w * s));
    *qdd = D / (T * T) * w * sin(w * s);
  }
}

/* Position x and rate v after s seconds of a segment starting at (x, v)
 * with acceleration a0 rising linearly by j per second. */
static void segment(double s, double a0, double j, double *x, double *v) {
  *x += *v * s + a0 * s * s / 2 + j * s * s * s / 6;
  *v += a0 * s + j * s * s / 2;
}

/* Table: piecewise linear acceleration through the knots, zero outside,
 * integrated exactly from `from` at rest. With the knots tabulated
 * (cd_profile_prepare) the segment is found by bisection. */
static void table(const cd_profile *p, double t, int side, double *q, double *qd, double *qdd) {
  const int n = p->nknots;
  if (n == 0 || before(t, p->kt[0], side)) {
    *q = p->from, *qd = 0, *qdd = 0;
    return;
  }
  double x = p->from, v = 0;
  if (p->kx) {
    /* first knot j past t (side >= 0: kt[j] > t; side < 0: kt[j] >= t) */
    int lo = 0, hi = n;
    while (lo < hi) {
      const int mid = (lo + hi) / 2;
      if (before(t, p->kt[mid], side))
        hi = mid;
      else
        lo = mid + 1;
    }
    if (lo == n) {
      *q = p->kx[n - 1] + p->kv[n - 1] * (t - p->kt[n - 1]), *qd = p->kv[n - 1], *qdd = 0;
      return;
    }
    const int i = lo - 1;
    const double h = p->kt[i + 1] - p->kt[i], s = t - p->kt[i];
    const double jerk = (p->kacc[i + 1] - p->kacc[i]) / h;
    x = p->kx[i], v = p->kv[i];
    segment(s, p->kacc[i], jerk, &x, &v);
    *q = x, *qd = v, *qdd = p->kacc[i] + jerk * s;
    return;
  }
  for (int i = 0; i + 1 < n; i++) {
    const double h = p->kt[i + 1] - p->kt[i];
    if (h <= 0) continue;
    const double a0 = p->kacc[i], jerk = (p->kacc[i + 1] - a0) / h;
    if (before(t, p->kt[i + 1], side)) {
      const double s = t - p->kt[i];
      segment(s, a0, jerk, &x, &v);
      *q = x, *qd = v, *qdd = a0 + jerk * s;
      return;
    }
    segment(h, a0, jerk, &x, &v);
  }
  /* after the last knot: coast */
  *q = x + v * (t - p->kt[n - 1]), *qd = v, *qdd = 0;
}

int cd_profile_prepare(cd_profile *p) {
  if (p->kind != CD_PROFILE_TABLE || p->nknots == 0 || p->kx) return 0;
  const int n = p->nknots;
  p->kx = malloc(sizeof(double) * n);
  p->kv = malloc(sizeof(double) * n);
  if (!p->kx || !p->kv) {
    free(p->kx), free(p->kv);
    p->kx = p->kv = NULL;
    return -1;
  }
  double x = p->from, v = 0;
  p->kx[0] = x, p->kv[0] = v;
  for (int i = 0; i + 1 < n; i++) {
    const double h = p->kt[i + 1] - p->kt[i];
    if (h > 0) segment(h, p->kacc[i], (p->kacc[i + 1] - p->kacc[i]) / h, &x, &v);
    p->kx[i + 1] = x, p->kv[i + 1] = v;
  }
  return 0;
}

void cd_profile_eval(const cd_profile *p, double t, int side, double *q, double *qd, double *qdd) {
  switch (p->kind) {
  case CD_PROFILE_TRAPEZOID: trapezoid(p, t, side, q, qd, qdd); return;
  case CD_PROFILE_CYCLOIDAL: cycloidal(p, t, q, qd, qdd); return;
  case CD_PROFILE_TABLE: table(p, t, side, q, qd, qdd); return;
  default: *q = p->from, *qd = 0, *qdd = 0; return;
  }
}

/* The acceleration just before t (what a Newmark step ending at t
 * prescribes) and the interval (*lo, *hi] of such times over which it is
 * the same: a trapezoid's segment between its corners, taken without its
 * position and rate; for the other profiles the acceleration from
 * cd_profile_eval and the interval [t, t]. */
double cd_profile_acc_before(const cd_profile *p, double t, double *lo, double *hi) {
  if (p->kind == CD_PROFILE_TRAPEZOID) {
    double c[4];
    trapezoid_corners(p, c);
    int i = 0; /* segment (c[i-1], c[i]], with c[-1] = -inf and c[4] = inf */
    while (i < 4 && t > c[i]) i++;
    *lo = i > 0 ? c[i - 1] : -INFINITY;
    *hi = i < 4 ? c[i] : INFINITY;
    return i == 1 ? trapezoid_peak(p) : i == 3 ? -trapezoid_peak(p) : 0;
  }
  double q, qd, qdd;
  cd_profile_eval(p, t, -1, &q, &qd, &qdd);
  *lo = *hi = t;
  return qdd;
}

static int cmp_double(const void *a, const void *b) {
  const double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Candidate jump times of one profile (where the acceleration may jump). */
static int profile_jumps(const cd_profile *p, double *out, int cap) {
  int n = 0;
  if (p->kind == CD_PROFILE_TRAPEZOID) {
    double c[4];
    trapezoid_corners(p, c);
    for (int i = 0; i < 4 && n < cap; i++) out[n++] = c[i];
  } else if (p->kind == CD_PROFILE_TABLE) {
    for (int i = 0; i < p->nknots && n < cap; i++) out[n++] = p->kt[i];
  }
  return n;
}

/* Sorted unique times in (0, t_end] where some drive's acceleration jumps.
 * Returns the count (-1 out of memory); *jumps is malloc'd (or NULL when
 * there are none). */
int cd_drives_jumps(const cd_spec *s, double t_end, double **jumps) {
  int cap = 0;
  for (int p = 1; p < s->nlink; p++)
    if (s->link[p].driven) cap += 4 + s->link[p].drive.nknots;
  *jumps = NULL;
  if (cap == 0) return 0;
  double *c = malloc(sizeof(double) * cap), *out = malloc(sizeof(double) * cap);
  if (!c || !out) {
    free(c), free(out);
    return -1;
  }
  int nc = 0;
  for (int p = 1; p < s->nlink; p++) {
    const cd_link_spec *l = &s->link[p];
    if (!l->driven) continue;
    const int k = profile_jumps(&l->drive, c + nc, cap - nc);
    /* keep the real jumps in (0, t_end]: left and right values differ */
    int kept = 0;
    for (int i = 0; i < k; i++) {
      const double tj = c[nc + i];
      double q, qd, al, ar;
      cd_profile_eval(&l->drive, tj, -1, &q, &qd, &al);
      cd_profile_eval(&l->drive, tj, +1, &q, &qd, &ar);
      if (al != ar && tj > 0 && tj <= t_end) c[nc + kept++] = tj;
    }
    nc += kept;
  }
  qsort(c, nc, sizeof(double), cmp_double);
  int n = 0;
  for (int i = 0; i < nc; i++)
    if (n == 0 || c[i] > out[n - 1]) out[n++] = c[i];
  free(c);
  if (n == 0) {
    free(out);
    out = NULL;
  }
  *jumps = out;
  return n;
}
