/* The 3D pictures show the crane where the model says it is: known points
 * (from an independent DH kinematics and from the engine's tracked points)
 * projected through the picture's camera land on pixels of the part that
 * should be drawn there; initial and final differ where the crane moved
 * and agree on the ground. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cdrender.h"
#include "render/fixture.h"
#include "test.h"

/* The engine's frames with the signature the scene builder takes. */
static void eng_frames(const void *ctx, const double *q, double (*B)[12]) {
  cd_model_frames(ctx, q, B);
}

/* A rendered picture of the reference run with its scene (camera). */
typedef struct {
  cd_scene scene;
  unsigned char *rgb;
  int w, h;
} shot;

/* Renders picture `name` of the reference run through the library path
 * (engine frames), keeping the scene so that the test can project. */
static int take_at(const fx_run *run, const char *name, const char *view, int W, int H, shot *s) {
  memset(s, 0, sizeof *s);
  cd_scene_init(&s->scene);
  cd_run_view v = {cd_model_spec(run->m), &run->res, eng_frames, run->m, NULL, 0};
  if (cd_scene_build_run(&s->scene, &v, name, W, H, view)) return -1;
  cd_gl *g = cd_gl_new();
  if (!g) return -1;
  const unsigned char *rgba;
  int rc = cd_gl_draw(g, &s->scene, &rgba);
  if (rc == 0) {
    s->w = W, s->h = H;
    s->rgb = malloc((size_t)s->w * s->h * 3);
    for (size_t i = 0; s->rgb && i < (size_t)s->w * s->h; i++)
      memcpy(s->rgb + 3 * i, rgba + 4 * i, 3);
  }
  cd_gl_free(g);
  return rc == 0 && s->rgb ? 0 : -1;
}

/* The same at the default size of 3D pictures. */
static int take(const fx_run *run, const char *name, const char *view, shot *s) {
  return take_at(run, name, view, 1280, 960, s);
}

/* Frees a shot. */
static void drop(shot *s) {
  cd_scene_free(&s->scene);
  free(s->rgb);
}

/* Pixel of world point p in shot s (NULL if off the picture). */
static const unsigned char *pixel(const shot *s, const double p[3]) {
  double x, y;
  cd_camera_project(&s->scene.cam, p, &x, &y, NULL);
  int i = (int)floor(x), j = (int)floor(y);
  if (i < 0 || j < 0 || i >= s->w || j >= s->h) return NULL;
  return s->rgb + 3 * ((size_t)j * s->w + i);
}

/* Angle (rad) between a pixel colour and a base colour: lighting scales a
 * colour (ambient + diffuse) and adds a little white (specular), so the
 * direction of the RGB vector identifies the part. */
static double angle(const unsigned char *px, const double c[3]) {
  double p[3] = {px[0] / 255.0, px[1] / 255.0, px[2] / 255.0};
  double d = p[0] * c[0] + p[1] * c[1] + p[2] * c[2];
  double np = sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]),
         nc = sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
  if (np < 1e-9) return M_PI;
  double x = d / (np * nc);
  return acos(x > 1 ? 1 : x);
}

/* Chromatic parts a pixel may show: the six links and the load. Returns
 * the part (CD_PART_LINK + p or CD_PART_LOAD) whose colour is nearest. */
static int classify(const unsigned char *px) {
  int best = -1;
  double ba = 1e9, c[3];
  for (int p = 1; p <= 6; p++) {
    cd_palette_link(p, c);
    double a = angle(px, c);
    if (a < ba) ba = a, best = CD_PART_LINK + p;
  }
  cd_palette_part(CD_PART_LOAD, c);
  if (angle(px, c) < ba) best = CD_PART_LOAD;
  return best;
}

/* Point a fraction u from frame origin a to frame origin b. */
static void between(const double *A, const double *B, double u, double p[3]) {
  p[0] = A[3] + u * (B[3] - A[3]);
  p[1] = A[7] + u * (B[7] - A[7]);
  p[2] = A[11] + u * (B[11] - A[11]);
}

/* Point of link frame F at local coordinates l. */
static void local(const double *F, double x, double y, double z, double p[3]) {
  for (int i = 0; i < 3; i++)
    p[i] = F[4 * i] * x + F[4 * i + 1] * y + F[4 * i + 2] * z + F[4 * i + 3];
}

