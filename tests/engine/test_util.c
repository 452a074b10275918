/* The small utilities every layer uses (cdutil.h): the byte buffer, the
 * file reader, the clock. */
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cdutil.h"
#include "test.h"

TEST(util_buf_appends_and_takes) {
  cd_buf b = {0};
  cd_buf_puts(&b, "ab");
  cd_buf_putc(&b, 'c');
  cd_buf_put(&b, "d\0e", 3); /* bytes, NUL included */
  CHECK(b.n == 6 && !memcmp(b.p, "abcd\0e", 6) && b.p[6] == 0);
  /* longer than printf's first try, and past the first 4 KiB */
  char big[1000];
  memset(big, 'x', sizeof big - 1);
  big[sizeof big - 1] = 0;
  for (int i = 0; i < 10; i++) cd_buf_printf(&b, "%d:%s;", i, big);
  const size_t want = 6 + 10 * (2 + 999 + 1);
  CHECK(b.n == want && !b.oom);
  CHECK(b.p[6] == '0' && b.p[7] == ':' && b.p[want - 1] == ';' && b.p[want] == 0);
  size_t len = 0;
  char *t = cd_buf_take(&b, &len);
  CHECK(t && len == want && strlen(t + 6) == want - 6);
  CHECK(b.p == NULL && b.n == 0 && b.cap == 0);
  free(t);
  /* an empty buffer gives "" */
  t = cd_buf_take(&b, &len);
  CHECK(t && len == 0 && t[0] == 0);
  free(t);
  /* out of memory is sticky and gives NULL */
  b.oom = 1;
  cd_buf_puts(&b, "lost");
  CHECK(b.n == 0 && cd_buf_take(&b, &len) == NULL && len == 0);
}

TEST(util_read_file_reads_whole_files) {
  struct stat st;
  CHECK(stat("data/paper-crane.json", &st) == 0);
  size_t len = 0;
  char *t = cd_read_file("data/paper-crane.json", &len);
  CHECK(t && len == (size_t)st.st_size && strlen(t) == len);
  free(t);
  CHECK(cd_read_file("data/no-such-file.json", &len) == NULL && len == 0);
  CHECK(cd_read_file("data", &len) == NULL); /* a directory cannot be read */
}

TEST(util_clock_is_monotonic) {
  const double t0 = cd_clock_s();
  double t1 = t0;
  for (int i = 0; i < 1000; i++) {
    const double t = cd_clock_s();
    CHECK(t >= t1);
    t1 = t;
  }
  CHECK(t0 > 0);
}
