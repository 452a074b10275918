/* The content of a run's report: title block, model tables, drives,
 * motion, forces, stability, natural frequencies. Every number comes from
 * the spec, the result's summary or cd_modes (the doubles cd_result_json
 * prints), rounded as the conventions paragraph states. */
#include "report_int.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const double RAD2DEG = 180.0 / 3.14159265358979323846;
static const char *const AXIS[3] = {"x", "y", "z"};

/* Pose-value text of a joint: degrees for revolute, m for prismatic. */
static const char *joint_value(char *buf, const cd_link_spec *L, double v) {
  char n[RD_NUM];
  if (L->joint == CD_JOINT_REVOLUTE)
    snprintf(buf, RD_NUM, "%s deg", rdoc_f3(n, v * RAD2DEG));
  else
    snprintf(buf, RD_NUM, "%s m", rdoc_f3(n, v));
  return buf;
}

/* Unit of drive k's force: N m (revolute) or N (prismatic), as kN. */
static const char *drive_unit(const cd_spec *s, int link) {
  return s->link[link].joint == CD_JOINT_REVOLUTE ? "kN m" : "kN";
}

/* Title block: what was run, by which engine, and how. */
static void title_block(rdoc *d, const cd_spec *s, const cd_result *res, const cd_model *m) {
  const cd_summary *u = &res->summary;
  char a[RD_NUM], b[RD_NUM], c[RD_NUM];
  rdoc_fields(d);
  rdoc_cell(d, "Crane");
  rdoc_cell(d, "%s", s->name);
  rdoc_cell(d, "Engine");
  rdoc_cell(d, "cranedyn %s, build %s", CD_VERSION, cd_engine_build());
  rdoc_cell(d, "Spec SHA-256");
  rdoc_cell(d, "%s", s->hash_hex);
  rdoc_cell(d, "Model");
  rdoc_cell(d, "%d links (base + %d), %d generalised coordinates, %s support, %s base angles",
            s->nlink, s->nlink - 1, cd_model_ncoord(m),
            s->support == CD_SUPPORT_RIGID ? "rigid" : "flexible",
            s->angles == CD_ANGLES_SMALL ? "small" : "large");
  rdoc_cell(d, "Integration");
  if (s->method == CD_METHOD_HHT)
    rdoc_cell(d, "HHT-alpha, alpha = %s, beta = %s, gamma = %s", rdoc_g4(a, s->alpha),
              rdoc_g4(b, s->beta), rdoc_g4(c, s->gamma));
  else
    rdoc_cell(d, "Newmark, beta = %s, gamma = %s", rdoc_g4(a, s->beta), rdoc_g4(b, s->gamma));
  rdoc_cell(d, "Time");
  rdoc_cell(d, "t_end = %s s, step dt = %s s, output every %s s", rdoc_g4(a, s->t_end),
            rdoc_g4(b, s->dt), rdoc_g4(c, s->output_dt));
  rdoc_cell(d, "Iteration");
  rdoc_cell(d, "tolerance %s, at most %d iterations a step; mean %s, max %d; %ld steps",
            rdoc_g4(a, s->tol), s->max_iter, rdoc_f3(b, u->iter_mean), u->iter_max, u->steps);
  rdoc_cell(d, "Initial state");
  if (s->initial_state == CD_INIT_EQUILIBRIUM)
    rdoc_cell(d, "static equilibrium (residual %s N, %d Newton iterations)",
              rdoc_g4(a, u->equilibrium_residual), u->equilibrium_iterations);
  else
    rdoc_cell(d, "as given in the spec");
  rdoc_cell(d, "Energy balance");
  rdoc_cell(d, "max |E(t) - E(0)| = %s J against an energy scale of %s J",
            rdoc_g4(a, u->energy_balance_error), rdoc_g4(b, u->energy_scale));
  rdoc_cell(d, "Status");
  if (res->failure.status == CD_OK)
    rdoc_cell(d, "completed (%s)", cd_status_name(CD_OK));
  else
    rdoc_cell(d, "FAILED: %s at t = %s s: %s", cd_status_name(res->failure.status),
              rdoc_f3(a, res->failure.t), res->failure.message);
}