/* Checks that the pixel of p shows part `want`; names the check. */
static void expect_part(const shot *s, const double p[3], int want, const char *what) {
  const unsigned char *px = pixel(s, p);
  CHECK_MSG(px != NULL, "%s: off the picture", what);
  if (!px) return;
  int got = classify(px);
  CHECK_MSG(got == want, "%s: pixel (%d %d %d) looks like part %d, not %d", what, px[0], px[1],
            px[2], got, want);
}

/* Points of the reference crane at sample i whose part is known, checked
 * in the picture s. */
static void check_crane(const shot *s, const fx_run *run, int i, const char *view) {
  const cd_spec *sp = cd_model_spec(run->m);
  double F[T_MAX_LINKS][12], p[3];
  fx_frames(sp, run->res.q + (size_t)i * run->res.nfull, F);
  char what[96];
  /* column: half way up between the base origin and its own origin */
  between(F[0], F[1], 0.5, p);
  snprintf(what, sizeof what, "%s/column middle", view);
  expect_part(s, p, CD_PART_LINK + 1, what);
  /* boom: half way between its origin and the arm's */
  between(F[2], F[3], 0.5, p);
  snprintf(what, sizeof what, "%s/boom middle", view);
  expect_part(s, p, CD_PART_LINK + 2, what);
  /* arm (the outer sleeve, 3 m long): 1.2 m out along -y of the arm */
  local(F[3], 0, -1.2, 0, p);
  snprintf(what, sizeof what, "%s/arm sleeve", view);
  expect_part(s, p, CD_PART_LINK + 3, what);
  /* telescope: 0.3 m behind its tip (beyond the sleeve when extended) */
  if (run->res.q[(size_t)i * run->res.nfull + 9] > 3.5) {
    local(F[4], 0, 0, -0.3, p);
    snprintf(what, sizeof what, "%s/telescope tip", view);
    expect_part(s, p, CD_PART_LINK + 4, what);
  }
  /* the load hangs at tracked point P2 (engine's own position) */
  const double *pts = run->res.points + (size_t)i * run->res.npoint * 3;
  snprintf(what, sizeof what, "%s/load at P2", view);
  expect_part(s, pts + 3 * 3, CD_PART_LOAD, what);
  /* grab jaw: 85% of the way from its root to the tracked point Pk2 (the
   * load at P2 hides the jaw to Pk1) */
  double root[3];
  local(F[6], 0, 0, 0.27, root);
  for (int k = 0; k < 3; k++) p[k] = root[k] + 0.85 * (pts[3 + k] - root[k]);
  snprintf(what, sizeof what, "%s/grab jaw to Pk2", view);
  expect_part(s, p, CD_PART_LINK + 6, what);
}

TEST(scene_parts_where_the_model_puts_them) {
  const fx_run *run = fx_reference_run();
  CHECK(run != NULL);
  if (!run) return;
  static const char *views[2] = {"side", "iso"};
  for (int v = 0; v < 2; v++) {
    shot s;
    CHECK(take(run, "initial", views[v], &s) == 0);
    check_crane(&s, run, 0, views[v]);
    /* the arm joint's pin is drawn dark at the arm origin (side view
     * looks along its axis) */
    if (v == 0) {
      double F[T_MAX_LINKS][12];
      fx_frames(cd_model_spec(run->m), run->res.q, F);
      double o[3] = {F[3][3], F[3][7], F[3][11]};
      const unsigned char *px = pixel(&s, o);
      CHECK(px && px[0] < 90 && px[1] < 90 && px[2] < 90);
    }
    drop(&s);
  }
}

