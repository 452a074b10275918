/* Long chains: 64 and 200 links (revolute and prismatic, quarter-turn DH
 * angles, drives, free joints on springs) on the reference crane's flexible
 * base (tests/engine/chain-64.json, chain-200.json, written by
 * make_chain.py; the engine has no limit on the links). Each must run, and its energy balance
 * (kinetic + potential + dissipated - work of the drives) must close the
 * way Newmark's does, as for the random cranes of
 * tests/integration/random_cranes.py: the error is O(dt^2), so halving dt
 * cuts it about fourfold (a wrong force, energy or work term in a long
 * chain would leave an error that does not shrink), and it stays below
 * 1e-4 of the energy that moves through the run. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "util.h"

/* Runs the chain of n links at step dt; energy balance error and scale,
 * steps. */
static int run_chain(int n, double dt, double *err, double *scale, long *steps) {
  char path[64];
  snprintf(path, sizeof path, "tests/engine/chain-%d.json", n);
  char *json = tu_read_file(path, NULL);
  CHECK(json != NULL);
  if (!json) return -1;
  cd_spec s;
  cd_errors e;
  cd_errors_init(&e);
  const cd_status st = cd_spec_parse(json, strlen(json), NULL, &s, &e);
  free(json);
  for (int i = 0; i < e.n; i++) fprintf(stderr, "    %s: %s\n", e.e[i].path, e.e[i].rule);
  CHECK(st == CD_OK);
  if (st != CD_OK) {
    cd_errors_free(&e);
    return -1;
  }
  CHECK(s.nlink == n + 1);
  s.dt = dt;
  cd_model *m = cd_model_new(&s, &e);
  cd_spec_free(&s);
  cd_errors_free(&e);
  CHECK(m != NULL);
  if (!m) return -1;
  cd_data *d = cd_data_new(m);
  cd_result r;
  const cd_status rs = cd_simulate(m, d, &r, NULL);
  CHECK_MSG(rs == CD_OK, "%s", r.failure.message);
  *err = r.summary.energy_balance_error;
  *scale = r.summary.energy_scale;
  *steps = r.summary.steps;
  cd_result_free(&r);
  cd_data_free(d);
  cd_model_free(m);
  return rs == CD_OK ? 0 : -1;
}

/* The chain of n links at dt 1 ms and 0.5 ms: it runs, and the energy
 * balance closes at second order. */
static void check_chain(int n) {
  double e1, s1, e2, s2;
  long n1, n2;
  if (run_chain(n, 1e-3, &e1, &s1, &n1) != 0 || run_chain(n, 5e-4, &e2, &s2, &n2) != 0) return;
  const double rel = e1 / s1, ratio = e1 / e2;
  printf("    %d links: energy balance %.2e of %.3g J at dt 1 ms, %.2fx smaller at dt/2 (%ld, %ld "
         "steps)\n",
         n, rel, s1, ratio, n1, n2);
  CHECK(n1 == 2000 && n2 == 4000);
  CHECK(rel < 1e-4);
  /* below 1e-9 the error is rounding, which does not shrink with dt */
  CHECK(rel < 1e-9 || (ratio > 3.3 && ratio < 4.7));
}

TEST(chain64_runs_and_energy_balance_converges_at_second_order) { check_chain(64); }

TEST(chain200_runs_and_energy_balance_converges_at_second_order) { check_chain(200); }
