/* The video encoder of the service build that valgrind runs
 * (build/tests/crane-server-memcheck): no libav. Debian 12's libavcodec
 * pulls libjxl and libhwy, whose start-up code (hwy's timer probe) is an
 * instruction valgrind 3.19 cannot run (SIGILL before main), so the
 * memcheck of the service links this file instead of render/video.c and
 * every video request fails cleanly; the video path itself is checked by
 * the ASan+UBSan build (tests/render/test_video.c, server_media). */
#include "render_int.h"

cd_video *cd_video_open(int webm, int w, int h, int fps, int threads) {
  (void)webm, (void)w, (void)h, (void)fps, (void)threads;
  return NULL;
}

int cd_video_frame(cd_video *v, const unsigned char *bgrx, int stride) {
  (void)v, (void)bgrx, (void)stride;
  return -1;
}

int cd_video_finish(cd_video *v, unsigned char **out, size_t *len) {
  (void)v;
  *out = NULL;
  *len = 0;
  return -1;
}

void cd_video_abort(cd_video *v) { (void)v; }
