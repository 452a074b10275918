/* cranesim animate: runs a spec and writes the video of the manoeuvre
 * (H.264 MP4 or VP9 WebM), the looping clip of one natural mode, or the
 * animated 3D scene as glTF binary (-o NAME.glb, --exaggerate only). The
 * options are the service's query options (cd_video_opt). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cdrender.h"
#include "cli.h"

enum { EXIT_USAGE = 1, EXIT_SPEC = 2, EXIT_SIM = 3 };

static const char USAGE[] =
    "usage: cranesim animate [SPEC.json] -o run.mp4|run.webm|scene.glb [--fps N] [--size WxH]\n"
    "         [--view iso|side|front|top|AZ,EL[,DIST]] [--azimuth DEG] [--elevation DEG]\n"
    "         [--distance M] [--speed X] [--exaggerate K] [--forces] [--trail]\n"
    "         [--format mp4|webm] [--mode K]\n";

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

int cli_animate(int argc, char **argv) {
  const char *spec = NULL, *out = NULL;
  int mode = 0, explicit_format = 0;
  cd_video_opts o = {0};
  for (int i = 0; i < argc; i++) {
    const char *a = argv[i];
    char err[200];
    if (!strcmp(a, "-o") && i + 1 < argc) {
      out = argv[++i];
    } else if (!strcmp(a, "--forces") || !strcmp(a, "--trail")) {
      cd_video_opt(&o, a + 2, "1", err, sizeof err);
    } else if (!strcmp(a, "--mode") && i + 1 < argc) {
      mode = atoi(argv[++i]);
      if (mode < 1) {
        fprintf(stderr, "cranesim: --mode must be 1 or more (1 = the lowest)\n");
        return EXIT_USAGE;
      }
    } else if (!strncmp(a, "--", 2) && a[2] && i + 1 < argc) {
      int rc = cd_video_opt(&o, a + 2, argv[i + 1], err, sizeof err);
      if (rc) {
        fprintf(stderr, rc == -1 ? "cranesim: unknown option %s\n%s" : "cranesim: %s: %s\n", a,
                rc == -1 ? USAGE : err);
        return EXIT_USAGE;
      }
      explicit_format |= !strcmp(a, "--format");
      i++;
    } else if (a[0] == '-' && a[1]) {
      fputs(USAGE, stderr);
      return EXIT_USAGE;
    } else if (spec) {
      fputs(USAGE, stderr);
      return EXIT_USAGE;
    } else {
      spec = a;
    }
  }
  if (!out) {
    fputs(USAGE, stderr);
    return EXIT_USAGE;
  }
  format_from_name(&o, out, explicit_format);
  o.progress = progress;
  cd_model *m;
  int rc = cli_load_model(spec, &m);
  if (rc) return rc;
  cd_data *d = cd_data_new(m);
  cd_result r;
  memset(&r, 0, sizeof r);
  cd_status st = d ? cd_simulate(m, d, &r, NULL) : CD_ENOMEM;
  if (st != CD_OK)
    fprintf(stderr, "cranesim: simulation failed (%s): %s\n", cd_status_name(st),
            r.failure.message);
  const char *dot = strrchr(out, '.');
  const int glb = dot && !strcmp(dot, ".glb") && mode == 0; /* the 3D scene, no renderer */
  cd_renderer *ren = r.n > 0 && !glb ? cd_render_new() : NULL;
  unsigned char *bytes = NULL;
  size_t len = 0;
  int vr = CD_RENDER_EFAIL;
  if (ren && mode > 0) {
    int nfree = 0, coord[CD_MAX_COORDS];
    double freq[CD_MAX_COORDS], shapes[CD_MAX_COORDS * CD_MAX_COORDS], full[CD_MAX_COORDS + 6];
    cd_failure fail = {0};
    if (cd_modes(m, d, &nfree, freq, shapes, coord, &fail) != CD_OK)
      fprintf(stderr, "cranesim: no natural frequencies: %s\n", fail.message);
    else if (mode > nfree)
      fprintf(stderr, "cranesim: the crane has %d modes\n", nfree);
    else if (cd_render_mode_shape_full(m, nfree, shapes, coord, mode - 1, full) == 0)
      vr = cd_render_mode_video(ren, m, r.q, full, freq[mode - 1], mode - 1, &o, &bytes, &len);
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
