/* A whole run: the initial state (equilibrium or given), the accelerations
 * and driving forces at t = 0, then Newmark steps between the step
 * boundaries (the dt grid, the drives' acceleration jumps, the output
 * times), sampling the result. */
#include "cdutil.h"
#include "model.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* Points d's vectors and matrices into base (or, base NULL, only counts)
 * and returns the bytes they take: everything a run needs, sized from the
 * model, so that the run itself allocates nothing. */
static size_t data_layout(const cd_model *m, cd_data *d, char *base) {
  const size_t n2 = (size_t)m->nq * m->nq, kf = (size_t)CD_LD(m->ndrive ? m->ndrive : 1) * m->nq;
  const size_t nq = (size_t)m->nq, nf = (size_t)m->nfull, ne = 3 * (size_t)m->spec.nsde;
  size_t at = 0;
  double **sq[] = {&d->A, &d->Aff, &d->Ksde, &d->Csde, &d->eqK, &d->eqM, &d->eqV};
  for (size_t i = 0; i < sizeof sq / sizeof *sq; i++)
    *sq[i] = cd_take(base, &at, n2, sizeof(double));
  /* Newmark's, rows padded to blocks of four */
  double **sp[] = {&d->J, &d->Jinv, &d->Jx};
  for (size_t i = 0; i < sizeof sp / sizeof *sp; i++)
    *sp[i] = cd_take(base, &at, (size_t)m->nq * CD_LD(m->nq), sizeof(double));
  d->eig = cd_take(base, &at, 3 * n2, sizeof(double));
  d->AKF = cd_take(base, &at, kf, sizeof(double));
  d->Akf = cd_take(base, &at, kf, sizeof(double));
  /* (as long as Newmark's scratch vectors: they trade places) */
  d->q = cd_take(base, &at, CD_LD(nf), sizeof(double));
  d->qd = cd_take(base, &at, CD_LD(nf), sizeof(double));
  d->qdd = cd_take(base, &at, CD_LD(nf), sizeof(double));
  d->P = cd_take(base, &at, (size_t)CD_LD(m->nlink), sizeof(double));
  d->zero = cd_take(base, &at, nf, sizeof(double));
  for (int i = 0; i < CD_WS_N; i++) d->ws[i] = cd_take(base, &at, CD_LD(nf), sizeof(double));
  for (int l = 0; l <= CD_PRED_MAX; l++) d->pred[l] = cd_take(base, &at, CD_LD(nq), sizeof(double));
  const size_t nd = (size_t)(m->ndrive ? m->ndrive : 1);
  d->acc = cd_take(base, &at, nd, sizeof(double));
  d->acc_lo = cd_take(base, &at, nd, sizeof(double));
  d->acc_hi = cd_take(base, &at, nd, sizeof(double));
  d->stab = cd_take(base, &at, 2 * ne + 3, sizeof(double));
  d->stab_other = cd_take(base, &at, ne / 3, sizeof(int));
  d->rng_lo = cd_take(base, &at, ne, sizeof(double));
  d->rng_hi = cd_take(base, &at, ne, sizeof(double));
  d->fel = cd_take(base, &at, ne, sizeof(double));
  d->contact = cd_take(base, &at, ne, sizeof(char));
  at += cd_kin_layout(m, &d->kin, base ? base + at : NULL);
  return at;
}

/* The per-run data with its matrices, sized from the model, in one block. */
cd_data *cd_data_new(const cd_model *m) {
  cd_data *d = calloc(1, sizeof *d);
  if (!d) return NULL;
  d->m = m;
  d->block = calloc(1, data_layout(m, d, NULL));
  if (!d->block) {
    free(d);
    return NULL;
  }
  data_layout(m, d, (char *)d->block);
  return d;
}

void cd_data_free(cd_data *d) {
  if (!d) return;
  free(d->block);
  free(d);
}

static double now_ms(void) { return cd_clock_s() * 1e3; }

/* Number of output samples: 0, output_dt, 2 output_dt, ..., and t_end. */
static int sample_count(const cd_spec *s, double eps) {
  const long k = (long)floor(s->t_end / s->output_dt + 1e-9);
  return fabs(k * s->output_dt - s->t_end) <= eps ? (int)k + 1 : (int)k + 2;
}

/* The k-th multiple of a time step. A step that is 1/N s for a whole N
 * (1 ms, 10 ms, 0.04 s) gives k / N, the double nearest to the decimal
 * time, so that the result's times read 0.35 and not the k * step
 * product 0.35000000000000003; other steps give k * step. A grid keeps
 * the step and its N (0 for none), found once per run. */
typedef struct {
  double step, n;
} time_grid;

static time_grid grid_of(double step) {
  const double n = round(1.0 / step);
  return (time_grid){step, n >= 1 && fabs(n * step - 1.0) <= 1e-12 ? n : 0};
}

