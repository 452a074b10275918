/* The number writer: every double it prints reads back with the same bits,
 * and no shorter decimal does. */
#include "numfmt.h"
#include "test.h"

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <stdio.h>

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

/* 1 if s (a writer's or printf's text) reads back as x. */
static int reads_as(const char *s, double x) {
  char *end;
  double y = strtod(s, &end);
  return !*end && memcmp(&x, &y, sizeof x) == 0;
}

/* The significant digits of a decimal text, without sign, point, leading
 * zeros or exponent ("0.0125" -> "125", "1.5e300" -> "15"). */
static void significant(const char *s, char *dig) {
  int n = 0, lead = 1;
  for (; *s && *s != 'e'; s++) {
    if (*s < '0' || *s > '9') continue;
    if (lead && *s == '0') continue;
    lead = 0;
    dig[n++] = *s;
  }
  while (n > 1 && dig[n - 1] == '0') n--;
  dig[n] = 0;
}

/* 1 if no decimal with fewer significant digits than the writer's text of x
 * reads back as x, and the text is the nearest decimal of its length when
 * printf's correctly rounded one reads back. A shorter decimal in the
 * rounding interval would bring the one rounded down or up to that length
 * into it (the interval holds x), so those two are all there is to try. */
static int is_shortest(double x) {
  char ours[CD_FMT_MAX + 1], dig[32], p[64];
  int n = cd_fmt_double(ours, x);
  ours[n] = 0;
  significant(ours, dig);
  int nd = (int)strlen(dig);
  if (!strcmp(dig, "")) return 1; /* zero */
  if (nd > 1) {
    /* printf's nd-1 digits, and one unit of the last digit below and above */
    snprintf(p, sizeof p, "%.*e", nd - 2, fabs(x));
    char *e = strchr(p, 'e');
    int ex = atoi(e + 1);
    char m[32];
    significant(p, m);
    while ((int)strlen(m) < nd - 1) strcat(m, "0");
    unsigned long long M = strtoull(m, NULL, 10);
    for (int dm = -1; dm <= 1; dm++) {
      char t[64];
      snprintf(t, sizeof t, "%s%llue%d", x < 0 ? "-" : "", M + (unsigned long long)dm,
               ex - (nd - 2));
      if (M + (unsigned long long)dm > 0 && reads_as(t, x)) {
        cd_test_fail(__FILE__, __LINE__, "%a printed as \"%s\" but \"%s\" reads back too", x, ours,
                     t);
        return 0;
      }
    }
  }
  snprintf(p, sizeof p, "%.*e", nd - 1, x);
  if (reads_as(p, x)) {
    char nearest[64]; /* compare the nearest's digits with ours */
    significant(p, nearest);
    if (strcmp(dig, nearest)) {
      cd_test_fail(__FILE__, __LINE__, "%a printed as \"%s\", nearer is \"%s\"", x, ours, p);
      return 0;
    }
  }
  return 1;
}

/* No shorter decimal reads back, on random bit patterns and on the edges. */
TEST(numfmt_shortest) {
  uint64_t s = 0x2545f4914f6cdd1dULL;
  long n = getenv("CD_SANITIZED") ? 20000 : 300000, bad = 0;
  for (long i = 0; i < n && bad < 5; i++) {
    uint64_t b = next_u64(&s);
    double x;
    memcpy(&x, &b, sizeof x);
    if (!isfinite(x)) continue;
    if (!is_shortest(x)) bad++;
  }
  for (long i = 0; i < n && bad < 5; i++) { /* short decimals, as specs hold */
    double x = (double)(next_u64(&s) % 100000) / pow(10, (int)(next_u64(&s) % 8));
    if (!is_shortest(x)) bad++;
  }
  for (int e = -1074; e <= 1023 && bad < 5; e++) {
    double x = ldexp(1.0, e);
    if (!is_shortest(x) || !is_shortest(nextafter(x, 0)) || !is_shortest(nextafter(x, INFINITY)))
      bad++;
  }
  CHECK(bad == 0);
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
           {0.1, "0.1"},
           {0.03, "0.03"},
           {0.1 + 0.2, "0.30000000000000004"},
           {3 * 0.01, "0.03"},
           {1.5e300, "1.5e300"},
           {-0x1p-40, "-9.094947017729282e-13"},
           {12.25, "12.25"},
           {1e20, "1e20"},
           {1e23, "1e23"},
           {5e-324, "5e-324"},
           {1e-323, "1e-323"},
           {2.2250738585072014e-308, "2.2250738585072014e-308"},
           {1.7976931348623157e308, "1.7976931348623157e308"},
           {-1.7976931348623157e308, "-1.7976931348623157e308"},
           {4.35, "4.35"},
           {9.81, "9.81"},
           {1e16 + 2, "10000000000000002"},
           {9007199254740993.0, "9007199254740992"},
           {0x1p53 + 2, "9007199254740994"},
           {0.000125, "0.000125"},
           {1.25e-6, "1.25e-6"},
           {0x1p55, "36028797018963970"},
           {0x1p60, "1.152921504606847e18"},
           {123.456, "123.456"}};
  for (size_t i = 0; i < sizeof c / sizeof c[0]; i++) {
    int n = cd_fmt_double(b, c[i].x);
    b[n] = 0;
    CHECK_MSG(!strcmp(b, c[i].s), "%a: \"%s\", wanted \"%s\"", c[i].x, b, c[i].s);
  }
}

/* The double nearest to a short decimal prints as that decimal: times on a
 * millisecond grid i / 1000 print as "0.03", "1.5", "12". */
TEST(numfmt_short_decimals) {
  char b[CD_FMT_MAX + 1], want[32];
  int bad = 0;
  for (int i = 0; i <= 120000 && bad < 5; i++) {
    int n = cd_fmt_double(b, i / 1000.0);
    b[n] = 0;
    int w = snprintf(want, sizeof want, "%d.%03d", i / 1000, i % 1000);
    while (want[w - 1] == '0') want[--w] = 0;
    if (want[w - 1] == '.') want[--w] = 0;
    if (strcmp(b, want)) {
      cd_test_fail(__FILE__, __LINE__, "%d / 1000 printed as \"%s\", wanted \"%s\"", i, b, want);
      bad++;
    }
  }
  CHECK(bad == 0);
}
