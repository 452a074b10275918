/* Timestamps of a request's stages, compiled in only with -DCD_TRACE (the
 * build of bench/trace_post.sh): each stage writes one line to stderr,
 *   trace ID8 TID WHAT START END CPU_MS
 * with START and END in monotonic seconds (cd_clock_s) and the calling
 * thread's CPU milliseconds over the stage, so that a script can put every
 * worker's pictures of one POST on one time line. Without CD_TRACE the
 * macros are empty. */
#ifndef CD_TRACE_H
#define CD_TRACE_H

#ifdef CD_TRACE
#include <stdio.h>
#include <time.h>
#include <unistd.h>

#include "cranedyn.h"

/* This thread's CPU seconds. */
static inline double cd_trace_cpu(void) {
  struct timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return (double)t.tv_sec + t.tv_nsec / 1e9;
}
/* Starts stage v: its wall and CPU clocks. */
#define CD_TRACE_BEGIN(v) const double v##_w = cd_clock_s(), v##_c = cd_trace_cpu()
/* Ends stage v of the entry whose id is id, named what. */
#define CD_TRACE_END(v, id, what)                                                                  \
  fprintf(stderr, "trace %.8s %d %s %.6f %.6f %.3f\n", (id), (int)gettid(), (what), v##_w,         \
          cd_clock_s(), 1e3 * (cd_trace_cpu() - v##_c))
/* A stage from the monotonic time t0 to now, CPU not measured. */
#define CD_TRACE_SINCE(t0, id, what)                                                               \
  fprintf(stderr, "trace %.8s %d %s %.6f %.6f 0\n", (id), (int)gettid(), (what), (t0), cd_clock_s())
#else
#define CD_TRACE_BEGIN(v) ((void)0)
#define CD_TRACE_END(v, id, what) ((void)0)
#define CD_TRACE_SINCE(t0, id, what) ((void)0)
#endif

#endif
