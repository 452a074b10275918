/* The number writer: every double it prints reads back with the same bits. */
#include "numfmt.h"
#include "test.h"

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* xorshift64*: reproducible bit patterns. */
static uint64_t next_u64(uint64_t *s) {
  *s ^= *s >> 12;
  *s ^= *s << 25;
  *s ^= *s >> 27;
  return *s * 2685821657736338717ULL;
}

/* 1 if x prints and parses back to the same bits; reports the first miss. */
static int roundtrips(double x) {
  char buf[CD_FMT_MAX + 1];
  int n = cd_fmt_double(buf, x);
  if (n <= 0 || n > CD_FMT_MAX) {
    cd_test_fail(__FILE__, __LINE__, "length %d for %a", n, x);
    return 0;
  }
  buf[n] = 0;
  char *end;
  double y = strtod(buf, &end);
  if (*end || memcmp(&x, &y, sizeof x) != 0) {
    cd_test_fail(__FILE__, __LINE__, "%a printed as \"%s\" reads %a", x, buf, y);
    return 0;
  }
  return 1;
}

/* Random doubles from raw bits: every exponent, subnormals included. */
TEST(numfmt_random_bits_roundtrip) {
  uint64_t s = 0x9e3779b97f4a7c15ULL;
  long n = getenv("CD_SANITIZED") ? 200000 : 3000000, bad = 0;
  for (long i = 0; i < n && bad < 5; i++) {
    uint64_t b = next_u64(&s);
    double x;
    memcpy(&x, &b, sizeof x);
    if (!isfinite(x)) continue;
    if (!roundtrips(x)) bad++;
  }
  CHECK(bad == 0);
}

/* Values of the size a result holds: uniform in a few decades. */
TEST(numfmt_random_result_like_roundtrip) {
  uint64_t s = 12345;
  long bad = 0;
  for (long i = 0; i < 1000000 && bad < 5; i++) {
    double u = (double)(next_u64(&s) >> 11) / 9007199254740992.0;
    double x = (u - 0.5) * pow(10, (int)(next_u64(&s) % 14) - 6);
    if (!roundtrips(x)) bad++;
  }
  CHECK(bad == 0);
}

TEST(numfmt_edges_roundtrip) {
  const double v[] = {0.0,
                      -0.0,
                      1,
                      -1,
                      0.1,
                      0.2,
                      0.3,
                      1.0 / 3,
                      2.0 / 3,
                      1e-5,
                      1.5e-5,
                      1e-6,
                      123456789012345678.0,
                      9007199254740991.0,
                      9007199254740992.0,
                      9007199254740993.0,
                      1e16,
                      1e17,
                      1e21,
                      1e22,
                      1e23,
                      5e-324,
                      1e-323,
                      2.2250738585072009e-308,
                      2.2250738585072014e-308,
                      DBL_MAX,
                      -DBL_MAX,
                      DBL_EPSILON,
                      4.35,
                      0.01,
                      12.0,
                      1e308,
                      1.7976931348623157e308,
                      9.81,
                      180.0 / 3.14159265358979323846};
  for (size_t i = 0; i < sizeof v / sizeof v[0]; i++) CHECK(roundtrips(v[i]));
  /* every power of two and its neighbours, every power of ten */
  for (int e = -1074; e <= 1023; e++) {
    double x = ldexp(1.0, e);
    CHECK(roundtrips(x));
    CHECK(roundtrips(nextafter(x, 0)));
    CHECK(roundtrips(nextafter(x, INFINITY)));
  }
  for (int e = -323; e <= 308; e++) {
    double x = strtod("1e0", NULL) * pow(10, e);
    if (x == 0 || !isfinite(x)) continue;
    CHECK(roundtrips(x));
    CHECK(roundtrips(nextafter(x, 0)));
    CHECK(roundtrips(nextafter(x, INFINITY)));
  }
}

TEST(numfmt_text_shape) {
  char b[CD_FMT_MAX + 1];
  struct {
    double x;
    const char *s;
  } c[] = {{0.0, "0"},
           {-0.0, "-0"},
           {42, "42"},
           {-7, "-7"},
           {0.5, "0.5"},
           {0.1, "0.10000000000000001"},
           {1.5e300, "1.5000000000000001e300"},
           {-0x1p-40, "-9.0949470177292824e-13"},
           {12.25, "12.25"},
           {1e20, "1e20"},
           {1e16 + 2, "10000000000000002"},
           {0.000125, "0.000125"},
           {0x1p55, "36028797018963968"},
           {123.456, "123.456"}};
  for (size_t i = 0; i < sizeof c / sizeof c[0]; i++) {
    int n = cd_fmt_double(b, c[i].x);
    b[n] = 0;
    CHECK_MSG(!strcmp(b, c[i].s), "%a: \"%s\", wanted \"%s\"", c[i].x, b, c[i].s);
  }
}
