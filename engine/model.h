/* Internal header of the engine: the compiled model, the per-run data and
 * the stage functions shared between the engine's files.
 *
 * Matrices: a frame is the top 3 rows of a 4x4 homogeneous transform,
 * 3x4 row-major (double[12], element (r,c) at [4r+c]); pseudo-inertia
 * matrices are 4x4 row-major (double[16]).
 */
#ifndef CD_MODEL_H
#define CD_MODEL_H

#include "cranedyn.h"

#include <math.h>

#define F(r, c) ((r)*4 + (c))

/* Highest order of the polynomial extrapolation that predicts the
 * accelerations of a Newmark step (newmark.c). */
#define CD_PRED_MAX 5

/* The leading dimension of Newmark's n x n matrices J, J^-1 (newmark.c,
 * cd_chol_inverse): rows padded to whole blocks of four. */
#define CD_LD(n) (((n) + 3) & ~3)

/* One spring-damper element acting along a fixed axis of {O}. */
typedef struct {
  int sde, axis; /* SDE index, 0/1/2 = x/y/z */
  double c, b;   /* N/m, N s/m */
  double p[3];   /* m, base-fixed point in frame {1} (at + point) */
  double r0;     /* m, axis component of the point at the initial pose */
  int unilateral;
} cd_sde_el;

/* The constants of link p that recursive.c's passes read, side by side.
 * kind: 6 (quarter turn of alpha, or 4 for a general alpha) + 4 + (a != 0)
 * for a prismatic joint, (a != 0) + 2 (d != 0) for a revolute one (which
 * products with r = RotX (a, 0, d) are left out: they are zero); load: 2
 * hmask + (Io diagonal), bit i of hmask set when component i of the first
 * moment h = m c is nonzero. The others as in cd_model (H: mass H[15], h
 * = (H[3], H[7], H[11])). */
typedef struct {
  int kind, load;
  double ca, sa, a, theta0, d0;
  double mass, h[3], Io[9];
} cd_rne_link;

/* One row of bilateral support elements, one a lane (model.h, cd_model.el_row). */
typedef struct {
  double p[3][4], r0[4], c[4], b[4];
  int n[4]; /* the element (index into el and the forces fel) or -1 */
} cd_el_row;

/* The arrays are sized from the spec and point into one block (cd_model_new):
 * per link (nlink), per full or generalised coordinate (nfull >= nq), per
 * support element slot (3 nsde), per point (npoint). */