static double step_time(long k, const time_grid *g) {
  return g->n > 0 ? (double)k / g->n : (double)k * g->step;
}

cd_status cd_simulate(const cd_model *m, cd_data *d, cd_result *r, const cd_run_opts *opt) {
  const double t_start = now_ms();
  const cd_spec *s = &m->spec;
  const double eps = 1e-9 * s->dt;
  const int n = sample_count(s, eps);
  if (cd_result_alloc_series(
          m, r, n, opt && opt->max_events > 0 ? opt->max_events : CD_DEFAULT_MAX_EVENTS) != 0) {
    r->failure.status = CD_ENOMEM;
    return CD_ENOMEM;
  }
  /* initial state */
  for (int i = 0; i < m->nq; i++) {
    const int f = m->rigid ? i + 6 : i;
    d->q[i] = m->qf0[f];
    d->qd[i] = m->qdf0[f];
  }
  d->t = 0;
  d->e_diss = d->e_work = 0;
  d->iter_total = d->steps = 0;
  d->iter_max = 0;
  d->J_valid = 0; /* no iteration matrix formed yet for this run */
  for (int k = 0; k < m->ndrive; k++) d->acc_lo[k] = d->acc_hi[k] = -INFINITY;
  d->acc_span[0] = d->acc_span[1] = -INFINITY;
  cd_status st = CD_OK;
  if (s->initial_state == CD_INIT_EQUILIBRIUM) {
    memset(d->qd, 0, sizeof(double) * m->nq);
    st = cd_equilibrium(m, d, &r->summary.equilibrium_residual, &r->summary.equilibrium_iterations,
                        &r->failure);
    if (st != CD_OK) return st;
  }
  cd_supports_linear(m, d->Ksde, d->Csde);
  cd_solve_acc(m, d, 0, +1);
  cd_summary_step(m, d, r);
  cd_sample_record(m, d, r, 0);

  /* the next boundary of each kind: dt grid, output time, jump */
  const time_grid grid = grid_of(s->dt), out = grid_of(s->output_dt);
  long kg = 0;
  int ij = 0, jo = 1;
  double tg = step_time(1, &grid), to = n == 2 ? s->t_end : step_time(1, &out);
  double tj = m->njump > 0 ? m->jump[0] : INFINITY;
  while (jo < n) {
    double tn = tg < to ? tg : to;
    if (tj < tn) tn = tj;
    const int is_grid = tg <= tn + eps, is_out = to <= tn + eps, is_jump = tj <= tn + eps;
    if (is_jump)
      tn = tj;
    else if (is_out)
      tn = to;
    const double h = tn - d->t, pd0 = d->p_diss, pw0 = d->p_work;
    st = cd_newmark_step(m, d, tn, &r->failure);
    if (st != CD_OK) break;
    cd_summary_step(m, d, r);
    d->e_diss += 0.5 * h * (pd0 + d->p_diss);
    d->e_work += 0.5 * h * (pw0 + d->p_work);
    if (is_grid) tg = step_time(++kg + 1, &grid);
    if (is_jump) {
      ij++;
      tj = ij < m->njump ? m->jump[ij] : INFINITY;
      cd_solve_acc(m, d, tn, +1);
      cd_summary_step(m, d, r);
    }
    if (is_out) {
      cd_sample_record(m, d, r, jo++);
      to = jo == n - 1 ? s->t_end : step_time(jo, &out);
    }
    if ((d->steps & 255) == 0) {
      if (opt && opt->progress && opt->progress(opt->ctx, d->t / s->t_end)) {
        st = r->failure.status = CD_ECANCEL;
        r->failure.t = d->t;
        snprintf(r->failure.message, sizeof r->failure.message, "cancelled at t = %.6g s", d->t);
        break;
      }
      if (opt && opt->max_wall_s > 0 && now_ms() - t_start > opt->max_wall_s * 1e3) {
        st = r->failure.status = CD_ELIMIT;
        r->failure.t = d->t;
        snprintf(r->failure.message, sizeof r->failure.message,
                 "max_wall: the run took longer than %.6g s (stopped at t = %.6g s)",
                 opt->max_wall_s, d->t);
        break;
      }
    }
  }
  cd_summary *sm = &r->summary;
  sm->steps = d->steps;
  sm->iter_mean = d->steps ? (double)d->iter_total / d->steps : 0;
  sm->iter_max = d->iter_max;
  double scale = 0;
  for (int j = 0; j < r->n; j++) {
    const double *e = r->energy + (size_t)j * CD_NENERGY;
    scale = fmax(scale, e[CD_E_KINETIC] + fabs(e[CD_E_WORK]) + e[CD_E_DISSIPATED]);
  }
  sm->energy_scale = scale;
  cd_result_trim_events(r); /* a result that is kept costs its events, not their room */
  sm->engine_ms = now_ms() - t_start;
  if (st == CD_OK && opt && opt->progress) opt->progress(opt->ctx, 1.0);
  return st;
}