/* Table 1 of the paper: the DH chain, one row per link. */
static void dh_table(rdoc *d, const cd_spec *s) {
  char a[RD_NUM], b[RD_NUM], c[RD_NUM], e[RD_NUM], f[RD_NUM], g[RD_NUM];
  rdoc_table(d, "rllrrrrrr",
             "Links: modified Denavit-Hartenberg parameters (as the paper's table 1)");
  const char *head[] = {"#",     "Link",        "Joint", "a [m]",    "alpha [deg]",
                        "d [m]", "theta [deg]", "q0",    "mass [kg]"};
  for (int i = 0; i < 9; i++) rdoc_cell(d, "%s", head[i]);
  rdoc_cell(d, "1");
  rdoc_cell(d, "%s", s->link[0].name[0] ? s->link[0].name : "base");
  rdoc_cell(d, "%s", s->support == CD_SUPPORT_RIGID ? "fixed" : "6 DOF on SDEs");
  for (int i = 0; i < 5; i++) rdoc_cell(d, "-");
  rdoc_cell(d, "%.1f", s->link[0].mass);
  for (int p = 1; p < s->nlink; p++) {
    const cd_link_spec *L = &s->link[p];
    rdoc_cell(d, "%d", p + 1);
    rdoc_cell(d, "%s", L->name);
    rdoc_cell(d, "%s, %s", L->joint == CD_JOINT_REVOLUTE ? "revolute" : "prismatic",
              L->driven ? "driven" : (L->has_spring ? "free, spring" : "free"));
    rdoc_cell(d, "%s", rdoc_f3(a, L->a));
    rdoc_cell(d, "%s", rdoc_f3(b, L->alpha * RAD2DEG));
    rdoc_cell(d, "%s", rdoc_f3(c, L->d));
    rdoc_cell(d, "%s", rdoc_f3(e, L->theta * RAD2DEG));
    rdoc_cell(
        d, "%s",
        joint_value(f, L, L->driven && L->drive.kind != CD_PROFILE_NONE ? L->drive.from : L->q0));
    rdoc_cell(d, "%s", (snprintf(g, sizeof g, "%.1f", L->mass), g));
  }
}

/* Table 2 of the paper: the spring-damper elements of the support. */
static void sde_table(rdoc *d, const cd_spec *s) {
  char a[RD_NUM];
  int uni = 0;
  rdoc_table(d, "lrrrrrrr",
             "Spring-damper elements (SDEs) of the support (as the paper's table 2); location "
             "in the base frame {1}");
  const char *head[] = {"SDE",       "location [m]", "c_x [N/m]", "b_x [N s/m]",
                        "c_y [N/m]", "b_y [N s/m]",  "c_z [N/m]", "b_z [N s/m]"};
  for (int i = 0; i < 8; i++) rdoc_cell(d, "%s", head[i]);
  for (int k = 0; k < s->nsde; k++) {
    const cd_sde *e = &s->sde[k];
    char x[RD_NUM], y[RD_NUM], z[RD_NUM];
    rdoc_cell(d, "%s", e->name);
    rdoc_cell(d, "(%s, %s, %s)", rdoc_f3(x, e->at[0]), rdoc_f3(y, e->at[1]), rdoc_f3(z, e->at[2]));
    for (int j = 0; j < 3; j++) {
      if (!e->e[j].present) {
        rdoc_cell(d, "-");
        rdoc_cell(d, "-");
        continue;
      }
      uni |= e->e[j].unilateral;
      rdoc_cell(d, "%s%s", rdoc_g4(a, e->e[j].c), e->e[j].unilateral ? " (u)" : "");
      rdoc_cell(d, "%s", rdoc_g4(a, e->e[j].b));
    }
  }
  if (uni) rdoc_para(d, 0, "(u): unilateral element, carries compression only (it can lift off).");
}

