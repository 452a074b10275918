/* Small dense linear algebra: Cholesky factorisation and solves, symmetric
 * eigenvalues (cyclic Jacobi) and the generalised problem K v = w M v.
 * Row-major, leading dimension lda. */
#include "model.h"

#include <math.h>
#include <string.h>

/* In-place Cholesky a = L L^T (lower triangle of a holds L). 0 ok, -1 if a
 * is not positive definite. */
int cd_chol(double *a, int n, int lda) {
  for (int j = 0; j < n; j++) {
    double d = a[lda * j + j];
    for (int k = 0; k < j; k++) d -= a[lda * j + k] * a[lda * j + k];
    if (!(d > 0)) return -1;
    d = sqrt(d);
    a[lda * j + j] = d;
    const double inv = 1 / d;
    for (int i = j + 1; i < n; i++) {
      double s = a[lda * i + j];
      for (int k = 0; k < j; k++) s -= a[lda * i + k] * a[lda * j + k];
      a[lda * i + j] = s * inv;
    }
  }
  return 0;
}

/* four doubles side by side (GCC/clang vector extension) */
typedef double v4 __attribute__((vector_size(32)));

/* y[j] = y[j] - u x[j] for j in [lo, ld) (lo, ld multiples of 4), four
 * entries side by side. */
static inline void row_sub(double *restrict y, double u, const double *restrict x, int lo, int ld) {
  for (int j = lo; j < ld; j += 4) {
    v4 yv, xv;
    memcpy(&yv, y + j, sizeof yv);
    memcpy(&xv, x + j, sizeof xv);
    yv -= u * xv;
    memcpy(y + j, &yv, sizeof yv);
  }
}

/* The inverse inv of the symmetric positive definite a (n x n, row-major,
 * leading dimension ld, a multiple of 4 >= n; the entries of a row past n
 * zero) by way of its Cholesky factor a = U^T U (U = L^T: the upper
 * triangle of a afterwards, the entries below the diagonal of a become
 * scratch) and X = U^-T = L^-1 (lower triangular, in x): inv = X^T X, the
 * entries past n of x's and inv's rows zero. Only the upper triangle of
 * a is read. Row by row, four entries side by side (from the block of
 * four that holds the diagonal), each entry by the same operations in the
 * same order as cd_chol of the lower triangle (a right-looking form: a_ij
 * less L_ik L_jk for k = 0, 1, ... as cd_chol's sum), then the forward
 * substitution L X = E (X_rc = (E_rc - sum_{k<r} L_rk X_kc) / L_rr, the
 * zeros above the diagonal of X taking part as exact zeros) and
 * inv_ij = sum_{k >= i} X_ki X_kj (whose terms with k < j are zeros; a
 * difference with -X_ki, the same rounding), so bitwise the inverse
 * the scalar forms give. 0 ok, -1 if a is not positive definite. */
static inline __attribute__((always_inline)) int
chol_inverse(double *a, int n, int ld, double *restrict x, double *restrict inv) {
  for (int k = 0; k < n; k++) {
    double *ak = a + (size_t)ld * k;
    const double p = ak[k];
    if (!(p > 0)) return -1;
    const double d = sqrt(p), s = 1 / d;
    for (int j = k & ~3; j < ld; j++) ak[j] *= s;
    ak[k] = d;
    for (int i = k + 1; i < n; i++) row_sub(a + (size_t)ld * i, ak[i], ak, i & ~3, ld);
  }
  for (int r = 0; r < n; r++) {
    double *xr = x + (size_t)ld * r;
    for (int c = 0; c < ld; c++) xr[c] = c == r;
    for (int k = 0; k < r; k++) row_sub(xr, a[(size_t)ld * k + r], x + (size_t)ld * k, 0, ld);
    const double d = a[(size_t)ld * r + r];
    for (int c = 0; c < ld; c++) xr[c] /= d;
  }
  for (int i = 0; i < n; i++) {
    double *y = inv + (size_t)ld * i;
    for (int j = 0; j < ld; j++) y[j] = 0;
    for (int k = i; k < n; k++) row_sub(y, -x[(size_t)ld * k + i], x + (size_t)ld * k, 0, ld);
  }
  return 0;
}

/* (rows of one or two blocks with their loops unrolled: the iteration
 * matrices of most cranes) */
CD_HOT int cd_chol_inverse(double *a, int n, int ld, double *x, double *inv) {
  if (ld == 4) return chol_inverse(a, n, 4, x, inv);
  if (ld == 8) return chol_inverse(a, n, 8, x, inv);
  return chol_inverse(a, n, ld, x, inv);
}

