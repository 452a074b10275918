/* Helpers of the physics tests: spec variants of the reference crane, an
 * independent evaluation of the energies (from the spec's masses and the
 * frames only, never the engine's pseudo-inertia or mass matrix), and
 * small measurement tools (zero crossings, plain runs from a state). */
#ifndef CD_TEST_PHYSICS_UTIL_H
#define CD_TEST_PHYSICS_UTIL_H

#include <cJSON.h>

#include "model.h"
#include "util.h"

#define PU_DEG (M_PI / 180)

/* ---- spec variants (JSON text through the spec parser) */
/* The reference crane's JSON tree (caller deletes it). */
cJSON *pu_ref_json(void);
/* The object of the chain link named name (NULL if none). */
cJSON *pu_link(cJSON *root, const char *name);
/* obj[key] = v (replaced or added). */
void pu_set_num(cJSON *obj, const char *key, double v);
void pu_set_str(cJSON *obj, const char *key, const char *v);
/* obj[key] = [v0..v(n-1)]. */
void pu_set_vec(cJSON *obj, const char *key, const double *v, int n);
/* Every drive held at its "from" value (to = from). */
void pu_hold_drives(cJSON *root);
/* Every SDE element's stiffness scaled by cs, damping set to b. */
void pu_scale_sdes(cJSON *root, double cs, double b);
/* Model from the tree (through the JSON text). */
cd_model *pu_model(const cJSON *root);
/* Model from JSON text. */
cd_model *pu_model_text(const char *json);

/* ---- independent energies. q, qd are generalised (nq) vectors. */
/* Kinetic energy sum 1/2 tr(B'_p H_p B'_p^T), H_p built here from the spec,
 * B'_p by a 5-point difference of the frames along q + s qd. */
double pu_kinetic_H(const cd_model *m, const double *q, const double *qd);
/* Kinetic energy as 1/2 m |v_c|^2 + 1/2 w.I w per body (link or load),
 * exact for orthonormal base rotations ("large" angles or rigid only). */
double pu_kinetic_classic(const cd_model *m, const double *q, const double *qd);
/* Potential of gravity: sum m g z_c over every body. */
double pu_gravity(const cd_model *m, const double *q);
/* Potential of the SDE springs and joint springs. */
double pu_springs(const cd_model *m, const double *q);
/* Rayleigh dissipation function sum 1/2 b d'^2 (SDEs and joint dampers). */
double pu_dissipation(const cd_model *m, const double *q, const double *qd);
/* Deformation of SDE element (k, axis a) at generalised q (0 if rigid). */
double pu_sde_deformation(const cd_model *m, const double *q, int k, int a);
/* Total mass (links and loads, from the spec). */
double pu_total_mass(const cd_model *m);
/* Position in {O} of the centre of mass of link p (with its loads) and the
 * link's mass with loads, computed from the spec. */
void pu_link_com_world(const cd_model *m, const double *q, int p, double r[3], double *mass);
/* Frames of all links at generalised q. */
void pu_frames(const cd_model *m, const double *q, double (*B)[12]);
/* Generalised q (nq) from a full pose (nfull). */
void pu_from_full(const cd_model *m, const double *qf, double *q);

/* ---- measurements */
/* Mean period of y(t) - y0 from its upward zero crossings (linear
 * interpolation between samples); *ncycles gets the cycles used. Returns 0
 * when fewer than two crossings. stride is the distance between successive
 * values of y in memory. */
double pu_period(const double *t, const double *y, int n, int stride, double y0, int *ncycles);
/* Independent xorshift generator in [-1, 1]. */
double pu_rand(unsigned long long *state);

#endif
