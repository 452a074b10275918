/* Energy: conservation in a free, undamped run (drives held) and the energy
 * balance of a damped manoeuvre, both from the sampled states with the
 * independent energies of test_physics_util.c (not the engine's columns),
 * and the engine's own energy columns against those. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "test_physics_util.h"

/* The reference crane with the drives held, started from a given state:
 * base shifted and tilted (its springs are unloaded there, so it also
 * drops onto them), hanger 16 deg off its hanging angle and swinging, the
 * grab turning. dt and initial_state as asked. */
static cd_model *free_crane(double dt, const char *initial) {
  cJSON *root = pu_ref_json();
  pu_hold_drives(root);
  cJSON *base = cJSON_GetObjectItem(root, "base");
  cJSON *in = cJSON_CreateObject();
  const double q0[6] = {0.01, -0.005, 0.02, 0.1, 0.5, -0.3};
  const double qd0[6] = {0.02, 0, -0.01, 0, 0.5, 0.2};
  pu_set_vec(in, "q", q0, 6);
  pu_set_vec(in, "qd", qd0, 6);
  cJSON_AddItemToObject(base, "initial", in);
  cJSON *h = cJSON_GetObjectItem(pu_link(root, "hanger"), "initial");
  pu_set_num(h, "q", -80);
  pu_set_num(h, "qd", 10);
  cJSON *g = cJSON_GetObjectItem(pu_link(root, "grab"), "initial");
  pu_set_num(g, "q", 20);
  pu_set_num(g, "qd", 30);
  cJSON *sim = cJSON_GetObjectItem(root, "simulation");
  pu_set_num(sim, "t_end", 10);
  pu_set_num(sim, "dt", dt);
  pu_set_num(sim, "output_dt", 0.01);
  pu_set_str(sim, "initial_state", initial);
  cd_model *m = pu_model(root);
  cJSON_Delete(root);
  return m;
}

/* Mechanical energy T + V of sample j of r (independent evaluation). */
static double mech_energy(const cd_model *m, const cd_result *r, int j) {
  double q[T_MAX_COORDS], qd[T_MAX_COORDS];
  pu_from_full(m, r->q + (size_t)j * r->nfull, q);
  pu_from_full(m, r->qd + (size_t)j * r->nfull, qd);
  return pu_kinetic_H(m, q, qd) + pu_gravity(m, q) + pu_springs(m, q);
}

/* Runs m; returns the largest |E(t) - E(0)| of the independent mechanical
 * energy, and the largest gap between it and the engine's balance column
 * (which must equal it here: nothing dissipates, drives do no work). */
static double energy_drift(const cd_model *m, double *E0, double *gap) {
  cd_data *d = cd_data_new(m);
  cd_result r;
  const cd_status st = cd_simulate(m, d, &r, NULL);
  CHECK(st == CD_OK);
  double err = 0;
  *gap = 0;
  *E0 = mech_energy(m, &r, 0);
  for (int j = 0; j < r.n; j++) {
    const double E = mech_energy(m, &r, j);
    err = fmax(err, fabs(E - *E0));
    *gap = fmax(*gap, fabs(E - r.energy[(size_t)j * CD_NENERGY + CD_E_BALANCE]));
  }
  CHECK(r.n == 1001);
  cd_result_free(&r);
  cd_data_free(d);
  return err;
}

TEST(physics_energy_conservation_free_undamped) {
  /* the oscillation energy: E(0) minus the potential at the static
   * equilibrium of the same crane (same spring reference) */
  cd_model *me = free_crane(1e-3, "equilibrium");
  if (!me) return;
  cd_data *d = cd_data_new(me);
  cd_result r;
  CHECK(cd_simulate(me, d, &r, NULL) == CD_OK);
  double q[T_MAX_COORDS];
  pu_from_full(me, r.q, q);
  const double Veq = pu_gravity(me, q) + pu_springs(me, q);
  cd_result_free(&r);
  cd_data_free(d);
  cd_model_free(me);

  double err[2], E0 = 0, gap[2];
  for (int k = 0; k < 2; k++) {
    cd_model *m = free_crane(k ? 5e-4 : 1e-3, "given");
    if (!m) return;
    err[k] = energy_drift(m, &E0, &gap[k]);
    cd_model_free(m);
  }
  const double Eosc = E0 - Veq;
  printf(
      "    oscillation energy %.2f J; |E - E0| max: dt 1 ms %.3e J (%.2e), 0.5 ms %.3e J (%.2e), "
      "ratio %.2f; engine column vs own %.1e J\n",
      Eosc, err[0], err[0] / Eosc, err[1], err[1] / Eosc, err[0] / err[1], fmax(gap[0], gap[1]));
  CHECK(Eosc > 100); /* a real oscillation: base drop and swing */
  /* the bound */
  CHECK(err[0] < 1e-4 * Eosc);
  /* Newmark (1/4, 1/2) conserves the energy of a linear system exactly;
   * the drift comes from the nonlinear terms and is O(dt^2): 4 per
   * halving, +-25 % for the oscillating (not monotone) maximum */
  CHECK(err[0] / err[1] > 3 && err[0] / err[1] < 5);
  /* the engine's balance column is the same energy: both are sums of the
   * same terms, equal to rounding of E ~ 1e5 J (1e-9 relative) */
  CHECK(fmax(gap[0], gap[1]) < 1e-9 * fabs(E0) + 1e-6);
}

