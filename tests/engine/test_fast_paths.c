/* The speed-minded parts of the engine: the factored local transforms of
 * the kinematics and the dynamics sweep (quarter-turn alpha as a signed
 * permutation, other alpha as a rotation) against plain 4x4 products built
 * here from the DH parameters, finite differences of the frames, and each
 * other; the Newmark predictor's iteration count. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "util.h"

#define DEG (M_PI / 180)

/* Reference crane with the chain's alpha replaced (degrees; NAN keeps). */
static cd_model *crane_with_alpha(const double *alpha_deg) {
  char *json = tu_read_file("data/paper-crane.json", NULL);
  CHECK(json != NULL);
  if (!json) return NULL;
  cd_spec s;
  cd_errors err;
  cd_errors_init(&err);
  cd_status st = cd_spec_parse(json, strlen(json), NULL, &s, &err);
  free(json);
  CHECK(st == CD_OK);
  cd_model *m = NULL;
  if (st == CD_OK) {
    for (int p = 1; p < s.nlink; p++)
      if (!isnan(alpha_deg[p - 1])) s.link[p].alpha = alpha_deg[p - 1] * DEG;
    m = cd_model_new(&s, &err);
    cd_spec_free(&s);
  }
  cd_errors_free(&err);
  return m;
}

/* C = A B for 4x4 row-major matrices. */
static void mul4(const double *A, const double *B, double *C) {
  for (int r = 0; r < 4; r++)
    for (int c = 0; c < 4; c++) {
      double s = 0;
      for (int k = 0; k < 4; k++) s += A[4 * r + k] * B[4 * k + c];
      C[4 * r + c] = s;
    }
}

/* Frames of all links by plain 4x4 products from the spec's DH parameters
 * (cos and sin of alpha as computed, no snapping): B_p, 4x4 each. */