TEST(scene_tiles_of_a_large_picture_line_up) {
  const fx_run *run = fx_reference_run();
  if (!run) return;
  /* 3000 x 2100 is drawn as 3 x 3 tiles of at most 1280 x 960: the parts
   * still sit where the one camera projects them, in every tile */
  static const char *views[2] = {"side", "iso"};
  for (int v = 0; v < 2; v++) {
    shot s;
    CHECK(take_at(run, "initial", views[v], 3000, 2100, &s) == 0);
    if (s.rgb) check_crane(&s, run, 0, views[v]);
    /* no seam: along the tile border x = 1280 the ground looks the same on
     * both sides (the grid lines cross it, so compare colour classes) */
    int seams = 0;
    for (int y = 300; y < 2000 && s.rgb; y += 7) {
      const unsigned char *a = s.rgb + 3 * ((size_t)y * s.w + 1279), *b = a + 3;
      seams += abs(a[0] - b[0]) + abs(a[1] - b[1]) + abs(a[2] - b[2]) > 90;
    }
    /* a jump of more than 90 (sum of channels) between neighbours is an
     * edge; edges of the crane may cross the border a few times, a shifted
     * tile would make every grid line jump */
    CHECK_MSG(seams < 6, "%s: %d rows differ across the tile border", views[v], seams);
    drop(&s);
  }
}

TEST(scene_initial_and_final_differ_where_the_crane_moved) {
  const fx_run *run = fx_reference_run();
  if (!run) return;
  shot a, b;
  CHECK(take(run, "initial", "iso", &a) == 0);
  CHECK(take(run, "final", "iso", &b) == 0);
  if (!a.rgb || !b.rgb) {
    drop(&a);
    drop(&b);
    return;
  }
  /* the camera frames the whole motion, so it is the same in both */
  CHECK(memcmp(&a.scene.cam, &b.scene.cam, sizeof a.scene.cam) == 0);
  const cd_spec *sp = cd_model_spec(run->m);
  double F0[T_MAX_LINKS][12], F1[T_MAX_LINKS][12], p[3];
  fx_frames(sp, run->res.q, F0);
  fx_frames(sp, run->res.q + (size_t)(run->res.n - 1) * run->res.nfull, F1);
  /* where the boom was at t = 0 there is no boom at t_end */
  between(F0[2], F0[3], 0.6, p);
  const unsigned char *pa = pixel(&a, p), *pb = pixel(&b, p);
  CHECK(pa && pb);
  if (pa && pb) {
    CHECK(classify(pa) == CD_PART_LINK + 2);
    int diff = abs(pa[0] - pb[0]) + abs(pa[1] - pb[1]) + abs(pa[2] - pb[2]);
    CHECK_MSG(diff > 120, "boom pixel barely changed: %d", diff);
  }
  /* and the final picture has the boom where the final pose puts it */
  between(F1[2], F1[3], 0.5, p);
  pb = pixel(&b, p);
  CHECK(pb && classify(pb) == CD_PART_LINK + 2);
  /* the ground, away from the crane, is the same in both pictures: a patch
   * around a point 1 m inside the grid's near corner */
  const cd_shape *g = NULL;
  for (int k = 0; k < a.scene.nsh; k++)
    if (a.scene.sh[k].kind == CD_SH_GROUND) g = &a.scene.sh[k];
  CHECK(g != NULL);
  if (g) {
    double q[3] = {g->M[3] + g->size[0] - 1.0, g->M[7] - g->size[1] + 1.0, g->M[11]};
    double x, y;
    cd_camera_project(&a.scene.cam, q, &x, &y, NULL);
    int same = 1, n = 0;
    for (int j = (int)y - 15; j <= (int)y + 15; j++)
      for (int i = (int)x - 15; i <= (int)x + 15; i++) {
        if (i < 0 || j < 0 || i >= a.w || j >= a.h) continue;
        size_t o = 3 * ((size_t)j * a.w + i);
        same &= !memcmp(a.rgb + o, b.rgb + o, 3);
        n++;
      }
    CHECK(n > 500 && same);
    const unsigned char *px = pixel(&a, q);
    double c[3];
    cd_palette_part(CD_PART_GROUND, c);
    /* grey (within 3 deg of the ground's colour) and lit, darker than the
     * white background (255) */
    CHECK_MSG(px && angle(px, c) < 0.05 && px[0] > 150 && px[0] < 250, "ground pixel %d %d %d",
              px ? px[0] : -1, px ? px[1] : -1, px ? px[2] : -1);
  }
  drop(&a);
  drop(&b);
}

