/* Video encoding with libavcodec/libavformat: the only file that uses
 * libav. Frames come in as cairo RGB24 pictures (B, G, R, X bytes), are
 * converted to yuv420p by libswscale and encoded as H.264 (libx264) in
 * MP4 with the index first (+faststart), or as VP9 (libvpx) in WebM.
 * The container is written to a private temporary file (the faststart
 * pass reads it back) and returned as bytes. */
#include "render_int.h"

#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

struct cd_video {
  AVFormatContext *fc;
  AVCodecContext *cc;
  AVStream *st;
  AVFrame *frame;
  AVPacket *pkt;
  struct SwsContext *sws;
  int w, h;
  long next_pts;
  char path[64];
};

/* Sends the packets the encoder has ready to the muxer; 0 ok. */
static int drain(cd_video *v) {
  for (;;) {
    int rc = avcodec_receive_packet(v->cc, v->pkt);
    if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF) return 0;
    if (rc < 0) return -1;
    av_packet_rescale_ts(v->pkt, v->cc->time_base, v->st->time_base);
    v->pkt->stream_index = v->st->index;
    if (av_interleaved_write_frame(v->fc, v->pkt) < 0) return -1;
  }
}

/* Frees everything of v and removes its file. */
static void video_free(cd_video *v) {
  if (!v) return;
  if (v->fc) {
    if (v->fc->pb) avio_closep(&v->fc->pb);
    avformat_free_context(v->fc);
  }
  avcodec_free_context(&v->cc);
  av_frame_free(&v->frame);
  av_packet_free(&v->pkt);
  sws_freeContext(v->sws);
  if (v->path[0]) unlink(v->path);
  free(v);
}

/* Opens an encoder; see render_int.h. */
cd_video *cd_video_open(int webm, int w, int h, int fps, int threads) {
  /* libav reports to stderr by default; a library stays quiet (errors
   * come back as return codes). One process-wide level, set the same by
   * every call. */
  av_log_set_level(AV_LOG_QUIET);
  cd_video *v = calloc(1, sizeof *v);
  if (!v) return NULL;
  v->w = w;
  v->h = h;
  const char *tmp = getenv("TMPDIR");
  snprintf(v->path, sizeof v->path, "%.40s/cdvideo-XXXXXX",
           tmp && *tmp && strlen(tmp) < 40 ? tmp : "/tmp");
  int fd = mkstemp(v->path);
  if (fd < 0) {
    v->path[0] = 0;
    video_free(v);
    return NULL;
  }
  close(fd);
  const AVCodec *codec = avcodec_find_encoder_by_name(webm ? "libvpx-vp9" : "libx264");
  if (!codec || avformat_alloc_output_context2(&v->fc, NULL, webm ? "webm" : "mp4", v->path) < 0)
    goto fail;
  v->fc->flags |= AVFMT_FLAG_BITEXACT; /* no library version strings: the same bytes */
  v->st = avformat_new_stream(v->fc, NULL);
  v->cc = avcodec_alloc_context3(codec);
  v->frame = av_frame_alloc();
  v->pkt = av_packet_alloc();
  if (!v->st || !v->cc || !v->frame || !v->pkt) goto fail;
  AVCodecContext *c = v->cc;
  c->width = w;
  c->height = h;
  c->pix_fmt = AV_PIX_FMT_YUV420P;
  c->time_base = (AVRational){1, fps};
  c->framerate = (AVRational){fps, 1};
  c->gop_size = 2 * fps; /* a key frame every 2 s: seeking in the page */
  c->thread_count = threads;
  c->colorspace = AVCOL_SPC_SMPTE170M; /* swscale's default matrix (BT.601) */
  c->color_primaries = AVCOL_PRI_SMPTE170M;
  c->color_trc = AVCOL_TRC_SMPTE170M;
  c->color_range = AVCOL_RANGE_MPEG;
  c->flags |= AV_CODEC_FLAG_BITEXACT;
  if (v->fc->oformat->flags & AVFMT_GLOBALHEADER) c->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  AVDictionary *o = NULL;
  if (webm) { /* realtime speed: the fastest libvpx mode, rows in parallel */
    av_dict_set(&o, "deadline", "realtime", 0);
    av_dict_set(&o, "cpu-used", "8", 0);
    av_dict_set(&o, "row-mt", "1", 0);
    av_dict_set(&o, "crf", "32", 0);
    c->bit_rate = 0;
  } else { /* measured in render/README.md: veryfast keeps up with the drawing */
    av_dict_set(&o, "preset", CD_VIDEO_X264_PRESET, 0);
    av_dict_set(&o, "crf", "23", 0);
    av_dict_set(&o, "profile", "high", 0);
  }
  int rc = avcodec_open2(c, codec, &o);
  av_dict_free(&o);
  if (rc < 0 || avcodec_parameters_from_context(v->st->codecpar, c) < 0) goto fail;
  v->st->time_base = c->time_base;
  v->st->avg_frame_rate = c->framerate;
  if (avio_open(&v->fc->pb, v->path, AVIO_FLAG_WRITE) < 0) goto fail;
  AVDictionary *mo = NULL;
  if (!webm) av_dict_set(&mo, "movflags", "+faststart", 0);
  rc = avformat_write_header(v->fc, &mo);
  av_dict_free(&mo);
  if (rc < 0) goto fail;
  v->frame->format = c->pix_fmt;
  v->frame->width = w;
  v->frame->height = h;
  if (av_frame_get_buffer(v->frame, 0) < 0) goto fail;
  v->sws = sws_getContext(w, h, AV_PIX_FMT_BGR0, w, h, AV_PIX_FMT_YUV420P, SWS_BILINEAR, NULL, NULL,
                          NULL);
  if (!v->sws) goto fail;
  return v;
fail:
  video_free(v);
  return NULL;
}

/* Encodes one frame; see render_int.h. */
int cd_video_frame(cd_video *v, const unsigned char *bgrx, int stride) {
  if (av_frame_make_writable(v->frame) < 0) return -1;
  const uint8_t *src[1] = {bgrx};
  const int sst[1] = {stride};
  sws_scale(v->sws, src, sst, 0, v->h, v->frame->data, v->frame->linesize);
  v->frame->pts = v->next_pts++;
  if (avcodec_send_frame(v->cc, v->frame) < 0) return -1;
  return drain(v);
}

/* Flushes, writes the index and returns the file's bytes; frees v. */
int cd_video_finish(cd_video *v, unsigned char **out, size_t *len) {
  *out = NULL;
  *len = 0;
  int rc = avcodec_send_frame(v->cc, NULL) < 0 || drain(v) || av_write_trailer(v->fc) < 0;
  if (v->fc->pb) avio_closep(&v->fc->pb);
  FILE *f = rc ? NULL : fopen(v->path, "rb");
  if (f) {
    long n = fseek(f, 0, SEEK_END) == 0 ? ftell(f) : -1;
    unsigned char *b = n > 0 ? malloc((size_t)n) : NULL;
    if (b && fseek(f, 0, SEEK_SET) == 0 && fread(b, 1, (size_t)n, f) == (size_t)n) {
      *out = b;
      *len = (size_t)n;
    } else {
      free(b);
    }
    fclose(f);
  }
  video_free(v);
  return *out ? 0 : -1;
}

/* Gives up an encoder (no output). */
void cd_video_abort(cd_video *v) { video_free(v); }
