/* Decodes a video from memory with libavformat (custom read/seek I/O),
 * libavcodec and libswscale, to RGB pictures. */
#include "render/video_decode.h"

#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/pixdesc.h>
#include <libswscale/swscale.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
  const unsigned char *p;
  size_t len, pos;
} membuf;

static int mem_read(void *o, uint8_t *buf, int n) {
  membuf *m = o;
  size_t left = m->len - m->pos;
  if (left == 0) return AVERROR_EOF;
  if ((size_t)n > left) n = (int)left;
  memcpy(buf, m->p + m->pos, (size_t)n);
  m->pos += (size_t)n;
  return n;
}

static int64_t mem_seek(void *o, int64_t off, int whence) {
  membuf *m = o;
  if (whence == AVSEEK_SIZE) return (int64_t)m->len;
  int64_t base = whence == SEEK_CUR ? (int64_t)m->pos : whence == SEEK_END ? (int64_t)m->len : 0;
  int64_t to = base + off;
  if (to < 0 || to > (int64_t)m->len) return -1;
  m->pos = (size_t)to;
  return to;
}

/* Appends a converted frame. */
static int keep(fx_video *v, AVFrame *fr, struct SwsContext **sws) {
  *sws = sws_getCachedContext(*sws, fr->width, fr->height, fr->format, fr->width, fr->height,
                              AV_PIX_FMT_RGB24, SWS_BILINEAR, NULL, NULL, NULL);
  unsigned char *rgb = malloc((size_t)fr->width * fr->height * 3);
  unsigned char **list = realloc(v->rgb, sizeof *list * (size_t)(v->nframes + 1));
  if (!*sws || !rgb || !list) {
    free(rgb);
    if (list) v->rgb = list;
    return -1;
  }
  v->rgb = list;
  uint8_t *dst[1] = {rgb};
  int dst_stride[1] = {fr->width * 3};
  sws_scale(*sws, (const uint8_t *const *)fr->data, fr->linesize, 0, fr->height, dst, dst_stride);
  v->rgb[v->nframes++] = rgb;
  return 0;
}

int fx_video_decode(const unsigned char *buf, size_t len, fx_video *v) {
  memset(v, 0, sizeof *v);
  membuf m = {buf, len, 0};
  int rc = -1;
  AVFormatContext *fc = avformat_alloc_context();
  unsigned char *iobuf = av_malloc(65536);
  AVIOContext *io =
      iobuf ? avio_alloc_context(iobuf, 65536, 0, &m, mem_read, NULL, mem_seek) : NULL;
  AVCodecContext *cc = NULL;
  AVPacket *pkt = av_packet_alloc();
  AVFrame *fr = av_frame_alloc();
  struct SwsContext *sws = NULL;
  if (!fc || !io || !pkt || !fr) goto out;
  fc->pb = io;
  if (avformat_open_input(&fc, NULL, NULL, NULL) < 0) {
    fc = NULL;
    goto out;
  }
  if (avformat_find_stream_info(fc, NULL) < 0) goto out;
  int si = av_find_best_stream(fc, AVMEDIA_TYPE_VIDEO, -1, -1, NULL, 0);
  if (si < 0) goto out;
  AVStream *st = fc->streams[si];
  const AVCodec *dec = avcodec_find_decoder(st->codecpar->codec_id);
  if (!dec) goto out;
  snprintf(v->codec, sizeof v->codec, "%s", dec->name);
  snprintf(v->format, sizeof v->format, "%s", fc->iformat->name);
  const char *pf = av_get_pix_fmt_name(st->codecpar->format);
  snprintf(v->pix_fmt, sizeof v->pix_fmt, "%s", pf ? pf : "?");
  v->width = st->codecpar->width;
  v->height = st->codecpar->height;
  v->fps_num = st->avg_frame_rate.num;
  v->fps_den = st->avg_frame_rate.den;
  cc = avcodec_alloc_context3(dec);
  if (!cc || avcodec_parameters_to_context(cc, st->codecpar) < 0 ||
      avcodec_open2(cc, dec, NULL) < 0)
    goto out;
  rc = 0;
  int eof = 0;
  while (!rc && !eof) {
    int r = av_read_frame(fc, pkt);
    if (r < 0) {
      eof = 1;
      avcodec_send_packet(cc, NULL);
    } else if (pkt->stream_index == si) {
      if (avcodec_send_packet(cc, pkt) < 0) rc = -1;
    }
    av_packet_unref(pkt);
    while (!rc && avcodec_receive_frame(cc, fr) == 0) {
      rc = keep(v, fr, &sws);
      av_frame_unref(fr);
    }
  }
out:
  sws_freeContext(sws);
  av_frame_free(&fr);
  av_packet_free(&pkt);
  avcodec_free_context(&cc);
  if (fc) avformat_close_input(&fc);
  if (io) {
    av_freep(&io->buffer);
    avio_context_free(&io);
  } else {
    av_free(iobuf);
  }
  if (rc) fx_video_free(v);
  return rc;
}

void fx_video_free(fx_video *v) {
  for (int i = 0; i < v->nframes; i++) free(v->rgb[i]);
  free(v->rgb);
  v->rgb = NULL;
  v->nframes = 0;
}
