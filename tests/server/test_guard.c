/* The connection guard's client key (IPv4 whole, IPv6 by /64, IPv4 mapped
 * into IPv6 as IPv4) and the result-size estimate the byte limit uses. */
#include <arpa/inet.h>
#include <netinet/in.h>
#include <string.h>

#include "http_internal.h"
#include "test.h"

static void key6(const char *text, unsigned char key[17]) {
  struct sockaddr_in6 a;
  memset(&a, 0, sizeof a);
  a.sin6_family = AF_INET6;
  inet_pton(AF_INET6, text, &a.sin6_addr);
  cd_guard_client_key((const struct sockaddr *)&a, key);
}

static void key4(const char *text, unsigned char key[17]) {
  struct sockaddr_in a;
  memset(&a, 0, sizeof a);
  a.sin_family = AF_INET;
  inet_pton(AF_INET, text, &a.sin_addr);
  cd_guard_client_key((const struct sockaddr *)&a, key);
}

TEST(guard_client_key_ipv6_by_prefix) {
  unsigned char a[17], b[17], c[17], d[17], e[17];
  key6("2001:db8:1:2::1", a);
  key6("2001:db8:1:2:ffff:ffff:ffff:ffff", b); /* same /64 */
  key6("2001:db8:1:3::1", c);                  /* the next /64 */
  CHECK(memcmp(a, b, 17) == 0);
  CHECK(memcmp(a, c, 17) != 0);
  key4("192.0.2.7", d);
  key6("::ffff:192.0.2.7", e); /* the same client over an IPv6 socket */
  CHECK(memcmp(d, e, 17) == 0);
  key4("192.0.2.8", e);
  CHECK(memcmp(d, e, 17) != 0);
}

TEST(result_estimate_scales_with_samples) {
  cd_spec s;
  cd_errors err;
  cd_errors_init(&err);
  const char *ref = cd_reference_spec_json();
  CHECK(cd_spec_parse(ref, strlen(ref), NULL, &s, &err) == CD_OK);
  const double e1 = cd_result_estimate(&s), s1 = cd_result_series_bytes(&s);
  /* the series are 8 of the 8 + 2 x 27 bytes a value (values, JSON, CSV) */
  CHECK_NEAR(s1 / e1, 8.0 / 62.0, 1e-12);
  /* the reference run (1,201 samples) fits the default 64 MiB */
  CHECK(e1 < 64.0 * 1024 * 1024);
  const double t_end = s.t_end, out = s.output_dt;
  s.t_end = 1000.0;
  s.output_dt = 0.001; /* the 10^6-sample spec of issue 13 */
  const double e2 = cd_result_estimate(&s);
  CHECK(e2 > 64.0 * 1024 * 1024);
  /* samples are t_end / output_dt + 1 (or + 2 when t_end is off the grid) */
  CHECK_NEAR(e2 / e1, (1000.0 / 0.001 + 2) / (t_end / out + 2), 1e-9);
  cd_spec_free(&s);
  cd_errors_free(&err);
}
