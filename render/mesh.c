/* Triangle meshes of the shapes (unit sizes), shared by the GL drawing
 * and the glTF writer: interleaved normal and position floats,
 * counter-clockwise outward faces. Pure: no GL. */
#include "render_int.h"

#include <math.h>
#include <stdlib.h>

enum { CYL_SEG = 32, SPH_SEG = 24, SPH_RING = 14, PER_TURN = 28, AROUND = 8 };

/* Appends a vertex with normal to m (storage sized by the caller). */
static void vtx(cd_mesh *m, double nx, double ny, double nz, double x, double y, double z) {
  float *p = m->v + 6 * m->n++;
  p[0] = (float)nx, p[1] = (float)ny, p[2] = (float)nz;
  p[3] = (float)x, p[4] = (float)y, p[5] = (float)z;
}

/* Unit cube [-0.5, 0.5]^3, counter-clockwise outward faces. */
int cd_mesh_cube(cd_mesh *m) {
  m->v = malloc(sizeof(float) * 6 * 36);
  if (!m->v) return -1;
  m->n = 0;
  for (int ax = 0; ax < 3; ax++)
    for (int sgn = -1; sgn <= 1; sgn += 2) {
      int a = (ax + 1) % 3, b = (ax + 2) % 3;
      double c[4][2] = {{-0.5, -0.5}, {0.5, -0.5}, {0.5, 0.5}, {-0.5, 0.5}};
      static const int idx[6] = {0, 1, 2, 0, 2, 3};
      for (int k = 0; k < 6; k++) {
        int i = sgn > 0 ? idx[k] : idx[5 - k];
        double p[3], n[3] = {0, 0, 0};
        p[ax] = 0.5 * sgn;
        p[a] = c[i][0];
        p[b] = c[i][1];
        n[ax] = sgn;
        vtx(m, n[0], n[1], n[2], p[0], p[1], p[2]);
      }
    }
  return 0;
}

/* Unit cylinder: radius 1, z from 0 to 1, with caps. */
int cd_mesh_cylinder(cd_mesh *m) {
  m->v = malloc(sizeof(float) * 6 * CYL_SEG * 12);
  if (!m->v) return -1;
  m->n = 0;
  for (int i = 0; i < CYL_SEG; i++) {
    double a0 = 2 * M_PI * i / CYL_SEG, a1 = 2 * M_PI * (i + 1) / CYL_SEG;
    double c0 = cos(a0), s0 = sin(a0), c1 = cos(a1), s1 = sin(a1);
    vtx(m, c0, s0, 0, c0, s0, 0);
    vtx(m, c1, s1, 0, c1, s1, 0);
    vtx(m, c1, s1, 0, c1, s1, 1);
    vtx(m, c0, s0, 0, c0, s0, 0);
    vtx(m, c1, s1, 0, c1, s1, 1);
    vtx(m, c0, s0, 0, c0, s0, 1);
    vtx(m, 0, 0, 1, 0, 0, 1);
    vtx(m, 0, 0, 1, c0, s0, 1);
    vtx(m, 0, 0, 1, c1, s1, 1);
    vtx(m, 0, 0, -1, 0, 0, 0);
    vtx(m, 0, 0, -1, c1, s1, 0);
    vtx(m, 0, 0, -1, c0, s0, 0);
  }
  return 0;
}

/* Unit cone: base radius 1 at z = 0 (capped), tip at z = 1. */
int cd_mesh_cone(cd_mesh *m) {
  m->v = malloc(sizeof(float) * 6 * CYL_SEG * 6);
  if (!m->v) return -1;
  m->n = 0;
  const double k = 1 / sqrt(2.0); /* the side's normal: 45 degrees up */
  for (int i = 0; i < CYL_SEG; i++) {
    double a0 = 2 * M_PI * i / CYL_SEG, a1 = 2 * M_PI * (i + 1) / CYL_SEG;
    double c0 = cos(a0), s0 = sin(a0), c1 = cos(a1), s1 = sin(a1);
    vtx(m, k * c0, k * s0, k, c0, s0, 0);
    vtx(m, k * c1, k * s1, k, c1, s1, 0);
    vtx(m, k * cos(0.5 * (a0 + a1)), k * sin(0.5 * (a0 + a1)), k, 0, 0, 1);
    vtx(m, 0, 0, -1, 0, 0, 0);
    vtx(m, 0, 0, -1, c1, s1, 0);
    vtx(m, 0, 0, -1, c0, s0, 0);
  }
  return 0;
}

