/* The charts of a run (and overlays of several runs) as cd_figure
 * descriptions: z of the tracked points, drive forces, support forces,
 * base motion, drive profiles. */
#include "render_int.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define RAD2DEG (180.0 / M_PI)

/* Adds a panel; its series are the ones added until the next panel. */
static cd_panel *panel(cd_figure *f, const char *title, const char *xlabel, const char *ylabel,
                       int zero) {
  if (f->npanel >= CD_CHART_MAX_PANELS) return NULL;
  cd_panel *p = &f->p[f->npanel++];
  memset(p, 0, sizeof *p);
  snprintf(p->title, sizeof p->title, "%s", title);
  snprintf(p->xlabel, sizeof p->xlabel, "%s", xlabel);
  snprintf(p->ylabel, sizeof p->ylabel, "%s", ylabel);
  p->zero_line = zero;
  p->first = f->ns;
  return p;
}

/* Adds a series to the last panel. */
static void series(cd_figure *f, const double *x, const double *y, int n, int ystride, double scale,
                   const double rgb[3], int run, const char *label) {
  if (f->npanel == 0) return;
  if (f->ns == f->caps) {
    const int cap = f->caps ? 2 * f->caps : 16;
    cd_series *more = realloc(f->s, sizeof *more * (size_t)cap);
    if (!more) {
      f->oom = 1;
      return;
    }
    f->s = more, f->caps = cap;
  }
  cd_series *s = &f->s[f->ns++];
  memset(s, 0, sizeof *s);
  s->x = x;
  s->y = y;
  s->n = n;
  s->xstride = 1;
  s->ystride = ystride;
  s->scale = scale;
  memcpy(s->color, rgb, sizeof s->color);
  s->dash = run;
  snprintf(s->label, sizeof s->label, "%s", run == 0 ? label : "");
  f->p[f->npanel - 1].count++;
}

/* Rows and columns for n panels. */
static void grid(cd_figure *f, int n) {
  f->cols = n <= 3 ? 1 : n <= 6 ? 2 : 3;
  f->rows = (n + f->cols - 1) / f->cols;
}

/* Largest |y * 1| of a strided series (for choosing kN over N). */
static double max_abs(const double *y, int n, int stride) {
  double m = 0;
  for (int i = 0; i < n; i++)
    if (isfinite(y[(size_t)i * stride])) m = fmax(m, fabs(y[(size_t)i * stride]));
  return m;
}

/* Is chain link `link` prismatic? */
static int is_prismatic(const cd_spec *s, int link) {
  return link > 0 && link < s->nlink && s->link[link].joint == CD_JOINT_PRISMATIC;
}

/* z(t) of every tracked point. */
static void fig_z(cd_figure *f, const cd_spec *const *sp, const cd_result *const *rs, int nr) {
  snprintf(f->title, sizeof f->title, "Height of the tracked points");
  panel(f, "z(t) in {O}", "time t [s]", "z [m]", 0);
  for (int r = 0; r < nr; r++)
    for (int k = 0; k < rs[r]->npoint && k < sp[r]->npoint; k++) {
      double rgb[3];
      cd_palette_series(k, rgb);
      series(f, rs[r]->t, rs[r]->points + 3 * k + 2, rs[r]->n, 3 * rs[r]->npoint, 1, rgb, r,
             sp[r]->point[k].name);
    }
  grid(f, 1);
}

/* P(t) of each drive on its own axis with its unit. */
static void fig_drives(cd_figure *f, const cd_spec *const *sp, const cd_result *const *rs, int nr) {
  snprintf(f->title, sizeof f->title, "Driving forces and moments");
  const cd_result *r0 = rs[0];
  for (int k = 0; k < r0->ndrive && k < CD_CHART_MAX_PANELS; k++) {
    int link = r0->drive_link[k];
    int pris = is_prismatic(sp[0], link);
    int kilo = max_abs(r0->P + k, r0->n, r0->ndrive) >= 5000;
    char title[96], yl[64];
    snprintf(title, sizeof title, "%s (%s)",
             link > 0 && link < sp[0]->nlink ? sp[0]->link[link].name : "?",
             pris ? "prismatic: force" : "revolute: moment");
    snprintf(yl, sizeof yl, "P [%s]", pris ? (kilo ? "kN" : "N") : (kilo ? "kN m" : "N m"));
    panel(f, title, "time t [s]", yl, 1);
    double rgb[3];
    cd_palette_link(link, rgb);
    for (int r = 0; r < nr; r++) {
      int kk = -1; /* the same drive (by link) in run r */
      for (int j = 0; j < rs[r]->ndrive; j++)
        if (rs[r]->drive_link[j] == link) kk = j;
      if (kk < 0) continue;
      series(f, rs[r]->t, rs[r]->P + kk, rs[r]->n, rs[r]->ndrive, kilo ? 1e-3 : 1, rgb, r, "");
    }
  }
  grid(f, f->npanel);
}