struct cd_model {
  cd_spec spec; /* deep copy, SI units */
  int nlink;    /* base + chain */
  int nchain;   /* nlink - 1 */
  int rigid;    /* base fixed */
  int small;    /* linearised base rotation (eq. 5.2) */
  int nb;       /* 6 if flexible, 0 if rigid */
  int nq;       /* generalised coordinates: nb + nchain */
  int nfull;    /* 6 + nchain */
  double g;     /* m/s^2 */
  /* a rigid base: its rotation L at the given angles, their sines and
   * cosines, gravity's upward acceleration g L^T e3 in its frame
   * (recursive.c) */
  double rigid_L[9], rigid_sc[3][2], rigid_ao[3];
  double (*H)[16];        /* pseudo-inertia, link frame, with loads */
  double (*Io)[9];        /* inertia tensor about the link origin, tr(J) E - J */
  int *io_diag;           /* Io diagonal (axes of the link principal at its origin) */
  int *h_axis;            /* centre of mass on this axis of the link frame, or -1 */
  double *mass;           /* kg, with loads */
  double (*com)[3];       /* m, link frame, with loads */
  double (*Fx)[12];       /* RotX(alpha) TransX(a) of chain link p */
  double *ca, *sa, *dh_a; /* cos, sin alpha; a */
  int *quarter;           /* alpha = quarter * 90 deg exactly, or -1 */
  double *theta0, *d0;
  cd_rne_link *rne; /* (nlink) recursive.c's copies of the per-link constants */
  int *prismatic;
  /* coordinates */
  int ndrive, nfree;
  int *drive_q;               /* (nq) coordinate of drive k */
  int *drive_link;            /* (nlink) link of drive k */
  int *free_q;                /* (nq) coordinate of free unknown k */
  int *is_driven;             /* (nq) */
  const cd_profile **profile; /* (nq) of a driven coordinate */
  double *qf0;                /* (nfull) full pose given as initial state */
  double *qdf0;               /* (nfull) */
  /* supports */
  int nel;
  cd_sde_el *el;      /* (3 nsde) grouped by axis: el_bi, el_uni below */
  int *slot_el;       /* (3 nsde) element of slot 3 k + axis of SDE k, or -1 */
  double (*sde_z)[3]; /* (nsde) base point of SDE k's z element (or its location) */
  int nuni, *uni_el;  /* (3 nsde) the unilateral elements */
  /* el is grouped by axis (x, y, z), the bilateral elements of each axis
   * first: el[el_uni[a - 1] .. el_bi[a]) bilateral along a (el_uni[-1] read
   * as 0), then unilateral up to el_uni[a]. The bilateral ones also by
   * rows for supports.c's four-wide loop: row i holds the i-th bilateral
   * element of each axis in lane x, y, z (lane 3 and the lanes of an axis
   * with fewer elements empty: c = b = 0, element -1) */
  int el_bi[3], el_uni[3];
  int el_rows;
  cd_el_row *el_row; /* (nsde) */
  /* some bilateral element has damping (b != 0); else supports.c leaves
   * out their rates d' (b d' and the power (f - c d) d' are zero) */
  int el_bi_damped;
  /* joint springs on free joints: coordinate, c, b, q0 */
  int nspring;
  int *spring_q; /* (nlink) */
  double *spring_c, *spring_b, *spring_q0;
  /* points */
  int npoint;
  int *point_link;       /* (npoint) */
  double (*point_at)[3]; /* (npoint) */
  /* acceleration jumps of the drive profiles in (0, t_end) */
  int njump;
  double *jump;            /* sorted, unique */
  const char **coord_name; /* (nfull) "x".."phi", then the chain's (spec) names */
  void *block;             /* the allocation the arrays above share */
};

/* Sines and cosines of the angles last seen, per full coordinate: the next
 * call with a nearby angle (Newmark iterations, the next step) is exact from
 * these by the angle-sum formula, without calling sincos. */
typedef struct {
  double *x;       /* (nfull) the angle; +inf: none yet (cd_kin_init) */
  double (*sc)[2]; /* (nfull) its sine and cosine */
} cd_trig;

/* Motion of a link in its own frame for the recursive evaluation
 * (recursive.c): angular velocity w, angular acceleration wd, acceleration
 * of the origin ao (gravity folded in as an upward acceleration). */
typedef struct {
  double w[3], wd[3], ao[3];
} cd_link_motion;

/* The d'Alembert force f and moment n about the origin of a link, in its
 * own frame (recursive.c). */
typedef struct {
  double f[3], n[3];
} cd_link_load;

/* Kinematic state of all links for one (q, q', q'') (the workspace of the
 * dynamics stages). Its arrays are sized from the model: cd_kin_alloc (or
 * a cd_data's, made with it); cd_kin_init forgets the cached sines. */
typedef struct {
  int nfull;
  cd_trig trig;
  double sc[3][2];    /* sin, cos of psi, theta, phi */
  double L[9];        /* base rotation (or its linearisation), row-major */
  double Lk[3][9];    /* dL/d(psi, theta, phi) (not made by recursive.c) */
  double w0[3];       /* world angular velocity of the base (recursive.c) */
  double (*B)[12];    /* (nlink) frames in {O} */
  double (*Bd)[12];   /* (nlink) time derivatives */
  double (*Bdd)[12];  /* (nlink) second time derivatives (+ gravity) */
  double (*sct)[3];   /* (nlink) sin, cos of theta and d of the local
                       * transform B~ of each chain link */
  cd_link_motion *lm; /* (nlink) recursive.c */
  double *qf;         /* (nfull) scratch: the full pose (kinematics.c, recursive.c) */
  double (*Hc)[16];   /* (nlink) scratch of cd_dyn_mass: composite inertias */
  double (*Bt)[12];   /* (nlink) scratch of cd_dyn_mass: local transforms */
  double *cm;         /* (nlink) scratch of cd_dyn_mass_recursive: composite masses, */
  double (*ch)[3];    /* (nlink) first moments */
  double (*cI)[9];    /* (nlink) and inertias about the link origins */
  double *fel;        /* (3 nsde) scratch of the supports' element forces */
  void *block;        /* cd_kin_alloc's allocation (NULL in a cd_data) */
} cd_kin;