TEST(scene_camera_fits_every_view) {
  const fx_run *run = fx_reference_run();
  if (!run) return;
  static const char *views[4] = {"iso", "side", "front", "top"};
  const cd_result *res = &run->res;
  for (int v = 0; v < 4; v++) {
    cd_scene s;
    cd_scene_init(&s);
    cd_run_view rv = {cd_model_spec(run->m), res, eng_frames, run->m, NULL, 0};
    CHECK(cd_scene_build_run(&s, &rv, "trajectory", 1280, 960, views[v]) == 0);
    /* every tracked point at every sample lands inside the picture, clear
     * of the title band (top 8%) */
    int outside = 0;
    for (int i = 0; i < res->n; i++)
      for (int k = 0; k < res->npoint; k++) {
        double x, y;
        cd_camera_project(&s.cam, res->points + 3 * ((size_t)i * res->npoint + k), &x, &y, NULL);
        outside += x < 0 || x >= 1280 || y < 0.08 * 960 || y >= 960;
      }
    CHECK_MSG(outside == 0, "%s: %d points outside", views[v], outside);
    cd_scene_free(&s);
  }
  cd_scene s;
  cd_scene_init(&s);
  cd_run_view rv = {cd_model_spec(run->m), res, fx_frames, cd_model_spec(run->m), NULL, 0};
  CHECK(cd_scene_build_run(&s, &rv, "initial", 640, 480, "oblique") == -1);
  CHECK(cd_scene_build_run(&s, &rv, "nothing", 640, 480, "iso") == -1);
  cd_scene_free(&s);
}

/* Shapes of a part in a scene, and how many are of a kind. */
static int count(const cd_scene *s, int part, int kind) {
  int n = 0;
  for (int k = 0; k < s->nsh; k++)
    n += (part < 0 || s->sh[k].part == part) && (kind < 0 || s->sh[k].kind == kind);
  return n;
}

TEST(scene_visual_hints_and_supports) {
  const fx_run *run = fx_reference_run(), *rigid = fx_rigid_run();
  if (!run || !rigid) return;
  cd_spec sp;
  CHECK(cd_spec_copy(&sp, cd_model_spec(run->m)) == 0);
  cd_scene s;
  cd_scene_init(&s);
  cd_run_view v = {&sp, &run->res, fx_frames, &sp, NULL, 0};
  /* the reference crane: four springs, one box for the boom */
  CHECK(cd_scene_build_run(&s, &v, "initial", 640, 480, "iso") == 0);
  CHECK(count(&s, CD_PART_SUPPORT, CD_SH_SPRING) == 4);
  CHECK(count(&s, CD_PART_LINK + 2, CD_SH_BOX) == 1);
  CHECK(count(&s, CD_PART_LINK + 1, CD_SH_CYLINDER) == 1); /* column: along its joint axis */
  CHECK(count(&s, CD_PART_LOAD, CD_SH_SPHERE) == 1);
  CHECK(count(&s, -1, CD_SH_GROUND) == 1);
  /* the boom's length is the DH a of the arm (4 m) plus the overhang */
  for (int k = 0; k < s.nsh; k++)
    if (s.sh[k].part == CD_PART_LINK + 2) CHECK(s.sh[k].size[2] > 4.0 && s.sh[k].size[2] < 4.4);
  /* visual: colour, box size, cylinder, none */
  sp.link[2].visual.has_color = 1;
  sp.link[2].visual.color[0] = 0.1, sp.link[2].visual.color[1] = 0.2,
  sp.link[2].visual.color[2] = 0.9;
  sp.link[2].visual.has_size = 1;
  sp.link[2].visual.size[0] = 0.5, sp.link[2].visual.size[1] = 0.6, sp.link[2].visual.size[2] = 0.7;
  sp.link[2].visual.shape = CD_SHAPE_BOX;
  sp.link[3].visual.shape = CD_SHAPE_CYLINDER;
  sp.link[4].visual.shape = CD_SHAPE_NONE;
  CHECK(cd_scene_build_run(&s, &v, "initial", 640, 480, "iso") == 0);
  int boxes = 0;
  for (int k = 0; k < s.nsh; k++) {
    const cd_shape *h = &s.sh[k];
    if (h->part != CD_PART_LINK + 2 || h->kind != CD_SH_BOX) continue;
    boxes++;
    CHECK_NEAR(h->color[2], 0.9, 1e-6); /* float of 0.9 */
    CHECK(h->size[0] == 0.5 && h->size[1] == 0.6 && h->size[2] == 0.7);
  }
  CHECK(boxes == 1);
  CHECK(count(&s, CD_PART_LINK + 3, CD_SH_CYLINDER) == 1 &&
        count(&s, CD_PART_LINK + 3, CD_SH_BOX) == 0);
  CHECK(count(&s, CD_PART_LINK + 4, -1) == 0);
  /* the base's visual: a 2 x 3 x 0.5 m box in its colour, or nothing */
  sp.link[0].visual.shape = CD_SHAPE_BOX;
  sp.link[0].visual.has_size = sp.link[0].visual.has_color = 1;
  sp.link[0].visual.size[0] = 2, sp.link[0].visual.size[1] = 3, sp.link[0].visual.size[2] = 0.5;
  sp.link[0].visual.color[0] = 1, sp.link[0].visual.color[1] = 0, sp.link[0].visual.color[2] = 0;
  CHECK(cd_scene_build_run(&s, &v, "initial", 640, 480, "iso") == 0);
  int decks = 0;
  for (int k = 0; k < s.nsh; k++)
    if (s.sh[k].part == CD_PART_BASE && s.sh[k].size[0] == 2 && s.sh[k].size[1] == 3 &&
        s.sh[k].size[2] == 0.5 && s.sh[k].color[0] == 1)
      decks++;
  CHECK(decks == 1);
  sp.link[0].visual.shape = CD_SHAPE_NONE;
  CHECK(cd_scene_build_run(&s, &v, "initial", 640, 480, "iso") == 0);
  CHECK(count(&s, CD_PART_BASE, -1) == 0 && count(&s, CD_PART_SUPPORT, CD_SH_SPRING) == 4);
  cd_spec_free(&sp);
  /* rigid supports: legs, no springs */
  const cd_spec *rs = cd_model_spec(rigid->m);
  cd_run_view w = {rs, &rigid->res, fx_frames, rs, NULL, 0};
  CHECK(cd_scene_build_run(&s, &w, "final", 640, 480, "side") == 0);
  CHECK(count(&s, CD_PART_SUPPORT, CD_SH_SPRING) == 0);
  CHECK(count(&s, CD_PART_SUPPORT, CD_SH_CYLINDER) == 8); /* a pad and a leg each */
  cd_scene_free(&s);
}