/* SDE forces per direction; the z panel first, with its zero line. */
static void fig_supports(cd_figure *f, const cd_spec *const *sp, const cd_result *const *rs,
                         int nr) {
  snprintf(f->title, sizeof f->title, "Forces in the support elements (negative z = compression)");
  static const char *dir[3] = {"z", "x", "y"};
  static const int axis[3] = {2, 0, 1};
  for (int d = 0; d < 3; d++) {
    char title[96], yl[64];
    snprintf(title, sizeof title, "%s elements%s", dir[d],
             d == 0 ? ": lift-off where a curve reaches 0" : "");
    snprintf(yl, sizeof yl, "F%s [kN]", dir[d]);
    panel(f, title, "time t [s]", yl, 1);
    for (int r = 0; r < nr; r++)
      for (int k = 0; k < rs[r]->nsde && k < sp[r]->nsde; k++) {
        double rgb[3];
        cd_palette_series(k, rgb);
        series(f, rs[r]->t, rs[r]->sde + 3 * k + axis[d], rs[r]->n, 3 * rs[r]->nsde, 1e-3, rgb, r,
               d == 0 ? sp[r]->sde[k].name : ""); /* one legend, in the first panel */
      }
  }
  if (rs[0]->nsde == 0)
    snprintf(f->note, sizeof f->note, "rigid support: the base carries no SDE forces");
  for (int d = 0; d < f->npanel; d++) {
    f->p[d].xmin = rs[0]->t[0], f->p[d].xmax = rs[0]->t[rs[0]->n - 1];
    if (f->p[d].count == 0)
      snprintf(f->p[d].message, sizeof f->p[d].message, "no support elements (rigid support)");
  }
  f->rows = 3;
  f->cols = 1;
}

/* Base displacement (mm) and tilt angles (deg) over time. */
static void fig_base(cd_figure *f, const cd_spec *const *sp, const cd_result *const *rs, int nr) {
  (void)sp;
  snprintf(f->title, sizeof f->title, "Motion of the base");
  static const char *nm[6] = {
      "x", "y", "z", "\u03c8 (psi, about z)", "\u03b8 (theta, about y)", "\u03c6 (phi, about x)"};
  panel(f, "Displacement of the base origin", "time t [s]", "displacement [mm]", 1);
  for (int r = 0; r < nr; r++)
    for (int i = 0; i < 3; i++) {
      double rgb[3];
      cd_palette_series(i, rgb);
      series(f, rs[r]->t, rs[r]->q + i, rs[r]->n, rs[r]->nfull, 1000, rgb, r, nm[i]);
    }
  panel(f, "Tilt angles of the base", "time t [s]", "angle [deg]", 1);
  for (int r = 0; r < nr; r++)
    for (int i = 3; i < 6; i++) {
      double rgb[3];
      cd_palette_series(i, rgb);
      series(f, rs[r]->t, rs[r]->q + i, rs[r]->n, rs[r]->nfull, RAD2DEG, rgb, r, nm[i]);
    }
  f->rows = 2;
  f->cols = 1;
}

/* Prescribed profiles: position, velocity, acceleration of every drive,
 * revolute ones in degrees and prismatic ones in metres in two columns. */