/* n entries of size bytes at offset *at of base (8-byte aligned), or NULL
 * when only counting (base NULL); *at moves on. For the one-block layouts
 * of the model, the kinematic state and the per-run data. */
static inline void *cd_take(char *base, size_t *at, size_t n, size_t size) {
  void *p = base ? base + *at : NULL;
  *at += (n * size + 7) & ~(size_t)7;
  return p;
}

/* Scratch vectors of the stages (cd_data.ws, nfull doubles each), one per
 * use so that nested calls never share one. */
enum {
  CD_WS_NM_QS,
  CD_WS_NM_QDS,
  CD_WS_NM_A,
  CD_WS_NM_Q,
  CD_WS_NM_QD, /* newmark.c */
  CD_WS_NM_TAU,
  CD_WS_NM_FON,
  CD_WS_NM_FO,
  CD_WS_NM_CORR,
  CD_WS_NM_R,
  CD_WS_EV_TAU,
  CD_WS_EV_ACC, /* evaluate.c */
  CD_WS_EQ_TAU,
  CD_WS_EQ_Q,
  CD_WS_EQ_GP,
  CD_WS_EQ_GM, /* equilibrium.c */
  CD_WS_EQ_G,
  CD_WS_EQ_W,
  CD_WS_EQ_STEP,
  CD_WS_EQ_QT,
  CD_WS_MODES_W, /* modes.c */
  CD_WS_N
};

struct cd_data {
  const cd_model *m;
  double t;
  double *q, *qd, *qdd; /* (nq; CD_LD(nfull) long, zeros past nq) */
  double *P;            /* (nlink; CD_LD(nlink) long) */
  cd_kin kin;
  double *zero;        /* (nfull) zeros, never written */
  double *ws[CD_WS_N]; /* (CD_LD(nfull) each) scratch, see CD_WS_* */
  /* cd_stability_step's (stability.c): the z force of every SDE now and
   * at rest (sample 0), the line constants of the pair (stab_a, stab_b) of
   * most loaded supports they were formed for (stab_a -1: none) with the
   * other supports of that pair (stab_other), whether the rest forces are
   * loaded (6 nsde + 3 doubles, nsde ints) */
  double *stab;
  int *stab_other;
  int stab_a, stab_b, stab_rest;
  /* cd_summary_step's (sample.c): the step ranges sde_step by element
   * (d->fel's order), min and max (3 nsde each) */
  double *rng_lo, *rng_hi;
  /* workspace: the matrices below point into one block sized from the
   * model (nq x nq each, A_KF ndrive x nfree) by cd_data_new, so that a run
   * allocates nothing and a long chain costs memory as its size */
  double *A; /* mass matrix (nq x nq) */
  /* Newmark's iteration matrix J (its Cholesky factor U = L^T in the upper
   * triangle), its inverse (nfree x nfree, leading dimension CD_LD(nfree),
   * the space of nq x CD_LD(nq)), the scratch of the inversion
   * and the driven rows A_KF (ndrive x nfree) of the mass matrix it was
   * formed with; only cd_newmark_step writes them */
  double *J, *Jinv, *Jx, *AKF; /* AKF by columns: nfree x CD_LD(ndrive) */
  /* cd_solve_acc's own: the factorised A_FF and A_KF at the state solved */
  double *Aff, *Akf;
  double *Ksde, *Csde; /* constant support stiffness and damping */
  /* static equilibrium and modes: stiffness, mass, eigenvectors and the
   * generalised eigenproblem's scratch (3 nq x nq) */
  double *eqK, *eqM, *eqV, *eig;
  double *block; /* the allocation the pointers above share */
  /* the predictions of the free accelerations of the next step by the
   * polynomials of order l = 0..nhist through those of the last l + 1
   * steps (newmark.c) */
  double *pred[CD_PRED_MAX + 1]; /* (CD_LD(nq) each; zeros past nfree) */
  int nhist;                     /* how many of them are valid (same step size) */
  int pred_order;                /* order of the next prediction, <= nhist */
  double h_last;                 /* s, size of the last step */
  int J_valid, J_age;            /* J formed in this run; steps since */
  int iter_last;                 /* iterations of the last step */
  /* drive k's acceleration just before a time in (acc_lo, acc_hi]
   * (cd_profile_acc_before; acc_hi = -inf: none yet) */
  double *acc, *acc_lo, *acc_hi; /* (ndrive each) */
  double acc_span[2];            /* the intersection of the (acc_lo, acc_hi] */
  char *contact;                 /* (3 nsde) unilateral element in contact */
  long iter_total, steps;
  int iter_max;
  double e_diss, e_work; /* J, accumulated */
  double p_diss, p_work; /* W, at the current state */
  /* the supports at the state of the last evaluation (cd_eval_tau): the
   * force of every SDE element, the spring potential, the dissipated
   * power; the summary and the samples take them from here */
  double *fel; /* (3 nsde) */
  double v_spring, p_diss_eval;
};