/* Solves L L^T x = b in place (b becomes x). */
void cd_chol_solve(const double *l, int n, int lda, double *b) {
  for (int i = 0; i < n; i++) {
    double s = b[i];
    for (int k = 0; k < i; k++) s -= l[lda * i + k] * b[k];
    b[i] = s / l[lda * i + i];
  }
  for (int i = n - 1; i >= 0; i--) {
    double s = b[i];
    for (int k = i + 1; k < n; k++) s -= l[lda * k + i] * b[k];
    b[i] = s / l[lda * i + i];
  }
}

/* Eigenvalues w (ascending) and eigenvectors (columns of v, n x n) of the
 * symmetric a (n x n, destroyed). 0 ok, -1 if Jacobi did not converge. */
int cd_sym_eig(double *a, int n, double *w, double *v) {
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) v[n * i + j] = i == j;
  int ok = -1;
  for (int sweep = 0; sweep < 100; sweep++) {
    double off = 0, diag = 0;
    for (int i = 0; i < n; i++) {
      diag += a[n * i + i] * a[n * i + i];
      for (int j = i + 1; j < n; j++) off += a[n * i + j] * a[n * i + j];
    }
    if (off <= 1e-30 * diag || off == 0) {
      ok = 0;
      break;
    }
    for (int p = 0; p < n; p++)
      for (int q = p + 1; q < n; q++) {
        const double apq = a[n * p + q];
        if (apq == 0) continue;
        const double theta = (a[n * q + q] - a[n * p + p]) / (2 * apq);
        const double t = (theta >= 0 ? 1 : -1) / (fabs(theta) + sqrt(theta * theta + 1));
        const double c = 1 / sqrt(t * t + 1), s = t * c;
        for (int k = 0; k < n; k++) {
          const double akp = a[n * k + p], akq = a[n * k + q];
          a[n * k + p] = c * akp - s * akq;
          a[n * k + q] = s * akp + c * akq;
        }
        for (int k = 0; k < n; k++) {
          const double apk = a[n * p + k], aqk = a[n * q + k];
          a[n * p + k] = c * apk - s * aqk;
          a[n * q + k] = s * apk + c * aqk;
        }
        for (int k = 0; k < n; k++) {
          const double vkp = v[n * k + p], vkq = v[n * k + q];
          v[n * k + p] = c * vkp - s * vkq;
          v[n * k + q] = s * vkp + c * vkq;
        }
      }
  }
  for (int i = 0; i < n; i++) w[i] = a[n * i + i];
  /* sort ascending, columns with them */
  for (int i = 0; i < n; i++) {
    int k = i;
    for (int j = i + 1; j < n; j++)
      if (w[j] < w[k]) k = j;
    if (k == i) continue;
    double t = w[i];
    w[i] = w[k], w[k] = t;
    for (int r = 0; r < n; r++) {
      t = v[n * r + i];
      v[n * r + i] = v[n * r + k], v[n * r + k] = t;
    }
  }
  return ok;
}

/* K v = w M v for symmetric K and positive definite M (n x n): w ascending,
 * v's columns M-orthonormal; work holds 3 n x n. 0 ok, -1 if M is not
 * positive definite. */
int cd_gen_eig(const double *K, const double *M, int n, double *w, double *v, double *work) {
  double *L = work, *C = work + (size_t)n * n, *Y = work + 2 * (size_t)n * n;
  memcpy(L, M, sizeof(double) * n * n);
  if (cd_chol(L, n, n) != 0) return -1;
  /* C = L^-1 K L^-T, column by column */
  for (int j = 0; j < n; j++) { /* in column j of Y: Y = L^-1 K */
    for (int i = 0; i < n; i++) Y[n * i + j] = K[n * i + j];
    for (int i = 0; i < n; i++) {
      double s = Y[n * i + j];
      for (int k = 0; k < i; k++) s -= L[n * i + k] * Y[n * k + j];
      Y[n * i + j] = s / L[n * i + i];
    }
  }
  for (int i = 0; i < n; i++) { /* in row i of C */
    double *row = C + (size_t)n * i;
    for (int j = 0; j < n; j++) row[j] = Y[n * i + j];
    for (int j = 0; j < n; j++) {
      double s = row[j];
      for (int k = 0; k < j; k++) s -= L[n * j + k] * row[k];
      row[j] = s / L[n * j + j];
    }
  }
  for (int i = 0; i < n; i++)
    for (int j = i + 1; j < n; j++)
      C[n * i + j] = C[n * j + i] = 0.5 * (C[n * i + j] + C[n * j + i]);
  if (cd_sym_eig(C, n, w, Y) != 0) return -1;
  /* v = L^-T y */
  for (int j = 0; j < n; j++) { /* in column j of v */
    for (int i = 0; i < n; i++) v[n * i + j] = Y[n * i + j];
    for (int i = n - 1; i >= 0; i--) {
      double s = v[n * i + j];
      for (int k = i + 1; k < n; k++) s -= L[n * k + i] * v[n * k + j];
      v[n * i + j] = s / L[n * i + i];
    }
  }
  return 0;
}