static int fig_profiles(cd_figure *f, const cd_spec *const *sp, const cd_result *const *rs, int nr,
                        double **scratch) {
  snprintf(f->title, sizeof f->title, "Prescribed drive profiles");
  size_t total = 0;
  for (int r = 0; r < nr; r++) total += (size_t)rs[r]->n * 3 * (size_t)rs[r]->ndrive;
  double *buf = malloc(sizeof(double) * (total ? total : 1));
  if (!buf) return -3;
  *scratch = buf;
  /* evaluate every profile at the sample times: buf[(d*3 + j) * n + i] */
  double *base[8];
  size_t off = 0;
  for (int r = 0; r < nr; r++) {
    const cd_result *R = rs[r];
    base[r] = buf + off;
    for (int d = 0; d < R->ndrive; d++) {
      int link = R->drive_link[d];
      const int driven = link > 0 && link < sp[r]->nlink;
      double *q = base[r] + (size_t)(d * 3) * R->n;
      for (int i = 0; i < R->n; i++) {
        double a = 0, b = 0, c = 0;
        if (driven) /* value after a jump, as P */
          cd_profile_eval(&sp[r]->link[link].drive, R->t[i], 1, &a, &b, &c);
        q[i] = a, q[R->n + i] = b, q[2 * R->n + i] = c;
      }
    }
    off += (size_t)R->n * 3 * R->ndrive;
  }
  int has[2] = {0, 0};
  for (int d = 0; d < rs[0]->ndrive; d++) has[is_prismatic(sp[0], rs[0]->drive_link[d])] = 1;
  static const char *what[3] = {"position", "velocity", "acceleration"};
  static const char *ur[3] = {"q [deg]", "dq/dt [deg/s]", "d\u00b2q/dt\u00b2 [deg/s\u00b2]"};
  static const char *um[3] = {"q [m]", "dq/dt [m/s]", "d\u00b2q/dt\u00b2 [m/s\u00b2]"};
  int ncol = has[0] + has[1];
  if (ncol == 0) ncol = 1, has[0] = 1;
  for (int j = 0; j < 3; j++)
    for (int kind = 0; kind < 2; kind++) {
      if (!has[kind]) continue;
      char title[96];
      snprintf(title, sizeof title, "%s, %s joints", what[j], kind ? "prismatic" : "revolute");
      panel(f, title, "time t [s]", kind ? um[j] : ur[j], j > 0);
      for (int r = 0; r < nr; r++)
        for (int d = 0; d < rs[r]->ndrive; d++) {
          int link = rs[r]->drive_link[d];
          if (is_prismatic(sp[r], link) != kind) continue;
          double rgb[3];
          cd_palette_link(link, rgb);
          series(f, rs[r]->t, base[r] + (size_t)(d * 3 + j) * rs[r]->n, rs[r]->n, 1,
                 kind ? 1 : RAD2DEG, rgb, r,
                 j == 0 && link < sp[r]->nlink ? sp[r]->link[link].name : ""); /* legend in row 1 */
        }
    }
  f->rows = 3;
  f->cols = ncol;
  return 0;
}

void cd_figure_free(cd_figure *f) {
  free(f->s);
  f->s = NULL;
  f->ns = f->caps = 0;
}

/* Figure `name` of nruns runs (cd_figure_free after, whatever it returns).
 * 0 ok, -1 unknown name, -3 no memory. */
int cd_figure_build(cd_figure *f, const char *name, const cd_spec *const *specs,
                    const cd_result *const *res, const char *const *labels, int nruns,
                    double **scratch) {
  memset(f, 0, sizeof *f);
  *scratch = NULL;
  if (nruns < 1 || nruns > 8) return -1;
  if (nruns > 1) {
    f->nruns = nruns;
    for (int r = 0; r < nruns; r++)
      snprintf(f->runs[r], sizeof f->runs[r], "%s", labels && labels[r] ? labels[r] : "run");
  }
  if (!strcmp(name, "z"))
    fig_z(f, specs, res, nruns);
  else if (!strcmp(name, "drives"))
    fig_drives(f, specs, res, nruns);
  else if (!strcmp(name, "supports"))
    fig_supports(f, specs, res, nruns);
  else if (!strcmp(name, "base"))
    fig_base(f, specs, res, nruns);
  else if (!strcmp(name, "profiles")) {
    if (fig_profiles(f, specs, res, nruns, scratch)) return -3;
  } else
    return -1;
  if (f->oom) return -3;
  if (!f->note[0])
    snprintf(f->note, sizeof f->note, "%.100s  |  spec %.12s", specs[0]->name, specs[0]->hash_hex);
  return 0;
}
