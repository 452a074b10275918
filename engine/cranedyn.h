/* cranedyn engine: public header of the engine layer.
 *
 * Conventions: SI units and radians everywhere inside the engine (the JSON
 * reader and writer convert degrees). Matrices are row-major. Link 0 is the
 * base (the paper's link 1); links 1..nlink-1 are the chain in order.
 * No globals, no threads, no printing: one cd_model serves many threads,
 * each with its own cd_data.
 */
#ifndef CRANEDYN_H
#define CRANEDYN_H

#include <stddef.h>

#define CD_VERSION "0.1.0"

/* No size limit is compiled in: a spec's arrays, the model, the per-run
 * data and the result are sized from the spec (cd_spec_limits and the
 * service's flags set the limits a caller wants). */

/* ---------------------------------------------------------------- status */
typedef enum {
  CD_OK = 0,
  CD_EJSON, /* malformed JSON (cd_errors has line and column) */
  CD_ESPEC, /* spec broke a rule (cd_errors lists them all) */
  CD_ENOMEM,
  CD_EEQUIL,  /* static equilibrium not found or not stable */
  CD_ENOCONV, /* Newmark iteration did not converge in max_iter */
  CD_ENAN,    /* a state became non-finite */
  CD_ELIMIT,  /* a caller's limit (steps, wall time) was hit */
  CD_ECANCEL  /* the progress callback asked to stop */
} cd_status;

typedef struct {
  char path[128]; /* JSON path, e.g. "links[3].mass" */
  char rule[192]; /* the rule it broke, e.g. "must be > 0" */
} cd_error;

/* Error list owned by the caller (cd_errors_init / cd_errors_free). */
typedef struct {
  int n, cap;
  cd_error *e;
  int line, column; /* of a JSON syntax error, 1-based; 0 if none */
} cd_errors;

