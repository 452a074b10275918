/* cranesim animate: runs a spec and writes the video of the manoeuvre
 * (H.264 MP4 or VP9 WebM), the looping clip of one natural mode, or the
 * animated 3D scene as glTF binary (-o NAME.glb, --exaggerate only). The
 * options are the service's query options (cd_video_opt). */
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cdrender.h"
#include "cli.h"

enum { EXIT_USAGE = 1, EXIT_SPEC = 2, EXIT_SIM = 3 };

static const char USAGE[] =
    "usage: cranesim animate [SPEC.json] -o run.mp4|run.webm|scene.glb [options]\n"
    "Options (--name=VALUE or --name VALUE), as the service's query:\n"
    "  -o, --output FILE   the video (.mp4 H.264, .webm VP9) or 3D scene (.glb); required\n"
    "  --fps N             frames per second of playback, 1..60 (default 25)\n"
    "  --size WxH          even numbers up to 1920x1080 (default 960x720)\n"
    "  --view V            iso, side, front, top or AZ,EL[,DIST] (degrees, metres; default iso)\n"
    "  --azimuth DEG, --elevation DEG, --distance M   the camera piece by piece\n"
    "  --speed X           playback rate, 0.05..20 (default 1)\n"
    "  --exaggerate K      the base's motion from its initial pose times K (default 1)\n"
    "  --forces            support force arrows, the static load a fixed length\n"
    "  --trail             the tracked points' paths up to each frame\n"
    "  --format mp4|webm   the container (default: from the output's extension)\n"
    "  --mode K            a looping clip of mode K (1 = the lowest) instead of the run\n"
    "  -h, --help          this text\n";

/* Prints "frames done / frames" on one line of standard error. */
static int progress(void *ctx, int done, int total) {
  (void)ctx;
  if (done == total || done % 25 == 0) fprintf(stderr, "\rcranesim: frame %d / %d", done, total);
  if (done == total) fputc('\n', stderr);
  return 0;
}

/* The format from the output's extension (unless --format was given). */
static void format_from_name(cd_video_opts *o, const char *out, int explicit_format) {
  const char *dot = out ? strrchr(out, '.') : NULL;
  if (!explicit_format && dot && !strcmp(dot, ".webm")) o->webm = 1;
}

/* Long options: the video options by their cd_video_opt names. */
static const struct option LONG[] = {{"output", required_argument, NULL, 'o'},
                                     {"fps", required_argument, NULL, 1},
                                     {"size", required_argument, NULL, 1},
                                     {"view", required_argument, NULL, 1},
                                     {"azimuth", required_argument, NULL, 1},
                                     {"elevation", required_argument, NULL, 1},
                                     {"distance", required_argument, NULL, 1},
                                     {"speed", required_argument, NULL, 1},
                                     {"exaggerate", required_argument, NULL, 1},
                                     {"format", required_argument, NULL, 1},
                                     {"forces", no_argument, NULL, 2},
                                     {"trail", no_argument, NULL, 2},
                                     {"mode", required_argument, NULL, 'm'},
                                     {"help", no_argument, NULL, 'h'},
                                     {0, 0, 0, 0}};

int cli_animate(int argc, char **argv) {
  const char *spec = NULL, *out = NULL;
  int mode = 0, explicit_format = 0;
  cd_video_opts o = {0};
  optind = 0; /* a fresh scan; argv[-1] is the command's name */
  for (int k, li = -1; (k = getopt_long(argc + 1, argv - 1, "o:h", LONG, &li)) != -1; li = -1) {
    char err[200];
    const char *name = li >= 0 ? LONG[li].name : "";
    if (k == 'o') {
      out = optarg;
    } else if (k == 'h') {
      fputs(USAGE, stdout);
      return 0;
    } else if (k == 'm') {
      mode = atoi(optarg);
      if (mode < 1) {
        fprintf(stderr, "cranesim: --mode must be 1 or more (1 = the lowest)\n");
        return EXIT_USAGE;
      }
    } else if (k == 1 || k == 2) {
      if (cd_video_opt(&o, name, k == 2 ? "1" : optarg, err, sizeof err)) {
        fprintf(stderr, "cranesim: --%s: %s\n", name, err);
        return EXIT_USAGE;
      }
      explicit_format |= !strcmp(name, "format");
    } else {
      fputs(USAGE, stderr);
      return EXIT_USAGE;
    }
  }
  int npos = argc + 1 - optind; /* GNU getopt puts the positional ones last */
  if (npos > 1) {
    fputs(USAGE, stderr);
    return EXIT_USAGE;
  }
  if (npos == 1) spec = argv[optind - 1];
  if (!out) {
    fputs(USAGE, stderr);
    return EXIT_USAGE;
  }
  format_from_name(&o, out, explicit_format);
  o.progress = progress;
  cd_model *m;
  cd_data *d;
  cd_result r;
  cd_status st;
  int rc = cli_run_spec(spec, &m, &d, &r, &st);
  if (rc) return rc;
  const char *dot = strrchr(out, '.');
  const int glb = dot && !strcmp(dot, ".glb") && mode == 0; /* the 3D scene, no renderer */
  cd_renderer *ren = r.n > 0 && !glb ? cd_render_new() : NULL;
  unsigned char *bytes = NULL;
  size_t len = 0;
  int vr = CD_RENDER_EFAIL;
  if (ren && mode > 0) {
    cd_mode_set ms;
    cd_failure fail = {0};
    if (cd_mode_set_alloc(m, &ms) != 0)
      fprintf(stderr, "cranesim: out of memory\n");
    else if (cd_modes_into(m, d, &ms, &fail) != CD_OK)
      fprintf(stderr, "cranesim: no natural frequencies: %s\n", fail.message);
    else if (mode > ms.nfree)
      fprintf(stderr, "cranesim: the crane has %d modes\n", ms.nfree);
    else if (cd_render_mode_shape_full(m, ms.nfree, ms.shapes, ms.coord, mode - 1, ms.full) == 0)
      vr = cd_render_mode_video(ren, m, r.q, ms.full, ms.freq_hz[mode - 1], mode - 1, &o, &bytes,
                                &len);
    cd_mode_set_free(&ms);
  } else if (glb && r.n > 0) {
    vr = cd_render_gltf(m, &r, o.exaggerate, &bytes, &len);
  } else if (ren) {
    vr = cd_render_video(ren, m, &r, &o, &bytes, &len);
  }
  if (!ren && !glb && r.n > 0) fprintf(stderr, "cranesim: no 3D renderer (OSMesa)\n");
  if (vr == 0 && cli_write_all(out, (const char *)bytes, len) != 0) {
    fprintf(stderr, "cranesim: cannot write %s\n", out);
    vr = CD_RENDER_EFAIL;
  } else if (vr != 0 && (ren || glb)) {
    fprintf(stderr, "cranesim: the video could not be made (%d)\n", vr);
  }
  rc = vr != 0 ? EXIT_USAGE : st != CD_OK ? EXIT_SIM : 0;
  free(bytes);
  cd_render_free(ren);
  cd_result_free(&r);
  cd_data_free(d);
  cd_model_free(m);
  return rc;
}