/* Masses, centres of mass, loads and tracked points. */
static void mass_tables(rdoc *d, const cd_model *m, const cd_spec *s) {
  char a[RD_NUM], b[RD_NUM], c[RD_NUM];
  rdoc_table(d, "lrrrr",
             "Masses of the links with their loads, centres of mass in the link frames");
  const char *head[] = {"Link", "own mass [kg]", "with loads [kg]", "centre of mass [m]",
                        "Ixx, Iyy, Izz [kg m^2]"};
  for (int i = 0; i < 5; i++) rdoc_cell(d, "%s", head[i]);
  double total = 0;
  for (int p = 0; p < s->nlink; p++) {
    const cd_link_spec *L = &s->link[p];
    double com[3], mass;
    cd_model_link_com(m, p, com, &mass);
    total += mass;
    rdoc_cell(d, "%s", p == 0 && !L->name[0] ? "base" : L->name);
    rdoc_cell(d, "%.1f", L->mass);
    rdoc_cell(d, "%.1f", mass);
    rdoc_cell(d, "(%s, %s, %s)", rdoc_f3(a, com[0]), rdoc_f3(b, com[1]), rdoc_f3(c, com[2]));
    rdoc_cell(d, "%s, %s, %s", rdoc_g4(a, L->inertia[0]), rdoc_g4(b, L->inertia[1]),
              rdoc_g4(c, L->inertia[2]));
  }
  rdoc_cell(d, "total");
  rdoc_cell(d, " ");
  rdoc_cell(d, "%.1f", total);
  rdoc_cell(d, " ");
  rdoc_cell(d, " ");
  if (s->nload > 0) {
    rdoc_table(d, "llrr", "Loads");
    rdoc_cell(d, "Load");
    rdoc_cell(d, "at point");
    rdoc_cell(d, "mass [kg]");
    rdoc_cell(d, "Ixx, Iyy, Izz [kg m^2]");
    for (int k = 0; k < s->nload; k++) {
      const cd_load_spec *l = &s->load[k];
      rdoc_cell(d, "%s", l->name);
      rdoc_cell(d, "%s", s->point[l->point].name);
      rdoc_cell(d, "%.1f", l->mass);
      rdoc_cell(d, "%s, %s, %s", rdoc_g4(a, l->inertia[0]), rdoc_g4(b, l->inertia[1]),
                rdoc_g4(c, l->inertia[2]));
    }
  }
  if (s->npoint > 0) {
    rdoc_table(d, "llr", "Tracked points");
    rdoc_cell(d, "Point");
    rdoc_cell(d, "on link");
    rdoc_cell(d, "position in the link frame [m]");
    for (int k = 0; k < s->npoint; k++) {
      const cd_point_spec *q = &s->point[k];
      rdoc_cell(d, "%s", q->name);
      rdoc_cell(d, "%s", q->link == 0 && !s->link[0].name[0] ? "base" : s->link[q->link].name);
      if (q->is_com)
        rdoc_cell(d, "centre of mass");
      else
        rdoc_cell(d, "(%s, %s, %s)", rdoc_f3(a, q->at[0]), rdoc_f3(b, q->at[1]),
                  rdoc_f3(c, q->at[2]));
    }
  }
}

/* A picture of the run as a figure (3D ones need the renderer). */
static void figure(rdoc *d, cd_renderer *r, const cd_model *m, const cd_result *res,
                   const char *name, double width, const char *caption) {
  if (cd_render_is_3d(name) == 1 && !r) {
    rdoc_para(d, 0, "(Picture \"%s\" left out: no 3D renderer.)", name);
    return;
  }
  unsigned char *png = NULL;
  size_t len = 0;
  if (cd_render_png(r, m, res, name, NULL, &png, &len) == 0)
    rdoc_figure(d, png, len, width, "%s", caption);
  else
    rdoc_para(d, 0, "(Picture \"%s\" could not be drawn.)", name);
}