/* Draws s twice with g, resolving every pixel and then only the spans, and
 * counts the bytes that differ (-1 if a draw failed). */
static long spans_vs_whole(cd_gl *g, cd_scene *s) {
  const size_t n = (size_t)s->cam.width * s->cam.height * 4;
  const unsigned char *px;
  s->whole = 1;
  unsigned char *a = cd_gl_draw(g, s, &px) == 0 ? malloc(n) : NULL;
  if (!a) return -1;
  memcpy(a, px, n);
  s->whole = 0;
  long d = -1;
  if (cd_gl_draw(g, s, &px) == 0) {
    d = 0;
    for (size_t i = 0; i < n; i++) d += a[i] != px[i];
  }
  free(a);
  return d;
}

TEST(scene_resolving_only_the_spans_gives_the_same_pixels) {
  const fx_run *run = fx_reference_run();
  if (!run) return;
  cd_gl *g = cd_gl_new();
  CHECK(g != NULL);
  if (!g) return;
  cd_scene s;
  cd_scene_init(&s);
  cd_run_view v;
  cd_render_run_view(run->m, &run->res, &v);
  /* every 3D picture, views whose ground is a slanted parallelogram or a
   * rectangle, one tile and 2 x 2 tiles (spans cut at the tile borders),
   * with and without MSAA */
  static const char *names[4] = {"initial", "final", "configurations", "trajectory"};
  static const char *views[3] = {"iso", "top", "side"};
  static const int size[2][2] = {{1280, 960}, {1700, 1300}};
  for (int i = 0; i < 4; i++)
    for (int k = 0; k < 3; k++)
      for (int z = 0; z < 2; z++) {
        if (z && k) continue; /* the large picture once, in iso */
        CHECK(cd_scene_build_run(&s, &v, names[i], size[z][0], size[z][1], views[k]) == 0);
        for (int fast = 0; fast < 2; fast++) {
          s.fast = fast;
          long d = spans_vs_whole(g, &s);
          CHECK_MSG(d == 0, "%s %s %dx%d fast %d: %ld bytes differ", names[i], views[k], size[z][0],
                    size[z][1], fast, d);
        }
      }
  /* the spans leave out a good part of the reference picture (the point of
   * them), and a band with nothing in it is empty */
  CHECK(cd_scene_build_run(&s, &v, "configurations", 1280, 960, "iso") == 0);
  int x0[15], x1[15];
  long area = 0;
  cd_scene_spans(&s, 64, 15, x0, x1);
  for (int b = 0; b < 15; b++) area += x1[b] > x0[b] ? 64L * (x1[b] - x0[b]) : 0;
  CHECK_MSG(area < 0.9 * 1280 * 960 && area > 0.2 * 1280 * 960, "spans cover %ld px", area);
  cd_scene_clear(&s);
  s.cam.width = 100, s.cam.height = 100;
  cd_scene_spans(&s, 64, 2, x0, x1);
  CHECK(x0[0] >= x1[0] && x0[1] >= x1[1]);
  /* a video frame: springs, force arrows (cones), trails */
  v.exaggerate = 20;
  double f[3], u[3];
  cd_view_dirs("iso", f, u);
  cd_anim_view av = {960, 720, {f[0], f[1], f[2]}, {u[0], u[1], u[2]}, "iso", 0, 1, 1, 1};
  cd_anim a;
  CHECK(cd_anim_init(&a, &s, &v, &av) == 0);
  for (int j = 0; j < 3; j++) {
    CHECK(cd_anim_frame(&a, &s, a.t0 + j * (a.t1 - a.t0) / 2) == 0);
    for (int fast = 0; fast < 2; fast++) {
      s.fast = fast;
      long d = spans_vs_whole(g, &s);
      CHECK_MSG(d == 0, "video frame %d fast %d: %ld bytes differ", j, fast, d);
    }
  }
  cd_anim_free(&a);
  cd_scene_free(&s);
  cd_gl_free(g);
}