/* Columns 1, 2 of X RotX(alpha) from columns x1, x2 of X (a row vector
 * times RotX): a signed permutation when alpha is a whole number of
 * quarter turns (quarter >= 0), else the rotation by (ca, sa). */
static inline void cd_rotx_row(int quarter, double ca, double sa, double x1, double x2, double *y1,
                               double *y2) {
  switch (quarter) {
  case 0: *y1 = x1, *y2 = x2; break;
  case 1: *y1 = x2, *y2 = -x1; break;
  case 2: *y1 = -x1, *y2 = -x2; break;
  case 3: *y1 = -x2, *y2 = x1; break;
  default: *y1 = ca * x1 + sa * x2, *y2 = ca * x2 - sa * x1; break;
  }
}

/* Rows 1, 2 of RotX(alpha) v from rows v1, v2 of v (RotX times a column). */
static inline void cd_rotx_col(int quarter, double ca, double sa, double v1, double v2, double *z1,
                               double *z2) {
  cd_rotx_row(quarter < 0 ? -1 : (4 - quarter) % 4, ca, -sa, v1, v2, z1, z2);
}

/* sin and cos of angle x of coordinate i, from the cached values of a nearby
 * angle when there is one (angle-sum formula): with |e| < 0.05 the series
 * of sin e to e^7 and cos e to e^8 err by less than e^9/9! < 6e-18, below
 * the rounding of sincos. */
static inline void cd_trig_sc(cd_trig *t, int i, double x, double *s, double *c) {
  typedef double v2 __attribute__((vector_size(16)));
  const double e = x - t->x[i]; /* +-inf or NaN when there is none */
  if (fabs(e) < 0.05) {
    /* ce = 1 - e2 (1/2 - e2 (1/24 - e2 (1/720 - e2/40320))) and se = e (1 -
     * e2 (1/6 - e2 (1/120 - e2/5040))) side by side (the same operations
     * in the same order), then s = s0 ce + c0 se, c = c0 ce - s0 se */
    const double e2 = e * e;
    const v2 ee = {e2, e2};
    v2 h = {1.0 / 40320, 1.0 / 5040};
    h = (v2){1.0 / 720, 1.0 / 120} - ee * h;
    h = (v2){1.0 / 24, 1.0 / 6} - ee * h;
    h = (v2){1.0 / 2, 1} - ee * h;
    h = (v2){1, 0} - (v2){e2, -e} * h; /* (ce, se) */
    const double s0 = t->sc[i][0], c0 = t->sc[i][1];
    const v2 a = (v2){s0, c0} * h[0], b = (v2){c0, s0} * h[1];
    *s = a[0] + b[0];
    *c = a[1] - b[1];
    return;
  }
  sincos(x, s, c);
  t->x[i] = x, t->sc[i][0] = *s, t->sc[i][1] = *c;
}

