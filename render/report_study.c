/* The content of a study's report: the variants with their spec hashes,
 * the comparison table (the numbers cd_study_json gives), the deviations
 * of the tracked points from the rigid twins and overlaid charts. */
#include "report_int.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const double RAD2DEG = 180.0 / 3.14159265358979323846;
enum { MAX_OVERLAY = 8 };

/* Did variant i run to the end? (A run of a bounded study may have given
 * up its model and series: its result's summary stays.) */
static int ran(const cd_study_item *it) { return it->r && it->status == CD_OK; }

/* Deviation of variant i from its twin (-1 if none), per point too: as the
 * study computed it, or from the series. */
static double deviation(const cd_study *st, const cd_study_item *items, const cd_study_item *twins,
                        int i, double *per) {
  const cd_study_item *it = &items[i];
  if (it->deviation_json) {
    for (int k = 0; per && k < it->r->npoint; k++) per[k] = it->deviation_point[k];
    return it->deviation;
  }
  const cd_variant *v = &st->v[i];
  const cd_study_item *tw = v->twin >= 0 && twins ? &twins[v->twin] : NULL;
  if (!tw || !ran(tw) || !ran(it) || !it->m) return -1;
  return cd_result_deviation(it->r, tw->r, per);
}

/* The spec hash of a run, "-" if it did not compile. */
static const char *hash_of(const cd_study_item *it) {
  return it->m ? cd_model_spec(it->m)->hash_hex : it->hash_hex ? it->hash_hex : "-";
}

/* Title block of the study. */
static void title_block(rdoc *d, const cd_study *st, const cd_study_item *items) {
  int ok = 0, first = -1;
  for (int i = 0; i < st->nvariant; i++)
    if (ran(&items[i])) ok++, first = first < 0 && items[i].m ? i : first;
  char a[RD_NUM], b[RD_NUM], c[RD_NUM], e[RD_NUM], f[RD_NUM];
  rdoc_fields(d);
  rdoc_cell(d, "Study");
  rdoc_cell(d, "%s", st->name);
  rdoc_cell(d, "Engine");
  rdoc_cell(d, "cranedyn %s, build %s", CD_VERSION, cd_engine_build());
  rdoc_cell(d, "Variants");
  rdoc_cell(d, "%d (%d ran to the end, %d failed), compared with %d rigid-support twins",
            st->nvariant, ok, st->nvariant - ok, st->ntwin);
  if (first >= 0) {
    const cd_spec *s = cd_model_spec(items[first].m);
    rdoc_cell(d, "Crane");
    rdoc_cell(d, "%s", s->name);
    rdoc_cell(d, "Integration");
    rdoc_cell(d,
              "%s, beta = %s, gamma = %s, dt = %s s, output every %s s, t_end = %s s (variant %d)",
              s->method == CD_METHOD_HHT ? "HHT-alpha" : "Newmark", rdoc_g4(a, s->beta),
              rdoc_g4(b, s->gamma), rdoc_g4(c, s->dt), rdoc_g4(e, s->output_dt),
              rdoc_g4(f, s->t_end), first + 1);
  }
  rdoc_cell(d, "Traceability");
  rdoc_cell(d, "every variant's spec SHA-256 is listed in table 1");
}

/* The variants: label, status and spec hash. */
static void variants_table(rdoc *d, const cd_study *st, const cd_study_item *items) {
  rdoc_table(d, "rlll", "Variants of the study with their spec SHA-256 (first 16 hex digits)");
  rdoc_cell(d, "#");
  rdoc_cell(d, "variant");
  rdoc_cell(d, "status");
  rdoc_cell(d, "spec SHA-256");
  for (int i = 0; i < st->nvariant; i++) {
    const cd_study_item *it = &items[i];
    rdoc_cell(d, "%d", i + 1);
    rdoc_cell(d, "%s", st->v[i].label);
    if (it->status == CD_OK)
      rdoc_cell(d, "ok");
    else
      rdoc_cell(d, "%s%s%.60s", cd_status_name(it->status), it->message && *it->message ? ": " : "",
                it->message ? it->message : "");
    rdoc_cell(d, "%.16s", hash_of(it));
  }
}

/* Starts the row of variant i: its number and label; a variant that did
 * not run gets ndash "-" cells and 0. */
static int variant_row(rdoc *d, const cd_study *st, const cd_study_item *items, int i, int ndash) {
  rdoc_cell(d, "%d", i + 1);
  rdoc_cell(d, "%s", st->v[i].label);
  if (ran(&items[i])) return 1;
  for (int k = 0; k < ndash; k++) rdoc_cell(d, "-");
  return 0;
}