/* Drive profiles and their chart. */
static void drives_section(rdoc *d, cd_renderer *r, const cd_model *m, const cd_result *res) {
  const cd_spec *s = cd_model_spec(m);
  char a[RD_NUM], b[RD_NUM], c[RD_NUM], e[RD_NUM], f[RD_NUM];
  rdoc_heading(d, 1, "Drive profiles");
  if (res->ndrive == 0) {
    rdoc_para(d, 0, "The crane has no driven joints.");
    return;
  }
  rdoc_table(d, "llrrrrr", "Prescribed drive profiles");
  const char *head[] = {"Drive", "profile", "from", "to", "t0 [s]", "t1 [s]", "ramp share"};
  for (int i = 0; i < 7; i++) rdoc_cell(d, "%s", head[i]);
  for (int k = 0; k < res->ndrive; k++) {
    const cd_link_spec *L = &s->link[res->drive_link[k]];
    const cd_profile *p = &L->drive;
    static const char *const kind[] = {"locked", "trapezoid", "cycloidal", "table"};
    rdoc_cell(d, "%s", L->name);
    if (p->kind == CD_PROFILE_TABLE)
      rdoc_cell(d, "table (%d knots)", p->nknots);
    else
      rdoc_cell(d, "%s", kind[p->kind]);
    rdoc_cell(d, "%s", joint_value(a, L, p->from));
    rdoc_cell(d, "%s", p->kind == CD_PROFILE_TABLE ? "-" : joint_value(b, L, p->to));
    rdoc_cell(d, "%s", p->kind == CD_PROFILE_TABLE ? "-" : rdoc_f3(c, p->t0));
    rdoc_cell(d, "%s", p->kind == CD_PROFILE_TABLE ? "-" : rdoc_f3(e, p->t1));
    rdoc_cell(d, "%s", p->kind == CD_PROFILE_TRAPEZOID ? rdoc_f3(f, p->ramp) : "-");
  }
  figure(d, r, m, res, "profiles", 0.92,
         "Drive profiles: prescribed joint values, rates and accelerations (the paper's figure 4)");
}

/* Configurations, paths and z(t) of the tracked points, excursions. */
static void motion_section(rdoc *d, cd_renderer *r, const cd_model *m, const cd_result *res) {
  const cd_spec *s = cd_model_spec(m);
  char a[RD_NUM];
  rdoc_heading(d, 1, "Motion");
  figure(d, r, m, res, "configurations", 0.8,
         "Initial (ghosted) and final configuration of the crane (the paper's figure 5)");
  figure(d, r, m, res, "trajectory", 0.8, "Paths of the tracked points over the run");
  figure(d, r, m, res, "z", 0.92, "Height z(t) of the tracked points");
  if (res->npoint > 0) {
    rdoc_table(d, "lr", "Largest excursion of each tracked point from its initial position");
    rdoc_cell(d, "Point");
    rdoc_cell(d, "max |r(t) - r(0)| [m]");
    for (int k = 0; k < res->npoint; k++) {
      rdoc_cell(d, "%s", s->point[k].name);
      rdoc_cell(d, "%s", rdoc_f3(a, res->summary.point_excursion[k]));
    }
  }
}

