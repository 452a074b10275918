/* A long chain: 64 links (revolute and prismatic, quarter-turn DH angles,
 * drives, free joints on springs) on the reference crane's flexible base
 * (tests/engine/chain-64.json). It must run, and its energy balance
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

/* Runs the chain at step dt; energy balance error and scale, steps. */
static int run_chain(double dt, double *err, double *scale, long *steps) {
  char *json = tu_read_file("tests/engine/chain-64.json", NULL);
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
  CHECK(s.nlink == 65);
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

TEST(chain64_runs_and_energy_balance_converges_at_second_order) {
  double e1, s1, e2, s2;
  long n1, n2;
  if (run_chain(1e-3, &e1, &s1, &n1) != 0 || run_chain(5e-4, &e2, &s2, &n2) != 0) return;
  const double rel = e1 / s1, ratio = e1 / e2;
  printf("    64 links: energy balance %.2e of %.3g J at dt 1 ms, %.2fx smaller at dt/2 (%ld, %ld "
         "steps)\n",
         rel, s1, ratio, n1, n2);
  CHECK(n1 == 2000 && n2 == 4000);
  CHECK(rel < 1e-4);
  /* below 1e-9 the error is rounding, which does not shrink with dt */
  CHECK(rel < 1e-9 || (ratio > 3.3 && ratio < 4.7));
}