/* Smallest and largest vertical SDE force over all supports (samples);
 * which SDEs have a z element as in spec s0 when the run kept no model. */
static void fz_range(const cd_study_item *it, const cd_spec *s0, double *lo, double *hi) {
  const cd_spec *s = it->m ? cd_model_spec(it->m) : s0;
  *lo = INFINITY, *hi = -INFINITY;
  for (int k = 0; k < it->r->nsde; k++)
    if (s->sde[k].e[2].present)
      *lo = fmin(*lo, it->r->summary.sde[k][2].min), *hi = fmax(*hi, it->r->summary.sde[k][2].max);
}

/* The comparison of forces: peaks of every drive and the support z range.
 * Drives are named after the first variant that ran. */
static void forces_table(rdoc *d, const cd_study *st, const cd_study_item *items, int first) {
  const cd_spec *s0 = cd_model_spec(items[first].m);
  const cd_result *r0 = items[first].r;
  int nd = r0->ndrive;
  if (nd > 12) nd = 12;
  char align[RD_MAX_COLS + 1] = "rl";
  for (int k = 0; k < nd + 2; k++) align[2 + k] = 'r'; /* zeros after: NUL-ended */
  rdoc_table(d, align,
             "Comparison of the forces: peak drive torques and forces (summary.drives) and the "
             "smallest and largest vertical SDE force over all supports (summary.sdes, z)");
  rdoc_cell(d, "#");
  rdoc_cell(d, "variant");
  for (int k = 0; k < nd; k++)
    rdoc_cell(d, "%s [%s]", s0->link[r0->drive_link[k]].name,
              s0->link[r0->drive_link[k]].joint == CD_JOINT_REVOLUTE ? "kN m" : "kN");
  rdoc_cell(d, "min Fz [kN]");
  rdoc_cell(d, "max Fz [kN]");
  char a[RD_NUM];
  for (int i = 0; i < st->nvariant; i++) {
    const cd_study_item *it = &items[i];
    if (!variant_row(d, st, items, i, nd + 2)) continue;
    for (int k = 0; k < nd; k++)
      rdoc_cell(d, "%s", k < it->r->ndrive ? rdoc_kn(a, it->r->summary.drive[k].peak) : "-");
    double lo, hi;
    fz_range(it, s0, &lo, &hi);
    rdoc_cell(d, "%s", rdoc_kn(a, lo));
    rdoc_cell(d, "%s", rdoc_kn(a, hi));
  }
}

/* The comparison of the motion: tilt, stability, deviation from rigid. */
static void motion_table(rdoc *d, const cd_study *st, const cd_study_item *items,
                         const cd_study_item *twins) {
  rdoc_table(
      d, "rlrrrrr",
      "Comparison of the motion: largest base tilt (summary.max_tilt), smallest load share "
      "and tipping moment ratio (summary.tipping), the tipping flag and the largest deviation "
      "of a tracked point from the rigid twin (deviation_from_rigid.max)");
  const char *head[] = {
      "#",    "variant",           "max tilt [deg]", "load share", "tipping ratio",
      "flag", "max deviation [mm]"};
  for (int i = 0; i < 7; i++) rdoc_cell(d, "%s", head[i]);
  char a[RD_NUM];
  for (int i = 0; i < st->nvariant; i++) {
    const cd_study_item *it = &items[i];
    if (!variant_row(d, st, items, i, 5)) continue;
    const cd_summary *u = &it->r->summary;
    const int flex = it->r->nsde > 0;
    rdoc_cell(d, "%s", rdoc_f3(a, u->max_tilt * RAD2DEG));
    rdoc_cell(d, "%s", flex ? rdoc_f3(a, u->min_load_share) : "-");
    rdoc_cell(d, "%s", flex ? rdoc_f3(a, u->tipping_ratio) : "-");
    rdoc_cell(d, "%s", flex ? (u->tipping_flag ? "TIPPING" : "ok") : "-");
    const double dev = deviation(st, items, twins, i, NULL);
    if (dev >= 0)
      rdoc_cell(d, "%.2f", dev * 1000);
    else
      rdoc_cell(d, "%s", st->v[i].twin < 0 ? "rigid" : "-");
  }
}

