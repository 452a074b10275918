/* Runner of the registered tests: name filter in argv[1]. */
#include "test.h"

#include "cdutil.h"

#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define MAX_TESTS 1024

/* LeakSanitizer suppressions of every test binary (those of the render
 * and server suites draw pictures): Mesa 22's OSMesa keeps its framebuffer
 * records in a process-wide list that OSMesaDestroyContext never frees
 * (~1 KB per context, measured), and fontconfig keeps its pattern cache
 * for the life of the process. Both are the libraries' own allocations;
 * ours are still all checked. */
const char *__lsan_default_suppressions(void);
const char *__lsan_default_suppressions(void) {
  return "leak:libOSMesa.so\nleak:libfontconfig.so\n";
}

static struct {
  const char *name, *file;
  cd_test_fn fn;
} tests[MAX_TESTS];
static int ntests;
static int current_failed;

void cd_test_register(const char *name, const char *file, cd_test_fn fn) {
  if (ntests < MAX_TESTS) {
    tests[ntests].name = name;
    tests[ntests].file = file;
    tests[ntests].fn = fn;
    ntests++;
  }
}

void cd_test_fail(const char *file, int line, const char *fmt, ...) {
  va_list ap;
  fprintf(stderr, "    %s:%d: ", file, line);
  va_start(ap, fmt);
  vfprintf(stderr, fmt, ap);
  va_end(ap);
  fputc('\n', stderr);
  current_failed++;
}

const char *cd_test_outdir(void) {
  const char *d = getenv("CD_TEST_OUT");
  if (!d) d = "build/test-out";
  mkdir("build", 0755);
  mkdir(d, 0755);
  return d;
}

int main(int argc, char **argv) {
  const char *filter = argc > 1 ? argv[1] : NULL;
  int passed = 0, failed = 0;
  for (int i = 0; i < ntests; i++) {
    if (filter && !strstr(tests[i].name, filter)) continue;
    const double t0 = cd_clock_s();
    current_failed = 0;
    tests[i].fn();
    const double ms = (cd_clock_s() - t0) * 1e3;
    printf("%s %-48s (%.0f ms)\n", current_failed ? "FAIL" : "ok  ", tests[i].name, ms);
    fflush(stdout);
    if (current_failed)
      failed++;
    else
      passed++;
  }
  printf("%d passed, %d failed\n", passed, failed);
  return failed ? 1 : 0;
}
