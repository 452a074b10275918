/* The monotonic clock (cdutil.h). */
#include <time.h>

#include "cdutil.h"

double cd_clock_s(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}
