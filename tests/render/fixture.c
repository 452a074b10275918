/* Fixtures of the render tests; see fixture.h. */
#include "render/fixture.h"

#include <math.h>
#include <png.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"

/* Parses data/paper-crane.json. */
int fx_reference_spec(cd_spec *s) {
  size_t len;
  char *json = cd_read_file("data/paper-crane.json", &len);
  if (!json) return -1;
  cd_errors err;
  cd_errors_init(&err);
  cd_status st = cd_spec_parse(json, len, NULL, s, &err);
  for (int i = 0; i < err.n; i++)
    fprintf(stderr, "    spec: %s: %s\n", err.e[i].path, err.e[i].rule);
  cd_errors_free(&err);
  free(json);
  return st == CD_OK ? 0 : -1;
}

static fx_run runs[2];
static int run_ok[2];
static pthread_once_t once = PTHREAD_ONCE_INIT;

/* Simulates the reference crane, flexible and rigid (once). */
static void simulate_all(void) {
  for (int k = 0; k < 2; k++) {
    cd_spec s;
    if (fx_reference_spec(&s)) continue;
    if (k == 1) {
      s.support = CD_SUPPORT_RIGID;
      free(s.name);
      s.name = strdup("Grab crane on rigid supports (reference)");
    }
    runs[k].m = cd_model_new(&s, NULL);
    cd_spec_free(&s);
    if (!runs[k].m) continue;
    cd_data *d = cd_data_new(runs[k].m);
    cd_status st = cd_simulate(runs[k].m, d, &runs[k].res, NULL);
    cd_data_free(d);
    run_ok[k] = st == CD_OK;
    if (!run_ok[k]) fprintf(stderr, "    simulate: %s\n", runs[k].res.failure.message);
  }
}

/* The flexible reference run (simulated once). */
const fx_run *fx_reference_run(void) {
  pthread_once(&once, simulate_all);
  return run_ok[0] ? &runs[0] : NULL;
}

/* The same crane on rigid supports (simulated once). */
const fx_run *fx_rigid_run(void) {
  pthread_once(&once, simulate_all);
  return run_ok[1] ? &runs[1] : NULL;
}

/* Frees the runs at exit so that leak checks stay quiet. */
__attribute__((destructor)) static void free_runs(void) {
  for (int k = 0; k < 2; k++) {
    if (runs[k].m) {
      cd_result_free(&runs[k].res);
      cd_model_free(runs[k].m);
    }
  }
}

/* C = A * B for 4x4 row-major. */
static void mul4(const double A[16], const double B[16], double C[16]) {
  for (int i = 0; i < 4; i++)
    for (int j = 0; j < 4; j++) {
      double s = 0;
      for (int k = 0; k < 4; k++) s += A[4 * i + k] * B[4 * k + j];
      C[4 * i + j] = s;
    }
}

/* Frames of every link at full pose q: eq. 5.1 for the base, eq. 5.3 down the chain. */
void fx_frames(const void *ctx, const double *q, double (*B)[12]) {
  const cd_spec *s = ctx;
  double cps = cos(q[3]), sps = sin(q[3]), cth = cos(q[4]), sth = sin(q[4]), cph = cos(q[5]),
         sph = sin(q[5]);
  /* R = Rz(psi) Ry(theta) Rx(phi) (spec: "large angles") */
  double T[16] = {cps * cth,
                  cps * sth * sph - sps * cph,
                  cps * sth * cph + sps * sph,
                  q[0],
                  sps * cth,
                  sps * sth * sph + cps * cph,
                  sps * sth * cph - cps * sph,
                  q[1],
                  -sth,
                  cth * sph,
                  cth * cph,
                  q[2],
                  0,
                  0,
                  0,
                  1};
  memcpy(B[0], T, sizeof(double) * 12);
  for (int p = 1; p < s->nlink; p++) {
    const cd_link_spec *l = &s->link[p];
    double th = l->theta, d = l->d, v = q[6 + p - 1];
    if (l->joint == CD_JOINT_REVOLUTE)
      th += v;
    else
      d += v;
    double ca = cos(l->alpha), sa = sin(l->alpha), ct = cos(th), st = sin(th);
    /* RotX(alpha) TransX(a) RotZ(theta) TransZ(d), multiplied out */
    double L[16] = {ct,      -st,     0,  l->a,   ca * st, ca * ct, -sa, -sa * d,
                    sa * st, sa * ct, ca, ca * d, 0,       0,       0,   1};
    double N[16];
    mul4(T, L, N);
    memcpy(T, N, sizeof T);
    memcpy(B[p], T, sizeof(double) * 12);
  }
}

/* PNG bytes to RGB with libpng's simplified API. */
int fx_png_decode(const unsigned char *png, size_t len, unsigned char **rgb, int *w, int *h) {
  png_image im;
  memset(&im, 0, sizeof im);
  im.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_memory(&im, png, len)) return -1;
  im.format = PNG_FORMAT_RGB;
  *rgb = malloc(PNG_IMAGE_SIZE(im));
  if (!*rgb) {
    png_image_free(&im);
    return -1;
  }
  if (!png_image_finish_read(&im, NULL, *rgb, 0, NULL)) {
    free(*rgb);
    *rgb = NULL;
    return -1;
  }
  *w = (int)im.width;
  *h = (int)im.height;
  return 0;
}

/* Writes a test output file (best effort). */
void fx_write(const char *name, const unsigned char *p, size_t n) {
  char path[512];
  snprintf(path, sizeof path, "%s/%s", cd_test_outdir(), name);
  FILE *f = fopen(path, "wb");
  if (!f) return;
  fwrite(p, 1, n, f);
  fclose(f);
}