TEST(scene_solids_kept_from_the_last_picture_give_the_same_pixels) {
  /* `configurations` holds the solids of `final` (the crane at the end and
   * the ground) with the initial crane ghosted over them: after `final`
   * the framebuffer is reused. Every order gives the bytes of a fresh
   * context. */
  const fx_run *run = fx_reference_run();
  if (!run) return;
  cd_run_view v;
  cd_render_run_view(run->m, &run->res, &v);
  cd_scene s;
  cd_scene_init(&s);
  const size_t n = 1280 * 960 * 4;
  unsigned char *fresh[4] = {0};
  static const char *names[4] = {"initial", "final", "configurations", "trajectory"};
  for (int i = 0; i < 4; i++) {
    cd_gl *g = cd_gl_new();
    const unsigned char *px;
    CHECK(g && cd_scene_build_run(&s, &v, names[i], 1280, 960, "iso") == 0);
    if (g && cd_gl_draw(g, &s, &px) == 0 && (fresh[i] = malloc(n))) memcpy(fresh[i], px, n);
    cd_gl_free(g);
    CHECK(fresh[i] != NULL);
  }
  static const int order[][5] = {{1, 2, 2, 1, 2}, {0, 1, 2, 3, 2}, {3, 1, 0, 2, 1}};
  cd_gl *g = cd_gl_new();
  CHECK(g != NULL);
  for (int o = 0; g && o < 3; o++)
    for (int j = 0; j < 5; j++) {
      const int i = order[o][j];
      const unsigned char *px;
      CHECK(cd_scene_build_run(&s, &v, names[i], 1280, 960, "iso") == 0);
      s.fast = o == 2 && j == 2; /* a frame without MSAA between */
      if (s.fast) {
        CHECK(cd_gl_draw(g, &s, &px) == 0);
        s.fast = 0;
      }
      CHECK(cd_gl_draw(g, &s, &px) == 0);
      CHECK_MSG(fresh[i] && memcmp(px, fresh[i], n) == 0, "order %d step %d (%s) differs", o, j,
                names[i]);
    }
  cd_gl_free(g);
  for (int i = 0; i < 4; i++) free(fresh[i]);
  cd_scene_free(&s);
}