static void frames_plain(const cd_model *m, const double *qf, double (*B)[16]) {
  const cd_spec *s = cd_model_spec(m);
  double L[9];
  cd_base_rotation(s->angles == CD_ANGLES_SMALL, qf + 3, L, NULL);
  memset(B[0], 0, sizeof B[0]);
  for (int r = 0; r < 3; r++) {
    for (int c = 0; c < 3; c++) B[0][4 * r + c] = L[3 * r + c];
    B[0][4 * r + 3] = qf[r];
  }
  B[0][15] = 1;
  for (int p = 1; p < s->nlink; p++) {
    const cd_link_spec *l = &s->link[p];
    const int pri = l->joint == CD_JOINT_PRISMATIC;
    const double al = l->alpha, th = l->theta + (pri ? 0 : qf[5 + p]);
    const double d = l->d + (pri ? qf[5 + p] : 0);
    const double RX[16] = {1, 0, 0, 0, 0, cos(al), -sin(al), 0, 0, sin(al), cos(al), 0, 0, 0, 0, 1};
    const double TX[16] = {1, 0, 0, l->a, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    const double RZ[16] = {cos(th), -sin(th), 0, 0, sin(th), cos(th), 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    const double TZ[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, d, 0, 0, 0, 1};
    double A[16], Bm[16], T[16];
    mul4(RX, TX, A);
    mul4(A, RZ, Bm);
    mul4(Bm, TZ, T);
    mul4(B[p - 1], T, B[p]);
  }
}

/* A random full pose: base near the origin, joints anywhere. */
static void random_pose(const cd_model *m, unsigned *seed, double *qf) {
  for (int i = 0; i < cd_model_nfull(m); i++) {
    const double u = (double)rand_r(seed) / RAND_MAX - 0.5;
    qf[i] = i < 6 ? 0.2 * u : 4 * u;
  }
}

static const double quarter_alpha[6] = {NAN, NAN, NAN, NAN, NAN, NAN};
/* every quarter turn, negative and over a full turn, and general angles */
static const double mixed_alpha[6] = {-90, 450, 33, 180, 271.5, -200};

TEST(kin_factored_frames_match_plain_products) {
  const double *sets[2] = {quarter_alpha, mixed_alpha};
  for (int v = 0; v < 2; v++) {
    cd_model *m = crane_with_alpha(sets[v]);
    if (!m) return;
    unsigned seed = 7;
    double err = 0;
    for (int trial = 0; trial < 20; trial++) {
      double qf[T_MAX_COORDS], B[T_MAX_LINKS][12], P[T_MAX_LINKS][16];
      random_pose(m, &seed, qf);
      cd_model_frames(m, qf, B);
      frames_plain(m, qf, P);
      for (int p = 0; p < cd_model_spec(m)->nlink; p++)
        for (int e = 0; e < 12; e++) err = fmax(err, fabs(B[p][e] - P[p][e]));
    }
    /* frames of a ~10 m chain: rounding of a few products, ~1e-15 m; the
     * snapped cos 90 deg differs from the computed one by 6e-17 */
    CHECK(err < 1e-13);
    if (err >= 1e-13) fprintf(stderr, "    set %d: max |B - plain| %.3g\n", v, err);
    cd_model_free(m);
  }
}

/* Frames at qf = q + t q' + t^2/2 q'' (generalised q of the model). */
static void frames_at(const cd_model *m, const double *q, const double *qd, const double *qdd,
                      double t, double (*B)[12]) {
  const int nq = cd_model_ncoord(m), nf = cd_model_nfull(m), nb = nf - nq;
  double qt[T_MAX_COORDS], qf[T_MAX_COORDS];
  for (int i = 0; i < nq; i++) qt[i] = q[i] + t * qd[i] + 0.5 * t * t * qdd[i];
  for (int i = 0; i < nb; i++) qf[i] = cd_model_spec(m)->base_q0[i];
  memcpy(qf + nb, qt, sizeof(double) * nq);
  cd_model_frames(m, qf, B);
}

TEST(kin_factored_rates_match_finite_differences) {
  const double *sets[2] = {quarter_alpha, mixed_alpha};
  for (int v = 0; v < 2; v++) {
    cd_model *m = crane_with_alpha(sets[v]);
    if (!m) return;
    const int nq = cd_model_ncoord(m), nl = cd_model_spec(m)->nlink;
    unsigned seed = 11;
    double e1 = 0, e2 = 0;
    for (int trial = 0; trial < 10; trial++) {
      double q[T_MAX_COORDS], qd[T_MAX_COORDS], qdd[T_MAX_COORDS];
      random_pose(m, &seed, q);
      for (int i = 0; i < nq; i++) {
        qd[i] = (double)rand_r(&seed) / RAND_MAX - 0.5;
        qdd[i] = 2 * ((double)rand_r(&seed) / RAND_MAX - 0.5);
      }
      TU_KIN(k, m);
      cd_kin_motion(m, q, qd, qdd, 0, &k);
      /* h = 1e-4 s: central differences err by h^2 |B'''| ~ 1e-8 and by
       * rounding 1e-16 |B| / h^2 ~ 1e-7 for B'' */
      const double h = 1e-4;
      double Bp[T_MAX_LINKS][12], Bm[T_MAX_LINKS][12], B0[T_MAX_LINKS][12];
      frames_at(m, q, qd, qdd, h, Bp);
      frames_at(m, q, qd, qdd, -h, Bm);
      frames_at(m, q, qd, qdd, 0, B0);
      for (int p = 0; p < nl; p++)
        for (int e = 0; e < 12; e++) {
          e1 = fmax(e1, fabs(k.Bd[p][e] - (Bp[p][e] - Bm[p][e]) / (2 * h)));
          e2 = fmax(e2, fabs(k.Bdd[p][e] - (Bp[p][e] - 2 * B0[p][e] + Bm[p][e]) / (h * h)));
        }
    }
    /* rates of order 10 m/s and 100 m/s^2: the bounds above with margin */
    CHECK(e1 < 1e-6);
    CHECK(e2 < 1e-5);
    if (e1 >= 1e-6 || e2 >= 1e-5) fprintf(stderr, "    set %d: B' %.3g, B'' %.3g\n", v, e1, e2);
    cd_model_free(m);
  }
}

TEST(dyn_general_alpha_path_matches_quarter_path) {
  /* the reference alphas nudged by 1e-7 degree leave the quarter-turn
   * path: forces and mass matrix must agree with it to the size of the
   * nudge (1.7e-9 rad times lever arms of ~10 m) */
  double nudged[6];
  cd_model *ref = crane_with_alpha(quarter_alpha);
  if (!ref) return;
  for (int p = 1; p < cd_model_spec(ref)->nlink; p++)
    nudged[p - 1] = cd_model_spec(ref)->link[p].alpha / DEG + 1e-7;
  cd_model *gen = crane_with_alpha(nudged);
  if (!gen) return;
  const int nq = cd_model_ncoord(ref);
  unsigned seed = 5;
  double et = 0, ea = 0, st = 0, sa = 0;
  for (int trial = 0; trial < 10; trial++) {
    double q[T_MAX_COORDS], qd[T_MAX_COORDS], qdd[T_MAX_COORDS];
    random_pose(ref, &seed, q);
    for (int i = 0; i < nq; i++) {
      qd[i] = (double)rand_r(&seed) / RAND_MAX - 0.5;
      qdd[i] = (double)rand_r(&seed) / RAND_MAX - 0.5;
    }
    double t1[T_MAX_COORDS] = {0}, t2[T_MAX_COORDS] = {0};
    double A1[T_MAX_COORDS * T_MAX_COORDS], A2[T_MAX_COORDS * T_MAX_COORDS];
    TU_KIN(k1, ref);
    TU_KIN(k2, gen);
    cd_kin_motion(ref, q, qd, qdd, 1, &k1);
    cd_kin_motion(gen, q, qd, qdd, 1, &k2);
    cd_dyn_forces(ref, &k1, t1);
    cd_dyn_forces(gen, &k2, t2);
    cd_dyn_mass(ref, &k1, A1);
    cd_dyn_mass(gen, &k2, A2);
    for (int i = 0; i < nq; i++) {
      et = fmax(et, fabs(t1[i] - t2[i]));
      st = fmax(st, fabs(t1[i]));
      for (int j = 0; j < nq; j++) {
        ea = fmax(ea, fabs(A1[nq * i + j] - A2[nq * i + j]));
        sa = fmax(sa, fabs(A1[nq * i + j]));
      }
    }
  }
  CHECK(et < 1e-6 * st);
  CHECK(ea < 1e-6 * sa);
  if (et >= 1e-6 * st || ea >= 1e-6 * sa)
    fprintf(stderr, "    tau %.3g of %.3g, A %.3g of %.3g\n", et, st, ea, sa);
  cd_model_free(ref);
  cd_model_free(gen);
}

TEST(newmark_predictor_needs_one_iteration_per_step) {
  /* the extrapolating predictor (newmark.c) starts each step within tol of
   * the converged accelerations: one evaluation per step but the few after
   * each acceleration jump (2.8 with the old quadratic predictor) */
  cd_model *m = tu_reference_model();
  if (!m) return;
  cd_data *d = cd_data_new(m);
  cd_result r;
  CHECK(cd_simulate(m, d, &r, NULL) == CD_OK);
  CHECK(r.summary.steps == 12000);
  CHECK(r.summary.iter_mean < 1.01);
  CHECK(r.summary.iter_max <= 4);
  if (r.summary.iter_mean >= 1.01)
    fprintf(stderr, "    iterations per step %.4f (max %d)\n", r.summary.iter_mean,
            r.summary.iter_max);
  cd_result_free(&r);
  cd_data_free(d);
  cd_model_free(m);
}

/* The cranes of the fast paths' tests against the trace form: the
 * reference crane, its rigid twin and random chains of the regression data
 * with prismatic joints (f < NFAST - 1), then the reference crane with
 * general DH angles. */
static const char *const fast_files[] = {
    "tests/engine/regression/reference.json", "tests/engine/regression/rigid.json",
    "tests/engine/regression/random-02.json", "tests/engine/regression/random-03.json",
    "tests/engine/regression/random-19.json", "tests/engine/regression/random-23.json"};
#define NFAST (sizeof fast_files / sizeof *fast_files + 1)

static cd_model *fast_crane(size_t f) {
  if (f + 1 == NFAST) return crane_with_alpha(mixed_alpha);
  char *json = tu_read_file(fast_files[f], NULL);
  CHECK(json != NULL);
  if (!json) return NULL;
  cd_model *m = tu_model_from_json(json);
  free(json);
  return m;
}

/* The recursive Newton-Euler evaluation (recursive.c) against the kinetic
 * energy trace (cd_kin_motion + cd_dyn_forces) at random states: the same
 * generalised forces (inertia, velocity terms, gravity) to rounding, for
 * the reference crane with quarter-turn and general DH angles, its rigid
 * twin and the random chains of the regression data with prismatic
 * joints. Tolerance: 1e-12 of the largest force (both sums round at
 * ~1e-16 relative of terms up to ~1e3 times the result). */
TEST(dyn_recursive_matches_kinetic_energy_trace) {
  unsigned seed = 11;
  for (size_t f = 0; f < NFAST; f++) {
    cd_model *m = fast_crane(f);
    if (!m) continue;
    CHECK(!m->small);
    const int nq = cd_model_ncoord(m);
    double et = 0, st = 0;
    for (int trial = 0; trial < 10; trial++) {
      double qf[T_MAX_COORDS] = {0}, q[T_MAX_COORDS], qd[T_MAX_COORDS], qdd[T_MAX_COORDS];
      random_pose(m, &seed, qf);
      for (int i = 0; i < nq; i++) {
        q[i] = qf[m->rigid ? i + 6 : i];
        qd[i] = 2 * ((double)rand_r(&seed) / RAND_MAX - 0.5);
        qdd[i] = 2 * ((double)rand_r(&seed) / RAND_MAX - 0.5);
      }
      double t1[T_MAX_COORDS] = {0}, t2[T_MAX_COORDS] = {0};
      TU_KIN(k1, m);
      TU_KIN(k2, m);
      cd_kin_motion(m, q, qd, qdd, 1, &k1);
      cd_dyn_forces(m, &k1, t1);
      cd_dyn_recursive(m, q, qd, qdd, &k2, t2);
      for (int i = 0; i < nq; i++) {
        et = fmax(et, fabs(t1[i] - t2[i]));
        st = fmax(st, fabs(t1[i]));
      }
    }
    CHECK_MSG(et <= 1e-12 * st, "crane %zu: |tau difference| %.3g of %.3g", f, et, st);
    printf("    crane %zu: largest difference %.2g of %.3g\n", f, et, st);
    cd_model_free(m);
  }
}

/* The supports' forces for an orthogonal base rotation (cd_supports_rotation:
 * L' = [w]x L, the elements' moment about the base origin projected on the
 * rotation axes, after cd_dyn_recursive) against the trace form with the
 * partials L_k (cd_supports_forces after cd_kin_motion) at random states:
 * the same generalised forces, element forces, potential and dissipated
 * power to 1e-12 of the largest, for the reference crane (dampers added),
 * its tipping twin (unilateral elements) and the random flexible cranes of
 * the regression data. */
TEST(supports_rotation_matches_trace_form) {
  static const char *const files[] = {
      "tests/engine/regression/reference.json", "tests/engine/regression/tipping.json",
      "tests/engine/regression/random-03.json", "tests/engine/regression/random-06.json",
      "tests/engine/regression/random-13.json", "tests/engine/regression/random-19.json"};
  unsigned seed = 5;
  for (size_t f = 0; f < sizeof files / sizeof *files; f++) {
    char *json = tu_read_file(files[f], NULL);
    CHECK(json != NULL);
    if (!json) continue;
    cd_model *m = tu_model_from_json(json);
    free(json);
    if (!m) continue;
    CHECK(!m->small && !m->rigid);
    /* dampers on every element, so that d' counts */
    for (int i = 0; i < m->nel; i++)
      if (m->el[i].b == 0) m->el[i].b = 0.05 * m->el[i].c;
    const int nq = cd_model_ncoord(m);
    double et = 0, st = 0, ef = 0, sf = 0, ev = 0, sv = 0;
    for (int trial = 0; trial < 20; trial++) {
      double q[T_MAX_COORDS], qd[T_MAX_COORDS], qdd[T_MAX_COORDS] = {0};
      random_pose(m, &seed, q);
      /* small base motion about the given pose, so that some unilateral
       * elements are in contact and some are not */
      for (int i = 0; i < 6; i++)
        q[i] = m->qf0[i] + 0.02 * ((double)rand_r(&seed) / RAND_MAX - 0.5);
      for (int i = 0; i < nq; i++) qd[i] = 2 * ((double)rand_r(&seed) / RAND_MAX - 0.5);
      double t1[T_MAX_COORDS] = {0}, t2[T_MAX_COORDS] = {0}, f1[T_MAX_SDES * 3], f2[T_MAX_SDES * 3],
             v1, v2, p1, p2;
      TU_KIN(k1, m);
      TU_KIN(k2, m);
      cd_kin_motion(m, q, qd, qdd, 1, &k1);
      cd_supports_forces(m, q, qd, &k1, t1, f1, &v1, &p1);
      cd_dyn_recursive(m, q, qd, qdd, &k2, t2);
      for (int i = 0; i < nq; i++) t2[i] = 0;
      cd_supports_rotation(m, q, qd, &k2, t2, f2, &v2, &p2);
      for (int i = 0; i < nq; i++) et = fmax(et, fabs(t1[i] - t2[i])), st = fmax(st, fabs(t1[i]));
      for (int i = 0; i < m->nel; i++)
        ef = fmax(ef, fabs(f1[i] - f2[i])), sf = fmax(sf, fabs(f1[i]));
      ev = fmax(ev, fmax(fabs(v1 - v2), fabs(p1 - p2)));
      sv = fmax(sv, fmax(fabs(v1), fabs(p1)));
    }
    CHECK(st > 0 && sf > 0);
    CHECK_MSG(et <= 1e-12 * st, "crane %zu: |tau difference| %.3g of %.3g", f, et, st);
    CHECK_MSG(ef <= 1e-12 * sf, "crane %zu: |element force difference| %.3g of %.3g", f, ef, sf);
    CHECK_MSG(ev <= 1e-12 * sv, "crane %zu: |energy or power difference| %.3g of %.3g", f, ev, sv);
    printf("    crane %zu: largest differences %.2g of %.3g (tau), %.2g of %.3g (elements)\n", f,
           et, st, ef, sf);
    cd_model_free(m);
  }
}

/* The mass matrix by composite bodies (cd_dyn_mass_recursive) against the
 * trace form A_ij = tr(D_i Hc D_j^T) (cd_kin_frames + cd_dyn_mass) at
 * random poses: every entry to 1e-12 of the largest, for the cranes of the
 * recursive evaluation's test (quarter-turn and general DH angles, rigid
 * and flexible bases, prismatic joints). */
TEST(dyn_mass_recursive_matches_trace_form) {
  unsigned seed = 17;
  for (size_t f = 0; f < NFAST; f++) {
    cd_model *m = fast_crane(f);
    if (!m) continue;
    CHECK(!m->small);
    const int nq = cd_model_ncoord(m);
    double *A1 = calloc((size_t)nq * nq, sizeof *A1), *A2 = calloc((size_t)nq * nq, sizeof *A2);
    double e = 0, s = 0;
    for (int trial = 0; trial < 10 && A1 && A2; trial++) {
      double qf[T_MAX_COORDS] = {0}, q[T_MAX_COORDS];
      random_pose(m, &seed, qf);
      if (m->rigid) memcpy(qf, m->qf0, 6 * sizeof(double));
      for (int i = 0; i < nq; i++) q[i] = qf[m->rigid ? i + 6 : i];
      TU_KIN(k1, m);
      TU_KIN(k2, m);
      cd_kin_frames(m, qf, &k1);
      cd_dyn_mass(m, &k1, A1);
      cd_dyn_mass_recursive(m, q, &k2, A2);
      for (int i = 0; i < nq * nq; i++) e = fmax(e, fabs(A1[i] - A2[i])), s = fmax(s, fabs(A1[i]));
    }
    CHECK(s > 0);
    CHECK_MSG(e <= 1e-12 * s, "crane %zu: |A difference| %.3g of %.3g", f, e, s);
    printf("    crane %zu: largest difference %.2g of %.3g\n", f, e, s);
    free(A1);
    free(A2);
    cd_model_free(m);
  }
}

/* The samples' frames and kinetic energy from the link motions in their
 * own frames (cd_kin_frames_kinetic) against the frame rates (cd_kin_rates)
 * and the trace 1/2 sum_p tr(B'_p H_p B'_p^T) at random states: the same
 * frames to the bit, the same energy to 1e-13 relative, for the cranes of
 * dyn_recursive_matches_kinetic_energy_trace. */
TEST(kin_frames_kinetic_matches_trace) {
  unsigned seed = 23;
  for (size_t f = 0; f < NFAST; f++) {
    cd_model *m = fast_crane(f);
    if (!m) continue;
    const int nq = cd_model_ncoord(m);
    double et = 0;
    for (int trial = 0; trial < 10; trial++) {
      double qf[T_MAX_COORDS] = {0}, q[T_MAX_COORDS], qd[T_MAX_COORDS];
      random_pose(m, &seed, qf);
      for (int i = 0; i < nq; i++) {
        q[i] = qf[m->rigid ? i + 6 : i];
        qd[i] = 2 * ((double)rand_r(&seed) / RAND_MAX - 0.5);
      }
      TU_KIN(k1, m);
      TU_KIN(k2, m);
      cd_kin_rates(m, q, qd, &k1);
      double trace = 0;
      for (int p = 0; p < m->nlink; p++)
        for (int a = 0; a < 3; a++)
          for (int i = 0; i < 4; i++)
            for (int j = 0; j < 4; j++)
              trace += k1.Bd[p][4 * a + i] * m->H[p][4 * i + j] * k1.Bd[p][4 * a + j];
      cd_model_full_pose(m, q, qf);
      double Vg;
      const double T = cd_kin_frames_kinetic(m, qf, qd, &k2, &Vg);
      CHECK(Vg == cd_dyn_gravity_energy(m, &k1));
      int same = 1;
      for (int p = 0; p < m->nlink; p++)
        for (int e = 0; e < 12; e++) same &= k1.B[p][e] == k2.B[p][e];
      for (int e = 0; e < 9; e++) same &= k1.L[e] == k2.L[e];
      CHECK(same);
      et = fmax(et, fabs(T - 0.5 * trace) / (0.5 * trace));
    }
    CHECK_MSG(et <= 1e-13, "crane %zu: kinetic energy off by %.3g relative", f, et);
    printf("    crane %zu: largest relative difference %.2g\n", f, et);
    cd_model_free(m);
  }
}