/* Drive forces, support forces and base tilt with their peaks. */
static void forces_section(rdoc *d, cd_renderer *r, const cd_model *m, const cd_result *res) {
  const cd_spec *s = cd_model_spec(m);
  const cd_summary *u = &res->summary;
  char a[RD_NUM], b[RD_NUM], c[RD_NUM], e[RD_NUM];
  rdoc_heading(d, 1, "Forces");
  if (res->ndrive > 0) {
    rdoc_heading(d, 2, "Drive torques and forces");
    rdoc_table(d, "llrrrr",
               "Peak drive torques and forces: the value of largest magnitude over the output "
               "samples (summary.drives) and over every step (summary.drives_all_steps)");
    const char *head[] = {"Drive",   "unit", "peak (samples)", "at t [s]", "peak (all steps)",
                          "at t [s]"};
    for (int i = 0; i < 6; i++) rdoc_cell(d, "%s", head[i]);
    for (int k = 0; k < res->ndrive; k++) {
      rdoc_cell(d, "%s", s->link[res->drive_link[k]].name);
      rdoc_cell(d, "%s", drive_unit(s, res->drive_link[k]));
      rdoc_cell(d, "%s", rdoc_kn(a, u->drive[k].peak));
      rdoc_cell(d, "%s", rdoc_f3(b, u->drive[k].t));
      rdoc_cell(d, "%s", rdoc_kn(c, u->drive_step[k].peak));
      rdoc_cell(d, "%s", rdoc_f3(e, u->drive_step[k].t));
    }
    figure(d, r, m, res, "drives", 0.92, "Drive torques and forces over time");
  }
  rdoc_heading(d, 2, "Support forces");
  if (res->nsde == 0) {
    rdoc_para(d, 0, "Rigid support: the base does not move and no SDE forces arise.");
  } else {
    rdoc_table(d, "llrrrrrr",
               "Range of the SDE forces over the output samples (summary.sdes); the z range "
               "over every step (summary.sdes_all_steps) in the last two columns");
    const char *head[] = {"SDE",      "axis",     "min [kN]",       "at t [s]",
                          "max [kN]", "at t [s]", "min, all steps", "max, all steps"};
    for (int i = 0; i < 8; i++) rdoc_cell(d, "%s", head[i]);
    for (int k = 0; k < res->nsde; k++)
      for (int j = 0; j < 3; j++) {
        if (!s->sde[k].e[j].present) continue;
        const cd_range *g = &u->sde[k][j], *h = &u->sde_step[k][j];
        rdoc_cell(d, "%s", s->sde[k].name);
        rdoc_cell(d, "%s", AXIS[j]);
        rdoc_cell(d, "%s", rdoc_kn(a, g->min));
        rdoc_cell(d, "%s", rdoc_f3(b, g->t_min));
        rdoc_cell(d, "%s", rdoc_kn(c, g->max));
        rdoc_cell(d, "%s", rdoc_f3(e, g->t_max));
        rdoc_cell(d, "%s", rdoc_kn(a, h->min));
        rdoc_cell(d, "%s", rdoc_kn(b, h->max));
      }
    figure(d, r, m, res, "supports", 0.92, "Forces of the spring-damper elements over time");
  }
  rdoc_heading(d, 2, "Base motion");
  rdoc_para(d, 0,
            "Largest tilt of the base (angle of its z axis to the vertical): %s deg at t = %s s.",
            rdoc_f3(a, u->max_tilt * RAD2DEG), rdoc_f3(b, u->t_max_tilt));
  if (res->nsde > 0) figure(d, r, m, res, "base", 0.92, "Base coordinates over time");
}