/* Unit sphere from rings and segments. */
int cd_mesh_sphere(cd_mesh *m) {
  m->v = malloc(sizeof(float) * 6 * SPH_SEG * SPH_RING * 6);
  if (!m->v) return -1;
  m->n = 0;
  for (int r = 0; r < SPH_RING; r++) {
    double t0 = M_PI * r / SPH_RING, t1 = M_PI * (r + 1) / SPH_RING;
    for (int i = 0; i < SPH_SEG; i++) {
      double a0 = 2 * M_PI * i / SPH_SEG, a1 = 2 * M_PI * (i + 1) / SPH_SEG;
      double p[4][3] = {{sin(t0) * cos(a0), sin(t0) * sin(a0), cos(t0)},
                        {sin(t1) * cos(a0), sin(t1) * sin(a0), cos(t1)},
                        {sin(t1) * cos(a1), sin(t1) * sin(a1), cos(t1)},
                        {sin(t0) * cos(a1), sin(t0) * sin(a1), cos(t0)}};
      static const int idx[6] = {0, 1, 2, 0, 2, 3};
      for (int k = 0; k < 6; k++) {
        const double *q = p[idx[k]];
        vtx(m, q[0], q[1], q[2], q[0], q[1], q[2]);
      }
    }
  }
  return 0;
}

/* Floats cd_mesh_spring writes for a spring of `turns` turns. */
size_t cd_mesh_spring_floats(double turns) {
  int nseg = (int)ceil(turns * PER_TURN) + 2 * PER_TURN / 2;
  return (size_t)nseg * AROUND * 6 * 6;
}

/* Helix tube of a spring in its own frame (z from 0 to L) into p (sized by
 * cd_mesh_spring_floats); returns the vertex count. */
int cd_mesh_spring(float *p, double R, double L, double turns, double wire) {
  int nseg = (int)ceil(turns * PER_TURN) + 2 * PER_TURN / 2;
  cd_mesh m = {p, 0};
  /* flat end coils: half a turn at each end with no pitch */
  double endturn = 0.5, total = turns + 2 * endturn;
  for (int s = 0; s < nseg; s++) {
    double pos[2][3], tan[2][3], nrm[2][3], bin[2][3];
    for (int e = 0; e < 2; e++) {
      double u = (double)(s + e) / nseg * total; /* turns along the wire */
      double a = 2 * M_PI * u, z, dz;
      double lo = wire, hi = L - wire;
      if (u < endturn)
        z = lo, dz = 0;
      else if (u > total - endturn)
        z = hi, dz = 0;
      else
        z = lo + (hi - lo) * (u - endturn) / turns, dz = (hi - lo) / turns / (2 * M_PI);
      pos[e][0] = R * cos(a), pos[e][1] = R * sin(a), pos[e][2] = z;
      double t[3] = {-R * sin(a), R * cos(a), dz},
             tn = sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
      for (int i = 0; i < 3; i++) tan[e][i] = t[i] / tn;
      nrm[e][0] = cos(a), nrm[e][1] = sin(a), nrm[e][2] = 0; /* outward, ~orthogonal to t */
      bin[e][0] = tan[e][1] * nrm[e][2] - tan[e][2] * nrm[e][1];
      bin[e][1] = tan[e][2] * nrm[e][0] - tan[e][0] * nrm[e][2];
      bin[e][2] = tan[e][0] * nrm[e][1] - tan[e][1] * nrm[e][0];
    }
    for (int k = 0; k < AROUND; k++) {
      double q[4][6];
      for (int c = 0; c < 4; c++) {
        int e = (c == 1 || c == 2), kk = k + (c >= 2);
        double b = 2 * M_PI * kk / AROUND, cb = cos(b), sb = sin(b);
        for (int i = 0; i < 3; i++) {
          double n = cb * nrm[e][i] + sb * bin[e][i];
          q[c][i] = n;
          q[c][3 + i] = pos[e][i] + wire * n;
        }
      }
      static const int idx[6] = {0, 2, 1, 0, 3, 2};
      for (int i = 0; i < 6; i++) {
        const double *v = q[idx[i]];
        vtx(&m, v[0], v[1], v[2], v[3], v[4], v[5]);
      }
    }
  }
  return m.n;
}