/* sin, cos of theta and d of the local transform B~_p at joint value qj
 * of a revolute joint p (theta0 + qj, d0: the link's constants) and of a prismatic one (its
 * constant theta0 from the cache as it is, d0 + qj); cd_kin_joint for
 * either. */
static inline void cd_kin_joint_rev(cd_kin *k, int p, double theta0, double d0, double qj) {
  double *sct = k->sct[p];
  cd_trig_sc(&k->trig, 5 + p, theta0 + qj, &sct[0], &sct[1]);
  sct[2] = d0;
}
static inline void cd_kin_joint_prism(cd_kin *k, int p, double theta0, double d0, double qj) {
  double *sct = k->sct[p];
  const int i = 5 + p;
  if (k->trig.x[i] == theta0)
    sct[0] = k->trig.sc[i][0], sct[1] = k->trig.sc[i][1];
  else
    cd_trig_sc(&k->trig, i, theta0, &sct[0], &sct[1]);
  sct[2] = d0 + qj;
}
static inline void cd_kin_joint(const cd_model *m, cd_kin *k, int p, double qj) {
  if (m->prismatic[p])
    cd_kin_joint_prism(k, p, m->theta0[p], m->d0[p], qj);
  else
    cd_kin_joint_rev(k, p, m->theta0[p], m->d0[p], qj);
}

/* The hot stages of the evaluation and the Newmark step are also compiled for AVX2 and the
 * clone is chosen when the engine is loaded (GCC/clang target_clones, an
 * ifunc): the same IEEE operations in the same order (no FMA: AVX2 does not
 * include it, and ISO C mode does not contract), so bitwise the same results
 * as the default SSE2 code, in fewer instructions (three-operand forms
 * instead of register copies). CD_NO_CLONES turns it off. GCC only: clang
 * 14 names a clone's dispatcher so that a call from another file does not
 * link (seen in the libFuzzer build). */
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(CD_NO_CLONES)
#define CD_HOT __attribute__((target_clones("avx2", "default")))
#else
#define CD_HOT
#endif

/* The base rotation L = Rz(psi) Ry(theta) Rx(phi) (eq. 5.1) from the sines
 * and cosines sc of psi, theta, phi. */
static inline void cd_rotation_zyx(const double sc[3][2], double L[9]) {
  const double sps = sc[0][0], cps = sc[0][1], sth = sc[1][0], cth = sc[1][1];
  const double sph = sc[2][0], cph = sc[2][1];
  L[0] = cps * cth;
  L[1] = cps * sth * sph - sps * cph;
  L[2] = cps * sth * cph + sps * sph;
  L[3] = sps * cth;
  L[4] = sps * sth * sph + cps * cph;
  L[5] = sps * sth * cph - cps * sph;
  L[6] = -sth;
  L[7] = cth * sph;
  L[8] = cth * cph;
}

/* World angular velocity w = psi' e_z + theta' u_theta + phi' u_phi of the
 * base and the part al = d u_theta/dt theta' + d u_phi/dt phi' of its
 * angular acceleration not linear in a'' (large angles; from k->sc). */
static inline void cd_base_rates(const cd_kin *k, const double ad[3], double w[3], double al[3]) {
  const double sps = k->sc[0][0], cps = k->sc[0][1], sth = k->sc[1][0], cth = k->sc[1][1];
  const double dps = ad[0], dth = ad[1], dph = ad[2];
  w[0] = -sps * dth + cps * cth * dph;
  w[1] = cps * dth + sps * cth * dph;
  w[2] = dps - sth * dph;
  al[0] = -cps * dps * dth + (-sps * dps * cth - cps * sth * dth) * dph;
  al[1] = -sps * dps * dth + (cps * dps * cth - sps * sth * dth) * dph;
  al[2] = -cth * dth * dph;
}

/* model.c */
void cd_model_full_pose(const cd_model *m, const double *q, double *qf);