/* Tipping figures and lift-off events. */
static void stability_section(rdoc *d, const cd_spec *s, const cd_result *res) {
  const cd_summary *u = &res->summary;
  char a[RD_NUM], b[RD_NUM];
  rdoc_heading(d, 1, "Stability against tipping");
  if (res->nsde == 0) {
    rdoc_para(d, 0, "Rigid support: no support forces are computed, so no tipping figures.");
    return;
  }
  rdoc_para(d, 0,
            "Over every integration step: the smallest vertical force of each support relative "
            "to its static value, the smallest of them (the load share left on the least loaded "
            "support), and the tipping moment ratio about the line through the two most loaded "
            "supports (1 = as at rest, 0 = about to tip). A run is flagged below %.1f or at a "
            "lift-off.",
            CD_TIPPING_WARN);
  rdoc_table(d, "lrr", "Smallest vertical support force relative to the static one");
  rdoc_cell(d, "SDE");
  rdoc_cell(d, "min Fz(t) / Fz(0)");
  rdoc_cell(d, "at t [s]");
  for (int k = 0; k < res->nsde; k++) {
    rdoc_cell(d, "%s", s->sde[k].name);
    rdoc_cell(d, "%s", rdoc_f3(a, u->sde_min_ratio[k]));
    rdoc_cell(d, "%s", rdoc_f3(b, u->t_sde_min_ratio[k]));
  }
  rdoc_table(d, "lrr", "Stability margins");
  rdoc_cell(d, "Figure");
  rdoc_cell(d, "value");
  rdoc_cell(d, "at t [s]");
  rdoc_cell(d, "min load share");
  rdoc_cell(d, "%s", rdoc_f3(a, u->min_load_share));
  rdoc_cell(d, "%s", rdoc_f3(b, u->t_min_load_share));
  rdoc_cell(d, "tipping moment ratio");
  rdoc_cell(d, "%s", rdoc_f3(a, u->tipping_ratio));
  rdoc_cell(d, "%s", rdoc_f3(b, u->t_tipping_ratio));
  if (u->tipping_flag)
    rdoc_para(d, 1,
              "WARNING: this manoeuvre comes close to tipping (min load share %s, tipping "
              "ratio %s, %d lift-off/touch-down events).",
              rdoc_f3(a, u->min_load_share), rdoc_f3(b, u->tipping_ratio),
              res->nevent + res->nevent_dropped);
  else
    rdoc_para(d, 0, "No tipping warning: every margin stays above %.1f and no support lifts off.",
              CD_TIPPING_WARN);
  if (res->nevent > 0) {
    rdoc_table(d, "rlll", "Lift-off and touch-down events of the unilateral elements");
    rdoc_cell(d, "t [s]");
    rdoc_cell(d, "SDE");
    rdoc_cell(d, "axis");
    rdoc_cell(d, "event");
    for (int i = 0; i < res->nevent && i < res->max_events; i++) {
      const cd_event *e = &res->event[i];
      if (e->sde < 0 || e->sde >= s->nsde || e->axis < 0 || e->axis > 2) continue;
      rdoc_cell(d, "%s", rdoc_f3(a, e->t));
      rdoc_cell(d, "%s", s->sde[e->sde].name);
      rdoc_cell(d, "%s", AXIS[e->axis]);
      rdoc_cell(d, "%s", e->liftoff ? "lift-off" : "touch-down");
    }
    if (res->nevent_dropped > 0)
      rdoc_para(d, 0, "%d further events are not listed.", res->nevent_dropped);
  } else {
    rdoc_para(d, 0, "No lift-off or touch-down events.");
  }
}

/* Natural frequencies and pictures of the lowest modes. */
static void modes_section(rdoc *d, cd_renderer *r, const cd_model *m, const cd_result *res,
                          const cd_report_modes *md, const cd_report_opts *o) {
  rdoc_heading(d, 1, "Natural frequencies");
  if (md->status == CD_OK &&
      (md->nfree < 0 || md->nfree > cd_model_ncoord(m) || (md->nfree > 0 && !md->freq_hz))) {
    rdoc_para(d, 1, "The natural frequencies given are not usable (%d values).", md->nfree);
    return;
  }
  if (md->status != CD_OK) {
    rdoc_para(d, 1, "The natural frequencies could not be computed (%s)%s%s.",
              cd_status_name(md->status), md->message ? ": " : "", md->message ? md->message : "");
    return;
  }
  rdoc_para(d, 0,
            "Linearised at the initial static equilibrium with the drives locked: K v = w^2 A v "
            "over the %d free coordinates. The mode shape is scaled to a largest entry of 1; the "
            "coordinate of that entry is named.",
            md->nfree);
  rdoc_table(d, "rrrl", "Natural frequencies");
  rdoc_cell(d, "Mode");
  rdoc_cell(d, "f [Hz]");
  rdoc_cell(d, "period [s]");
  rdoc_cell(d, "largest entry of the shape");
  for (int k = 0; k < md->nfree; k++) {
    int big = 0;
    if (md->shapes)
      for (int i = 0; i < md->nfree; i++)
        if (fabs(md->shapes[md->nfree * i + k]) > fabs(md->shapes[md->nfree * big + k])) big = i;
    char a[RD_NUM];
    rdoc_cell(d, "%d", k + 1);
    rdoc_cell(d, "%.4f", md->freq_hz[k]);
    rdoc_cell(d, "%s", md->freq_hz[k] > 0 ? rdoc_f3(a, 1 / md->freq_hz[k]) : "-");
    const int c = md->shapes && md->coord ? md->coord[big] : -1;
    rdoc_cell(d, "%s", c >= 0 && c < cd_model_ncoord(m) ? cd_model_coord_name(m, c) : "-");
  }
  int npic = o && o->mode_pictures ? o->mode_pictures : 3;
  if (npic > 8) npic = 8;
  if (npic > md->nfree) npic = md->nfree;
  if (npic <= 0 || !md->shapes || !md->coord) return;
  if (!r) {
    rdoc_para(d, 0, "(Mode pictures left out: no 3D renderer.)");
    return;
  }
  if (cd_model_spec(m)->initial_state != CD_INIT_EQUILIBRIUM)
    rdoc_para(d, 0,
              "The run starts from the state given in the spec, not from the equilibrium: the "
              "mode pictures deform the crane about that initial state.");
  double *shape = malloc(sizeof *shape * (size_t)cd_model_nfull(m));
  if (!shape) {
    rdoc_para(d, 0, "(Mode pictures left out: out of memory.)");
    return;
  }
  for (int k = 0; k < npic; k++) {
    unsigned char *png = NULL;
    size_t len = 0;
    if (cd_render_mode_shape_full(m, md->nfree, md->shapes, md->coord, k, shape) == 0 &&
        cd_render_mode_png(r, m, res->q, shape, md->freq_hz[k], k, NULL, &png, &len) == 0)
      rdoc_figure(d, png, len, 0.72,
                  "Mode %d at %.4f Hz: deformed crane (solid) over the equilibrium (ghosted), "
                  "the shape scaled to be seen",
                  k + 1, md->freq_hz[k]);
    else
      rdoc_para(d, 0, "(Mode %d could not be drawn.)", k + 1);
  }
  free(shape);
}

