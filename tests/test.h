/* Tiny test framework: TEST(name) { CHECK(...); CHECK_NEAR(a, b, tol); }
 * Tests register themselves; tests/test_main.c runs those whose name
 * contains argv[1] and prints "N passed, N failed" as its last line. */
#ifndef CD_TEST_H
#define CD_TEST_H

#include <math.h>
#include <stdio.h>

/* Room on the stack for the arrays of the tests' own cranes (at most 65
 * links, 16 SDEs, 64 points and loads). The engine has no such bound: the
 * tests of long chains and of many parts size theirs from the model. */
enum {
  T_MAX_LINKS = 128,
  T_MAX_COORDS = 6 + T_MAX_LINKS,
  T_MAX_SDES = 16,
  T_MAX_POINTS = 64,
  T_MAX_LOADS = 64
};

typedef void (*cd_test_fn)(void);
void cd_test_register(const char *name, const char *file, cd_test_fn fn);
void cd_test_fail(const char *file, int line, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* Directory for files a test writes (build/test-out). */
const char *cd_test_outdir(void);

#define TEST(name)                                                                                 \
  static void test_##name(void);                                                                   \
  __attribute__((constructor)) static void register_##name(void) {                                 \
    cd_test_register(#name, __FILE__, test_##name);                                                \
  }                                                                                                \
  static void test_##name(void)

#define CHECK(cond)                                                                                \
  do {                                                                                             \
    if (!(cond)) cd_test_fail(__FILE__, __LINE__, "CHECK(%s)", #cond);                             \
  } while (0)

#define CHECK_NEAR(a, b, tol)                                                                      \
  do {                                                                                             \
    double a_ = (a), b_ = (b), t_ = (tol);                                                         \
    if (!(fabs(a_ - b_) <= t_))                                                                    \
      cd_test_fail(__FILE__, __LINE__, "%s = %.12g, %s = %.12g, |diff| %.3g > %.3g", #a, a_, #b,   \
                   b_, fabs(a_ - b_), t_);                                                         \
  } while (0)

#define CHECK_MSG(cond, ...)                                                                       \
  do {                                                                                             \
    if (!(cond)) cd_test_fail(__FILE__, __LINE__, __VA_ARGS__);                                    \
  } while (0)

#endif