/* kinematics.c */
void cd_base_rotation(int small, const double a[3], double L[9], double Lk[3][9]);
/* Points k's arrays into base (no sines cached yet; base NULL: only counts) and returns
 * the bytes they take; cd_kin_alloc allocates them, cd_kin_free frees. */
size_t cd_kin_layout(const cd_model *m, cd_kin *k, char *base);
int cd_kin_alloc(const cd_model *m, cd_kin *k); /* 0 ok, -1 out of memory */
void cd_kin_free(cd_kin *k);
void cd_kin_init(cd_kin *k);
void cd_kin_base(const cd_model *m, const double a[3], cd_kin *k);
void cd_kin_frames(const cd_model *m, const double *qf, cd_kin *k);
void cd_kin_rates(const cd_model *m, const double *q, const double *qd, cd_kin *k);
double cd_kin_frames_kinetic(const cd_model *m, const double *qf, const double *qd, cd_kin *k,
                             double *gravity);
void cd_kin_local(const cd_model *m, const cd_kin *k, int p, double *T);
void cd_kin_motion(const cd_model *m, const double *q, const double *qd, const double *qdd,
                   int with_gravity, cd_kin *k);

/* dynamics.c */
void cd_dyn_forces(const cd_model *m, const cd_kin *k, double *tau);
/* recursive.c */
void cd_dyn_recursive(const cd_model *m, const double *q, const double *qd, const double *qdd,
                      cd_kin *k, double *tau);
void cd_dyn_mass_recursive(const cd_model *m, const double *q, cd_kin *k, double *A);
void cd_dyn_mass(const cd_model *m, const cd_kin *k, double *A);
double cd_dyn_gravity_energy(const cd_model *m, const cd_kin *k);

/* supports.c */
void cd_supports_forces(const cd_model *m, const double *q, const double *qd, const cd_kin *k,
                        double *tau, double *fel, double *energy, double *pdiss);
void cd_supports_rotation(const cd_model *m, const double *q, const double *qd, const cd_kin *k,
                          double *tau, double *fel, double *energy, double *pdiss);
void cd_supports_linear(const cd_model *m, double *K, double *C);

/* drives.c */
int cd_drives_jumps(const cd_spec *s, double t_end, double **jumps);
double cd_profile_acc_before(const cd_profile *p, double t, double *lo, double *hi);

/* linalg.c */
int cd_chol(double *a, int n, int lda);
int cd_chol_inverse(double *a, int n, int ld, double *x, double *inv);
void cd_chol_solve(const double *l, int n, int lda, double *b);
int cd_sym_eig(double *a, int n, double *w, double *v);
int cd_gen_eig(const double *K, const double *M, int n, double *w, double *v, double *work);

/* equilibrium.c */
void cd_equilibrium_matrices(const cd_model *m, cd_data *d, const double *q, double *K, double *M);
cd_status cd_equilibrium(const cd_model *m, cd_data *d, double *residual, int *iterations,
                         cd_failure *fail);

/* evaluate.c: the forward evaluation (equilibrium, Newmark, re-solves) */
void cd_eval_tau(const cd_model *m, cd_data *d, const double *q, const double *qd,
                 const double *qdd, double *tau);
void cd_eval_rest(const cd_model *m, cd_data *d, const double *q, const double *qd, double *fo);
void cd_eval_mass(const cd_model *m, cd_data *d, const double *q);
void cd_drive_forces(const cd_model *m, const double *tau, const double *AKF, const double *da,
                     double *P);
void cd_solve_acc(const cd_model *m, cd_data *d, double t, int side);

/* sample.c: the result series, the samples and the per-step summary */
void cd_result_shape(const cd_model *m, cd_result *r);
int cd_result_alloc_series(const cd_model *m, cd_result *r, int n, int max_events);
void cd_sample_record(const cd_model *m, cd_data *d, cd_result *r, int j);
void cd_summary_step(const cd_model *m, cd_data *d, cd_result *r);

/* stability.c */
void cd_stability_step(const cd_model *m, cd_data *d, cd_result *r, const double *fel);

/* newmark.c */
cd_status cd_newmark_step(const cd_model *m, cd_data *d, double t1, cd_failure *fail);

#endif
