/* Decoding a video back with libavformat/libavcodec (for the tests). */
#ifndef CD_TEST_VIDEO_DECODE_H
#define CD_TEST_VIDEO_DECODE_H

#include <stddef.h>

typedef struct {
  char codec[32];   /* decoder name: "h264", "vp9" */
  char format[64];  /* container (demuxer) names */
  char pix_fmt[32]; /* pixel format of the stream */
  int width, height;
  int fps_num, fps_den; /* the stream's average frame rate */
  int nframes;          /* frames decoded */
  unsigned char **rgb;  /* (nframes) RGB pictures, row 0 = top (malloc'd) */
} fx_video;

/* Decodes every frame of the container bytes. 0 ok. */
int fx_video_decode(const unsigned char *buf, size_t len, fx_video *v);
void fx_video_free(fx_video *v);

#endif