void cd_errors_init(cd_errors *err);
void cd_errors_free(cd_errors *err);
void cd_errors_add(cd_errors *err, const char *path, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* What went wrong in a simulation: time and coordinate where it happened. */
typedef struct {
  cd_status status;
  double t;  /* s, time of the failure */
  int coord; /* coordinate index, -1 if none */
  char message[256];
} cd_failure;

const char *cd_status_name(cd_status s);

/* ------------------------------------------------------------------ spec */
typedef enum { CD_JOINT_REVOLUTE, CD_JOINT_PRISMATIC } cd_joint_kind;
typedef enum { CD_SUPPORT_FLEXIBLE, CD_SUPPORT_RIGID } cd_support_kind;
typedef enum { CD_ANGLES_LARGE, CD_ANGLES_SMALL } cd_angles_kind;
typedef enum {
  CD_PROFILE_NONE,
  CD_PROFILE_TRAPEZOID,
  CD_PROFILE_CYCLOIDAL,
  CD_PROFILE_TABLE
} cd_profile_kind;
typedef enum { CD_INIT_EQUILIBRIUM, CD_INIT_GIVEN } cd_init_kind;
typedef enum { CD_METHOD_NEWMARK, CD_METHOD_HHT } cd_method_kind;
typedef enum { CD_SHAPE_AUTO, CD_SHAPE_BOX, CD_SHAPE_CYLINDER, CD_SHAPE_NONE } cd_shape_kind;

/* A prescribed drive profile, in SI units (rad or m, s). */
typedef struct {
  cd_profile_kind kind;
  double from, to, t0, t1, ramp; /* trapezoid / cycloidal */
  int nknots;                    /* table */
  double *kt, *kacc;             /* (nknots) s, rad/s^2 or m/s^2; owned */
  double *kx, *kv;               /* (nknots) position and rate at each knot,
                                  * made by cd_profile_prepare (else NULL:
                                  * evaluation integrates from the start) */
} cd_profile;

/* Optional drawing hints of a link (render only). */
typedef struct {
  cd_shape_kind shape;
  double size[3];  /* m; box: x y z extents, cylinder: radius, length, - */
  double color[3]; /* 0..1 */
  int has_size, has_color;
} cd_visual;

typedef struct {
  double c, b;     /* N/m, N s/m */
  double point[3]; /* m, offset from the SDE location, axes of {1} */
  int present;
  int unilateral; /* carries compression only (extension) */
} cd_sde_elem;

/* Names are malloc'd, owned by the spec (cd_spec_free), never NULL in a
 * spec that cd_spec_parse accepted, of any length. */
typedef struct {
  char *name;
  double at[3];     /* m, in frame {1} */
  cd_sde_elem e[3]; /* x, y, z elements */
} cd_sde;

typedef struct {
  char *name;
  cd_joint_kind joint;       /* chain links only */
  double a, alpha, d, theta; /* m, rad, m, rad (modified DH) */
  double mass;               /* kg */
  double com[3];             /* m, link frame */
  double inertia[6];         /* Ixx Iyy Izz Ixy Ixz Iyz, kg m^2, about com */
  int driven;
  cd_profile drive;
  double q0, qd0; /* initial joint value and rate (rad, m) */
  int has_spring;
  double spring_c, spring_b, spring_q0;
  cd_visual visual;
} cd_link_spec;

typedef struct {
  char *name;
  int link;     /* 0 = base */
  double at[3]; /* m, link frame (ignored if is_com) */
  int is_com;   /* centre of mass of the link including its loads */
} cd_point_spec;

typedef struct {
  char *name;
  int point;         /* index into points */
  double mass;       /* kg */
  double inertia[6]; /* kg m^2, about its own centre, link axes */
} cd_load_spec;

/* The arrays are malloc'd with as many entries as the counts say (sized
 * from the text by cd_spec_parse, or by cd_spec_resize), owned by the spec. */
typedef struct {
  char *name;     /* "" when the text has none */
  double gravity; /* m/s^2 */
  cd_support_kind support;
  cd_angles_kind angles;
  double base_q0[6], base_qd0[6]; /* x y z psi theta phi: m, rad; rates */
  int nlink;                      /* base + chain */
  cd_link_spec *link;             /* (nlink) */
  int nsde;
  cd_sde *sde; /* (nsde) */
  int npoint;
  cd_point_spec *point; /* (npoint) */
  int nload;
  cd_load_spec *load; /* (nload) */
  /* simulation */
  double t_end, dt, output_dt; /* s */
  cd_init_kind initial_state;
  cd_method_kind method;
  double beta, gamma, alpha; /* alpha: HHT, in [-1/3, 0] */
  double tol;
  int max_iter;
  unsigned char hash[32]; /* SHA-256 of the canonical spec text */
  char hash_hex[65];
} cd_spec;

/* Limits the caller imposes on a spec (the server sets them from flags). */
typedef struct {
  double max_steps; /* more steps than this is a spec error */
  int max_links;    /* more chain links than this is a spec error; 0 = no limit */
} cd_spec_limits;

/* The defaults: the base alone (named "base"); 0 ok, -1 out of memory
 * (then *s holds nothing to free). Free with cd_spec_free. */
int cd_spec_defaults(cd_spec *s);
/* Sets the counts to nlink, nsde, npoint, nload, keeping the entries that
 * stay and zeroing the new ones (names NULL until set); 0 ok, -1 out of
 * memory or a count below 0 (the spec is unchanged). */
int cd_spec_resize(cd_spec *s, int nlink, int nsde, int npoint, int nload);
/* Parse and validate JSON text; every rule broken goes into err.
 * Returns CD_OK, CD_EJSON or CD_ESPEC. On error *s is freed. */
cd_status cd_spec_parse(const char *json, size_t len, const cd_spec_limits *lim, cd_spec *s,
                        cd_errors *err);
void cd_spec_free(cd_spec *s);
int cd_spec_copy(cd_spec *dst, const cd_spec *src); /* deep copy, 0 ok */
const char *cd_reference_spec_json(void);           /* built-in crane */
/* Position, velocity and acceleration of a drive profile at time t. side < 0
 * takes the acceleration just before t where it jumps, side >= 0 just after. */
void cd_profile_eval(const cd_profile *p, double t, int side, double *q, double *qd, double *qdd);
/* Tabulates a table profile's integrals at its knots so that evaluation
 * takes O(log n); 0 ok, -1 out of memory. No-op for other profiles. */
int cd_profile_prepare(cd_profile *p);

/* ----------------------------------------------------------------- model */
typedef struct cd_model cd_model; /* compiled, immutable */

cd_model *cd_model_new(const cd_spec *s, cd_errors *err);
void cd_model_free(cd_model *m);
const cd_spec *cd_model_spec(const cd_model *m);
int cd_model_ncoord(const cd_model *m); /* generalised coordinates */
/* Name of coordinate i ("x".."phi" or a link name). */
const char *cd_model_coord_name(const cd_model *m, int i);
/* Full pose vector: 6 base values (fixed when rigid) then one per chain link.
 * nfull = 6 + nlink - 1. */
int cd_model_nfull(const cd_model *m);
/* Frames of all links at full pose qfull: B[p] (3x4 row-major, top rows of
 * the 4x4 homogeneous transform of link p in {O}); 0 ok, -1 out of memory
 * (they allocate their workspace). */
int cd_model_frames(const cd_model *m, const double *qfull, double (*B)[12]);
/* Position in {O} of point k at full pose qfull; 0 ok, -1 out of memory. */
int cd_model_point(const cd_model *m, const double *qfull, int k, double r[3]);
/* Centre of mass (link frame, with loads) and mass of link p. */
void cd_model_link_com(const cd_model *m, int p, double com[3], double *mass);

/* ------------------------------------------------------------------ data */
typedef struct cd_data cd_data;

cd_data *cd_data_new(const cd_model *m);
void cd_data_free(cd_data *d);

/* ---------------------------------------------------------------- result */
typedef struct {
  double peak, t; /* value with the largest |.| and its time */
} cd_peak;

typedef struct {
  double min, t_min, max, t_max;
} cd_range;

/* Peaks and ranges are taken over the output samples (the series of the
 * result), and again over every step (drive_step, sde_step). The arrays are
 * sized from the model (cd_result_init) and freed by cd_result_free. */
typedef struct {
  cd_peak *drive;              /* (ndrive) per driven link (drive order) */
  cd_range (*sde)[3];          /* (nsde) N */
  double max_tilt, t_max_tilt; /* rad, angle of base z to vertical */
  double *point_excursion;     /* (npoint) m, max |r(t) - r(0)| */
  double iter_mean;
  int iter_max;
  long steps;
  double engine_ms;
  double equilibrium_residual; /* N or N m, max |generalised force| */
  int equilibrium_iterations;
  double energy_balance_error; /* J, max |E(t) - E(0)| */
  double energy_scale;         /* J, for relative figures */
  /* The same peaks over every integration step, not only the samples:
   * what happens between two samples (a short lift-off) shows here. */
  cd_peak *drive_step;     /* (ndrive) */
  cd_range (*sde_step)[3]; /* (nsde) */
  /* Tipping (flexible support, over every step; 1 = as at rest, 0 = a
   * support has nothing left): sde_min_ratio[k] = min over t of
   * Fz_k(t) / Fz_k(0); min_load_share = the smallest of them; tipping_ratio
   * = min over t of the moment of the other supports' reactions about the
   * line through the two most loaded ones, relative to the same moment of
   * the static reactions. tipping_flag: min_load_share or tipping_ratio
   * below CD_TIPPING_WARN, or a lift-off. */
  double *sde_min_ratio, *t_sde_min_ratio; /* (nsde) */
  double min_load_share, t_min_load_share;
  double tipping_ratio, t_tipping_ratio;
  int tipping_flag;
} cd_summary;

#define CD_TIPPING_WARN 0.2
/* Events a run records when its options do not say (cd_run_opts.max_events). */
#define CD_DEFAULT_MAX_EVENTS 256

/* A unilateral element losing (lift-off) or regaining (touch-down) contact. */
typedef struct {
  double t; /* s, end of the step where it happened */
  int sde, axis;
  int liftoff; /* 1 lift-off, 0 touch-down */
} cd_event;

enum {
  CD_E_KINETIC,
  CD_E_GRAVITY,
  CD_E_SPRING,
  CD_E_DISSIPATED,
  CD_E_WORK,    /* work done by the drives */
  CD_E_BALANCE, /* kinetic + gravity + spring + dissipated - work */
  CD_NENERGY
};

typedef struct {
  int n;     /* samples */
  int nfull; /* 6 + chain links */
  int npoint, ndrive, nsde;
  double *t;       /* (n) s */
  double *q;       /* (n x nfull) m, rad */
  double *qd;      /* (n x nfull) m/s, rad/s */
  double *points;  /* (n x npoint x 3) m, {O} */
  double *P;       /* (n x ndrive) N m or N */
  double *sde;     /* (n x nsde x 3) N, c d + b d' */
  double *energy;  /* (n x CD_NENERGY) J */
  int *drive_link; /* (ndrive) link index of drive k */
  cd_summary summary;
  cd_failure failure;
  int nevent;         /* lift-off and touch-down events */
  int max_events;     /* room in event */
  cd_event *event;    /* (max_events) the first max_events of them */
  int nevent_dropped; /* those beyond */
  void *block;        /* the allocation of drive_link and the summary's arrays */
} cd_result;

/* Empties r and sizes it for ndrive drives, nsde SDEs and npoint points:
 * the summary's arrays and room for max_events events (no series; ranges
 * start empty: min +inf, max -inf). 0 ok, -1 out of memory. */
int cd_result_init(cd_result *r, int ndrive, int nsde, int npoint, int max_events);
/* Gives back the room of the events beyond nevent (max_events = nevent);
 * cd_simulate does it when the run ends, never during it. */
void cd_result_trim_events(cd_result *r);
void cd_result_free(cd_result *r);
/* Frees only the time series (n becomes 0): the summary and counts stay. */
void cd_result_free_series(cd_result *r);

/* Caller's hooks for one run. */
typedef struct {
  /* Called now and then with the fraction done; a non-zero return stops the
   * run with CD_ECANCEL. May be NULL. */
  int (*progress)(void *ctx, double fraction);
  void *ctx;
  double max_wall_s; /* 0 = no limit; CD_ELIMIT when exceeded */
  int max_events;    /* lift-off/touch-down events kept; 0 = CD_DEFAULT_MAX_EVENTS */
} cd_run_opts;

/* Equilibrium (or the given state), then integration to t_end, sampling the
 * result. r is filled even on failure up to the last good sample. */
cd_status cd_simulate(const cd_model *m, cd_data *d, cd_result *r, const cd_run_opts *opt);

/* Natural frequencies of the free coordinates, linearised at the initial
 * static equilibrium with the drives locked: K v = w^2 A v. nfree values
 * ascending into freq_hz (cd_model_ncoord values of room: cd_mode_set_alloc);
 * shapes (nfree x nfree, column k = mode k, largest entry 1) and coord
 * (coordinate index of each row) may be NULL. */
cd_status cd_modes(const cd_model *m, cd_data *d, int *nfree, double *freq_hz, double *shapes,
                   int *coord, cd_failure *fail);

/* Room for cd_modes of a model, sized from it (nq = cd_model_ncoord), and
 * a full pose vector for a mode shape (cd_render_mode_shape_full). */
typedef struct {
  int nfree;
  double *freq_hz; /* (nq) */
  double *shapes;  /* (nq x nq) */
  int *coord;      /* (nq) */
  double *full;    /* (nfull) */
} cd_mode_set;
/* 0 ok (all zero), -1 out of memory (then nothing is left to free). */
int cd_mode_set_alloc(const cd_model *m, cd_mode_set *ms);
void cd_mode_set_free(cd_mode_set *ms);
/* cd_modes into ms. */
cd_status cd_modes_into(const cd_model *m, cd_data *d, cd_mode_set *ms, cd_failure *fail);

/* ---------------------------------------------------------------- study */
/* A study: a base spec and the parameters to vary (see docs/studies.md).
 * Parsing expands it into the full spec text of every variant and of every
 * variant's rigid-support twin (the reference for the deviations). */
enum { CD_MAX_VARIANTS = 10000 };

typedef struct {
  char label[256];    /* "z.c=5e+05, point=P2" */
  char *spec_json;    /* the variant's whole spec (malloc'd) */
  char *changes_json; /* {"path": value, ...} (malloc'd) */
  int twin;           /* index into twin_json, -1 if the variant is rigid */
} cd_variant;

typedef struct {
  char *name; /* malloc'd */
  int nvariant;
  cd_variant *v;
  int ntwin;
  char **twin_json; /* rigid-support twins, each spec once */
} cd_study;

/* 0 ok; CD_EJSON / CD_ESPEC with every error in err (variants are checked
 * with cd_spec_parse under lim, paths prefixed "variants[i]"). */
cd_status cd_study_parse(const char *json, size_t len, const cd_spec_limits *lim, cd_study *st,
                         cd_errors *err);
void cd_study_free(cd_study *st);
/* Built-in studies: "rigid-vs-flexible" (the paper's table 3) and
 * "stiffness-by-fixing-point" (table 4); NULL if unknown. */
const char *cd_study_builtin_json(const char *name);
const char *const *cd_study_builtin_names(int *n);

/* Largest distance between the tracked points of two runs of the same
 * sampling, per point (npoint values) and overall (returned); -1 if the
 * runs do not share their samples. */
double cd_result_deviation(const cd_result *a, const cd_result *b, double *per_point);

/* One finished run of a study. A run kept by cd_study_runs may have given
 * up its model and series (m NULL, r->n 0): then summary_json, hash_hex
 * and the deviation fields say what the model and series would. */
typedef struct {
  const cd_model *m;  /* NULL if the spec did not compile (or not kept) */
  const cd_result *r; /* NULL if not run */
  cd_status status;
  const char *message;
  const char *summary_json;      /* the result without series, or NULL: from m and r */
  const char *hash_hex;          /* the spec's SHA-256, or NULL: from m */
  const char *deviation_json;    /* {"P1": d, ..., "max": d}, or NULL: from the series */
  double deviation;              /* its "max" when deviation_json is set */
  const double *deviation_point; /* (npoint) its points when deviation_json is set */
} cd_study_item;

/* One run of a study, owned by its caller: the model and result of item
 * (which points into them and into message). */
typedef struct {
  cd_model *m; /* NULL if the spec did not compile */
  cd_result r;
  cd_study_item item;
  char message[400];
} cd_study_run;

/* Compiles and runs run i of st (0..nvariant-1 the variants, then the
 * twins) into *run (any contents are overwritten, none freed); o may be
 * NULL. item.status is CD_OK or why it did not run: the spec's status
 * (CD_ESPEC also when its model does not compile) with the first error as
 * "path: rule" in the message, CD_ENOMEM, or cd_simulate's status with its
 * failure message. Thread-safe for distinct runs. */
void cd_study_run_item(const cd_study *st, int i, const cd_run_opts *o, cd_study_run *run);
/* The same of a run's spec text (a variant's or twin's, as cd_study_parse
 * expanded it), for a run taken from a shared queue without its study. */
void cd_study_run_spec(const char *json, const cd_run_opts *o, cd_study_run *run);
/* Frees the model and result of a run. */
void cd_study_run_free(cd_study_run *run);

/* A study run in bounded memory: each variant's deviation from its rigid
 * twin is computed as soon as both have run, then its series and model are
 * dropped; only the first keep_series variants that ran keep theirs (for
 * overlaid charts). Runs are started in the order cd_study_runs_order
 * gives (each twin just before its variants), from any number of threads.
 * Memory: about 7 KB a run for the reference crane (its summary text and
 * result struct, sized from the model) plus keep_series + (threads + 1) x 2
 * whole runs; the study itself holds each variant's spec text (~3 KB). */
typedef struct cd_study_runs cd_study_runs;
cd_study_runs *cd_study_runs_new(const cd_study *st, int keep_series, const cd_run_opts *o);
void cd_study_runs_free(cd_study_runs *rs);
/* Bytes of the series the runs hold now (those not yet dropped: kept for
 * the charts, or waiting for their twin); thread-safe. */
size_t cd_study_runs_held_bytes(cd_study_runs *rs);
/* Number of runs (variants, then twins) and the k-th to start. */
int cd_study_runs_count(const cd_study_runs *rs);
int cd_study_runs_order(const cd_study_runs *rs, int k);
/* Compiles and runs run i, then reduces it; thread-safe for distinct i.
 * Returns its status. */
cd_status cd_study_runs_run(cd_study_runs *rs, int i);
/* The same with its own run options (NULL: those of cd_study_runs_new). */
cd_status cd_study_runs_run_with(cd_study_runs *rs, int i, const cd_run_opts *o);
/* Ends run i unrun with status and message (e.g. a limit said no); the
 * same bookkeeping as a run that failed. Returns status. */
cd_status cd_study_runs_skip(cd_study_runs *rs, int i, cd_status status, const char *message);
/* The items of every run (variants, then twins) once all have run. */
const cd_study_item *cd_study_runs_items(cd_study_runs *rs);
/* The "deviation_from_rigid" member text {"P1": d, ..., "max": all} of
 * per (npoint values, named after s's points); malloc'd or NULL. */
char *cd_study_deviation_json(const cd_spec *s, const double *per, int npoint, double all);
/* The comparison (cd_study_json of the items), after which the items no
 * longer hold their summary texts (they are in it); malloc'd or NULL. */
char *cd_study_runs_json(cd_study_runs *rs, size_t *len);
/* Run i's whole result JSON with series (run again if its series were
 * dropped); malloc'd, NULL if it did not run or out of memory. */
char *cd_study_runs_result_json(const cd_study_runs *rs, int i, size_t *len);

/* The comparison: per variant its label, changes, status, summary and the
 * deviation of its points from its rigid twin. malloc'd JSON or NULL. */
char *cd_study_json(const cd_study *st, const cd_study_item *items, const cd_study_item *twins,
                    size_t *len);
/* The same text handed to out piece by piece (one run's part at a time, so
 * that a large study's comparison is never whole in memory); 0 ok, -1 out
 * of memory or out returned non-zero. */
int cd_study_write(const cd_study *st, const cd_study_item *items, const cd_study_item *twins,
                   int (*out)(void *ctx, const char *p, size_t n), void *ctx);

/* ------------------------------------------------------------- output */
typedef struct {
  int indent;      /* pretty-print (0 = compact) */
  int with_series; /* include the time series (else summary only) */
} cd_json_opts;

/* Result as JSON (the contract's fields plus summary, energies, meta).
 * Returns malloc'd text, or NULL. */
char *cd_result_json(const cd_model *m, const cd_result *r, const cd_json_opts *o, size_t *len);
/* Time series as CSV. Returns malloc'd text, or NULL. */
char *cd_result_csv(const cd_model *m, const cd_result *r, size_t *len);
/* The same CSV made from the result's JSON (cd_result_json of m's run with
 * its series, compact or pretty): the same bytes as cd_result_csv of the
 * run, each cell the JSON's number text (null: empty), so a stored result
 * needs no run again and no stored CSV. NULL if the JSON's series are not
 * of m's shape, or out of memory. */
char *cd_result_csv_of_json(const cd_model *m, const char *json, size_t json_len, size_t *len);
/* The build the engine was made from (git describe), as meta.build. */
const char *cd_engine_build(void);

#endif