/* Deviation of every tracked point from the rigid twin (tables 3, 4). */
static void deviation_table(rdoc *d, const cd_study *st, const cd_study_item *items,
                            const cd_study_item *twins, int first) {
  const cd_spec *s0 = cd_model_spec(items[first].m);
  int np = items[first].r->npoint;
  if (np > 12) np = 12;
  char align[RD_MAX_COLS + 1] = "rl";
  for (int k = 0; k < np; k++) align[2 + k] = 'r'; /* zeros after: NUL-ended */
  rdoc_table(d, align,
             "Largest distance of each tracked point from its position in the rigid-support run "
             "over the whole motion (deviation_from_rigid, in mm)");
  rdoc_cell(d, "#");
  rdoc_cell(d, "variant");
  for (int k = 0; k < np; k++) rdoc_cell(d, "%s [mm]", s0->point[k].name);
  for (int i = 0; i < st->nvariant; i++) {
    const int npi = items[i].r ? items[i].r->npoint : 0;
    double *per = calloc((size_t)npi + 1, sizeof *per);
    rdoc_cell(d, "%d", i + 1);
    rdoc_cell(d, "%s", st->v[i].label);
    const double dev = per ? deviation(st, items, twins, i, per) : -1;
    for (int k = 0; k < np; k++)
      if (per && dev >= 0 && k < items[i].r->npoint) /* per: the analyzer does not follow dev */
        rdoc_cell(d, "%.2f", per[k] * 1000);
      else
        rdoc_cell(d, "%s", st->v[i].twin < 0 ? "rigid" : "-");
    free(per);
  }
}

/* Charts of up to 8 variants that ran, overlaid. */
static void overlays(rdoc *d, cd_renderer *r, const cd_study *st, const cd_study_item *items) {
  const cd_model *models[MAX_OVERLAY];
  const cd_result *res[MAX_OVERLAY];
  const char *labels[MAX_OVERLAY];
  char lab[MAX_OVERLAY][16];
  int n = 0, last = 0, flexible = 0;
  for (int i = 0; i < st->nvariant && n < MAX_OVERLAY; i++) {
    if (!ran(&items[i]) || !items[i].m || items[i].r->n == 0) continue; /* series kept */
    snprintf(lab[n], sizeof lab[n], "#%d", i + 1);
    models[n] = items[i].m;
    res[n] = items[i].r;
    labels[n] = lab[n];
    flexible |= items[i].r->nsde > 0;
    last = i + 1;
    n++;
  }
  if (n == 0) {
    rdoc_para(d, 1, "No variant ran to the end: nothing to overlay.");
    return;
  }
  int ran_all = 0;
  for (int i = 0; i < st->nvariant; i++) ran_all += ran(&items[i]);
  if (ran_all > n)
    rdoc_para(d, 0,
              "The charts overlay the first %d variants that ran (up to variant %d); "
              "the tables above hold all %d.",
              n, last, st->nvariant);
  static const char *const name[3] = {"z", "drives", "supports"};
  static const char *const what[3] = {"Height z(t) of the tracked points",
                                      "Drive torques and forces", "Forces of the SDEs"};
  for (int c = 0; c < 3; c++) {
    if (c == 2 && !flexible) continue;
    unsigned char *png = NULL;
    size_t len = 0;
    if (cd_render_compare_png(r, models, res, labels, n, name[c], NULL, &png, &len) == 0)
      rdoc_figure(d, png, len, 0.95,
                  "%s of the variants overlaid: line style per variant, #i as in table 1", what[c]);
    else
      rdoc_para(d, 0, "(Chart \"%s\" could not be drawn.)", name[c]);
  }
}

/* Content of a study's report. */
int rdoc_build_study(rdoc *d, cd_renderer *r, const cd_study *st, const cd_study_item *items,
                     const cd_study_item *twins, const cd_report_opts *o) {
  snprintf(d->title, sizeof d->title, "%s", o && o->title ? o->title : "Study report");
  snprintf(d->subtitle, sizeof d->subtitle, "%s", st->name);
  snprintf(d->header, sizeof d->header, "Study: %.70s", st->name);
  snprintf(d->footer, sizeof d->footer, "%d variants", st->nvariant);
  int first = -1;
  for (int i = 0; i < st->nvariant && first < 0; i++)
    if (ran(&items[i]) && items[i].m) first = i; /* names from its model */
  title_block(d, st, items);
  rdoc_para(d, 0, "%s", rdoc_conventions);
  rdoc_toc(d);
  rdoc_heading(d, 1, "Variants");
  variants_table(d, st, items);
  rdoc_heading(d, 1, "Comparison");
  if (first < 0) {
    rdoc_para(d, 1, "No variant ran to the end: there is nothing to compare.");
    return d->oom ? CD_RENDER_EFAIL : 0;
  }
  forces_table(d, st, items, first);
  motion_table(d, st, items, twins);
  if (items[first].r->npoint > 0) deviation_table(d, st, items, twins, first);
  rdoc_heading(d, 1, "Overlaid charts");
  overlays(d, r, st, items);
  return d->oom ? CD_RENDER_EFAIL : 0;
}