/* The reference manoeuvre with damped SDEs and a damped hanger, sampled at
 * every step so that the work and the dissipation can be integrated here. */
static cd_model *damped_manoeuvre(double dt) {
  cJSON *root = pu_ref_json();
  pu_scale_sdes(root, 1, 20000);
  cJSON *sp = cJSON_CreateObject();
  cJSON_AddNumberToObject(sp, "c", 0);
  cJSON_AddNumberToObject(sp, "b", 200);
  cJSON_AddNumberToObject(sp, "q0", 0);
  cJSON_AddItemToObject(pu_link(root, "hanger"), "spring", sp);
  cJSON *sim = cJSON_GetObjectItem(root, "simulation");
  pu_set_num(sim, "dt", dt);
  pu_set_num(sim, "output_dt", dt);
  cd_model *m = pu_model(root);
  cJSON_Delete(root);
  return m;
}

/* Balance error of the damped manoeuvre (own bookkeeping) relative to the
 * energy that went through (max work of the drives); engine's column too. */
static void balance(double dt, double *own, double *eng, double *Wmax, double *Dend) {
  cd_model *m = damped_manoeuvre(dt);
  if (!m) return;
  cd_data *d = cd_data_new(m);
  cd_result r;
  CHECK(cd_simulate(m, d, &r, NULL) == CD_OK);
  double W = 0, Dis = 0, pw0 = 0, pwm = 0, pd0 = 0, B0 = 0;
  /* the trapezoids' corners after t = 0 (all four drives: 0, 2.5, 7.5, 10 s) */
  const double jumps[3] = {2.5, 7.5, 10};
  *own = *eng = *Wmax = 0;
  for (int j = 0; j < r.n; j++) {
    double q[T_MAX_COORDS], qd[T_MAX_COORDS];
    pu_from_full(m, r.q + (size_t)j * r.nfull, q);
    pu_from_full(m, r.qd + (size_t)j * r.nfull, qd);
    double pw = 0;
    for (int k = 0; k < r.ndrive; k++)
      pw += r.P[(size_t)j * r.ndrive + k] * r.qd[(size_t)j * r.nfull + 5 + r.drive_link[k]];
    const double pd = 2 * pu_dissipation(m, q, qd); /* power = 2 x Rayleigh */
    if (j > 0) {
      const double h = r.t[j] - r.t[j - 1];
      /* at a drive's acceleration jump P jumps; the sample holds the value
       * after it, the step before ended with the value before it:
       * extrapolate the smooth power of that segment (error O(h^3)) */
      double pw_end = pw;
      for (int k = 0; k < 3; k++)
        if (fabs(r.t[j] - jumps[k]) < 1e-9 && j >= 2) pw_end = 2 * pw0 - pwm;
      W += 0.5 * h * (pw0 + pw_end);
      Dis += 0.5 * h * (pd0 + pd);
    }
    pwm = pw0, pw0 = pw, pd0 = pd;
    const double Bal = pu_kinetic_H(m, q, qd) + pu_gravity(m, q) + pu_springs(m, q) + Dis - W;
    if (j == 0) B0 = Bal;
    *own = fmax(*own, fabs(Bal - B0));
    const double *e = r.energy + (size_t)j * CD_NENERGY;
    *eng = fmax(*eng, fabs(e[CD_E_BALANCE] - r.energy[CD_E_BALANCE]));
    *Wmax = fmax(*Wmax, fabs(W));
  }
  *Dend = Dis;
  cd_result_free(&r);
  cd_data_free(d);
  cd_model_free(m);
}

TEST(physics_energy_balance_damped_manoeuvre) {
  double own[2], eng[2], W[2], D[2];
  balance(1e-3, &own[0], &eng[0], &W[0], &D[0]);
  balance(5e-4, &own[1], &eng[1], &W[1], &D[1]);
  printf("    work max %.1f J, dissipated %.1f J; balance error dt 1 ms: own %.3e J (%.2e), engine "
         "%.3e J (%.2e); dt 0.5 ms: own %.3e, engine %.3e; ratio own %.2f\n",
         W[0], D[0], own[0], own[0] / W[0], eng[0], eng[0] / W[0], own[1], eng[1], own[0] / own[1]);
  CHECK(D[0] > 50); /* the dampers work (~100 J here; a dead one gives 0) */
  /* the issue: the balance closes to the order of the undamped drift,
   * 1e-4 of the energy that went through */
  CHECK(own[0] < 1e-4 * W[0]);
  CHECK(eng[0] < 1e-4 * W[0]);
  /* trapezoidal integrals of the powers and Newmark are both O(dt^2) */
  CHECK(own[0] / own[1] > 3 && own[0] / own[1] < 5);
}