/* Content of a run's report. */
int rdoc_build_run(rdoc *d, cd_renderer *r, const cd_model *m, const cd_result *res,
                   const cd_report_modes *modes, const cd_report_opts *o) {
  const cd_spec *s = cd_model_spec(m);
  if (res->n < 1 || res->nfull != cd_model_nfull(m) || res->ndrive > s->nlink ||
      res->nsde > s->nsde || res->npoint > s->npoint || res->ndrive < 0)
    return CD_RENDER_EFAIL;
  for (int k = 0; k < res->ndrive; k++)
    if (res->drive_link[k] < 1 || res->drive_link[k] >= s->nlink) return CD_RENDER_EFAIL;
  snprintf(d->title, sizeof d->title, "%s", o && o->title ? o->title : "Dynamic analysis report");
  snprintf(d->subtitle, sizeof d->subtitle, "%s", s->name);
  snprintf(d->header, sizeof d->header, "%.118s", s->name);
  snprintf(d->footer, sizeof d->footer, "spec %.16s", s->hash_hex);
  title_block(d, s, res, m);
  rdoc_para(d, 0, "%s", rdoc_conventions);
  rdoc_toc(d);
  if (res->failure.status != CD_OK) {
    char a[RD_NUM];
    rdoc_para(d, 1,
              "The simulation failed at t = %s s (%s): %s. The figures show the run up to "
              "its last good sample.",
              rdoc_f3(a, res->failure.t), cd_status_name(res->failure.status),
              res->failure.message);
  }
  if (res->summary.tipping_flag && res->nsde > 0)
    rdoc_para(d, 1, "WARNING: the run comes close to tipping; see the stability section.");
  rdoc_heading(d, 1, "Model");
  dh_table(d, s);
  if (s->nsde > 0)
    sde_table(d, s);
  else
    rdoc_para(d, 0, "Rigid support: the base stands on the ground and has no SDEs.");
  mass_tables(d, m, s);
  drives_section(d, r, m, res);
  motion_section(d, r, m, res);
  forces_section(d, r, m, res);
  stability_section(d, s, res);
  if (modes) modes_section(d, r, m, res, modes, o);
  return d->oom ? CD_RENDER_EFAIL : 0;
}
