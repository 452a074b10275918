/* OSMesa backend: the only file that makes a GL context. Draws a cd_scene
 * with fixed-function lighting into memory, anti-aliased through a
 * multisampled framebuffer object, and hands back the RGBA bytes.
 * One cd_gl per thread (OSMesa binds a context to the calling thread). */
#define GL_GLEXT_PROTOTYPES 1
#include "render_int.h"

#include <GL/osmesa.h>
#include <GL/gl.h>
#include <GL/glext.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Samples of the anti-aliasing framebuffer: 4 is GL_MAX_SAMPLES of
 * llvmpipe (8 makes an incomplete FBO); measured cost in render/README.md. */
enum { AA_SAMPLES = 4 };
/* Tile of the multisampled framebuffer: the default 3D picture in one. */
enum { TILE_W = 1280, TILE_H = 960 };
/* Rows of a band of the resolve: llvmpipe's tile height, and a divisor of
 * TILE_H so that tiles start on a band. */
enum { BAND = 64, NBAND_MAX = (CD_RENDER_MAX_SIZE + BAND - 1) / BAND };

struct cd_gl {
  OSMesaContext ctx;
  unsigned char *buf; /* colour buffer OSMesa renders into (row 0 = top) */
  int w, h;
  GLuint fbo[2], rb_color[2], rb_depth[2]; /* multisampled, plain */
  int samples;
  cd_mesh cube, cyl, sph, cone;
  cd_buf scratch; /* floats of the spring tubes and grid lines */
  /* the solids the framebuffer holds after the last draw, when it drew no
   * ghosts over them and was one tile: a next scene with the same solids
   * and camera (`configurations` after `final`) draws only its ghosts */
  cd_buf kept; /* cd_shape[nkept] */
  int nkept;   /* -1: nothing reusable */
  cd_camera kept_cam;
  int kept_fast;
};

/* Scratch floats of at least n, grown geometrically. */
static float *scratch(cd_gl *g, size_t n) {
  g->scratch.oom = 0; /* a growth that failed before freed it: try again */
  return cd_buf_room(&g->scratch, sizeof(float) * n) ? (float *)(void *)g->scratch.p : NULL;
}

/* ----------------------------------------------------------- context */
/* Destroys framebuffer k (0 multisampled, 1 plain) if made. */
static void drop_fbo(cd_gl *g, int k) {
  if (g->fbo[k]) {
    glDeleteFramebuffers(1, &g->fbo[k]);
    glDeleteRenderbuffers(1, &g->rb_color[k]);
    glDeleteRenderbuffers(1, &g->rb_depth[k]);
  }
  g->fbo[k] = g->rb_color[k] = g->rb_depth[k] = 0;
}

/* Makes framebuffer k of one tile with `samples` samples. 0 ok. */
static int make_fbo(cd_gl *g, int k, int samples) {
  glGenFramebuffers(1, &g->fbo[k]);
  glGenRenderbuffers(1, &g->rb_color[k]);
  glGenRenderbuffers(1, &g->rb_depth[k]);
  glBindRenderbuffer(GL_RENDERBUFFER, g->rb_color[k]);
  glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_RGBA8, TILE_W, TILE_H);
  glBindRenderbuffer(GL_RENDERBUFFER, g->rb_depth[k]);
  glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_DEPTH_COMPONENT24, TILE_W, TILE_H);
  glBindFramebuffer(GL_FRAMEBUFFER, g->fbo[k]);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, g->rb_color[k]);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, g->rb_depth[k]);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE) return 0;
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  drop_fbo(g, k);
  return -1;
}

/* Binds the context to this thread on a w x h buffer, and makes the
 * framebuffer where all drawing happens (with its own depth buffer;
 * OSMesa's buffer only receives the resolved picture): multisampled, or
 * plain for the frames of videos (fast = 1: 4x MSAA doubles a frame's
 * cost, render/README.md). Each has the fixed size of one tile: making a
 * new size costs 100-250 ms in llvmpipe (against 20-30 ms a frame), and a
 * 4096 x 4096 one would hold 540 MB; larger pictures are drawn tile by
 * tile. 0 ok. */
static int bind(cd_gl *g, int w, int h, int fast) {
  if ((size_t)w * h > (size_t)g->w * g->h || !g->buf) {
    unsigned char *b = realloc(g->buf, (size_t)w * h * 4);
    if (!b) return -1;
    g->buf = b;
    g->w = w;
    g->h = h;
  }
  if (!OSMesaMakeCurrent(g->ctx, g->buf, GL_UNSIGNED_BYTE, w, h)) return -1;
  OSMesaPixelStore(OSMESA_Y_UP, 0);
  int k = fast ? 1 : 0;
  if (!g->fbo[k]) {
    if (make_fbo(g, k, fast ? 0 : g->samples)) {
      if (fast || g->samples == 0) return -1;
      g->samples = 0; /* try once more without anti-aliasing rather than fail */
      if (make_fbo(g, 0, 0)) return -1;
    }
  }
  glBindFramebuffer(GL_FRAMEBUFFER, g->fbo[k]);
  return 0;
}

/* Gives back the colour buffer if it is larger than two tiles (a big
 * picture once should not keep its memory; up to 1920 x 1080 stays). */
void cd_gl_trim(cd_gl *g) {
  if ((size_t)g->w * g->h > 2 * (size_t)TILE_W * TILE_H) {
    free(g->buf);
    g->buf = NULL;
    g->w = g->h = 0;
  }
}

/* Warm-up scene: one shape of each kind, solid and ghosted, so that the
 * llvmpipe shader variants are compiled here and not in the first picture. */
static void warm_up(cd_gl *g) {
  cd_scene s;
  cd_scene_init(&s);
  cd_shape sh[7];
  memset(sh, 0, sizeof sh);
  static const double I[12] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};
  for (int k = 0; k < 7; k++) {
    memcpy(sh[k].M, I, sizeof I);
    sh[k].size[0] = sh[k].size[1] = sh[k].size[2] = 0.5;
    sh[k].color[0] = sh[k].color[1] = sh[k].color[2] = 0.5f;
    sh[k].color[3] = 1;
    sh[k].width = 0.05;
  }
  sh[0].kind = CD_SH_GROUND;
  sh[1].kind = CD_SH_BOX;
  sh[2].kind = CD_SH_CYLINDER;
  sh[3].kind = CD_SH_SPHERE;
  sh[4].kind = CD_SH_SPRING;
  sh[5].kind = CD_SH_SPHERE;
  sh[5].color[3] = 0.3f;
  sh[6].kind = CD_SH_BOX;
  sh[6].color[3] = 0.3f;
  s.sh = sh;
  s.nsh = 7;
  double f[3], u[3], lo[3] = {-1, -1, -1}, hi[3] = {1, 1, 1};
  cd_view_dirs("iso", f, u);
  /* at the default size of the 3D pictures, so that the framebuffer is
   * made here too */
  cd_camera_fit(&s.cam, f, u, lo, hi, 1280, 960);
  const unsigned char *px;
  cd_gl_draw(g, &s, &px);
}

/* New context (4.5 compatibility, fixed-function) with meshes and AA. */
cd_gl *cd_gl_new(void) {
  cd_gl *g = calloc(1, sizeof *g);
  if (!g) return NULL;
  g->ctx = OSMesaCreateContextExt(OSMESA_RGBA, 0, 0, 0, NULL); /* depth lives in the FBO */
  g->samples = AA_SAMPLES;
  g->nkept = -1;
  if (!g->ctx || cd_mesh_cube(&g->cube) || cd_mesh_cylinder(&g->cyl) || cd_mesh_sphere(&g->sph) ||
      cd_mesh_cone(&g->cone)) {
    cd_gl_free(g);
    return NULL;
  }
  warm_up(g);
  return g;
}

/* Frees the context, its framebuffer and buffers (NULL is fine). */
void cd_gl_free(cd_gl *g) {
  if (!g) return;
  if (g->ctx) {
    if (g->buf && OSMesaMakeCurrent(g->ctx, g->buf, GL_UNSIGNED_BYTE, g->w, g->h)) {
      drop_fbo(g, 0);
      drop_fbo(g, 1);
    }
    OSMesaMakeCurrent(NULL, NULL, 0, 0, 0); /* unbind before destroying */
    OSMesaDestroyContext(g->ctx);
  }
  free(g->buf);
  free(g->cube.v);
  free(g->cyl.v);
  free(g->sph.v);
  free(g->cone.v);
  cd_buf_free(&g->scratch);
  cd_buf_free(&g->kept);
  free(g);
}

/* ------------------------------------------------------------- drawing */
/* Multiplies the modelview by a 3x4 row-major frame. */
static void mult_frame(const double M[12]) {
  double m[16] = {M[0], M[4], M[8],  0, M[1], M[5], M[9],  0,
                  M[2], M[6], M[10], 0, M[3], M[7], M[11], 1};
  glMultMatrixd(m);
}

/* Draws an interleaved normal+position array. */
static void draw_mesh(const float *v, int n) {
  glNormalPointer(GL_FLOAT, 6 * sizeof(float), v);
  glVertexPointer(3, GL_FLOAT, 6 * sizeof(float), v + 3);
  glDrawArrays(GL_TRIANGLES, 0, n);
}

/* Ground: a lit plane, then its grid lines just above it. */
static void draw_ground(cd_gl *g, const cd_shape *h) {
  double hx = h->size[0], hy = h->size[1], st = h->size[2];
  glPushMatrix();
  mult_frame(h->M);
  glPushMatrix();
  glScaled(2 * hx, 2 * hy, 1e-3);
  glTranslated(0, 0, -0.5);
  glColor4fv(h->color);
  glEnable(GL_POLYGON_OFFSET_FILL);
  glPolygonOffset(1.0f, 1.0f);
  draw_mesh(g->cube.v, g->cube.n);
  glDisable(GL_POLYGON_OFFSET_FILL);
  glPopMatrix();
  int nx = (int)floor(2 * hx / st + 0.5), ny = (int)floor(2 * hy / st + 0.5);
  float *p = scratch(g, (size_t)(nx + ny + 2) * 2 * 3);
  if (p) {
    int n = 0;
    for (int i = 0; i <= nx; i++) {
      float x = (float)(-hx + i * st);
      p[3 * n] = x, p[3 * n + 1] = (float)-hy, p[3 * n + 2] = 0, n++;
      p[3 * n] = x, p[3 * n + 1] = (float)hy, p[3 * n + 2] = 0, n++;
    }
    for (int i = 0; i <= ny; i++) {
      float y = (float)(-hy + i * st);
      p[3 * n] = (float)-hx, p[3 * n + 1] = y, p[3 * n + 2] = 0, n++;
      p[3 * n] = (float)hx, p[3 * n + 1] = y, p[3 * n + 2] = 0, n++;
    }
    glDisable(GL_LIGHTING);
    glDisableClientState(GL_NORMAL_ARRAY);
    glColor4f(0.74f, 0.75f, 0.76f, 1);
    glLineWidth(1.0f);
    glVertexPointer(3, GL_FLOAT, 0, p);
    glDrawArrays(GL_LINES, 0, n);
    glEnableClientState(GL_NORMAL_ARRAY);
    glEnable(GL_LIGHTING);
  }
  glPopMatrix();
}

/* One shape with the current state (lighting on). */
static void draw_shape(cd_gl *g, const cd_shape *h) {
  glColor4fv(h->color);
  switch (h->kind) {
  case CD_SH_GROUND: draw_ground(g, h); return;
  default: break;
  }
  glPushMatrix();
  mult_frame(h->M);
  switch (h->kind) {
  case CD_SH_BOX:
    glScaled(h->size[0], h->size[1], h->size[2]);
    draw_mesh(g->cube.v, g->cube.n);
    break;
  case CD_SH_CYLINDER:
    glScaled(h->size[0], h->size[0], h->size[1]);
    draw_mesh(g->cyl.v, g->cyl.n);
    break;
  case CD_SH_CONE:
    glScaled(h->size[0], h->size[0], h->size[1]);
    draw_mesh(g->cone.v, g->cone.n);
    break;
  case CD_SH_SPHERE:
    glScaled(h->size[0], h->size[0], h->size[0]);
    draw_mesh(g->sph.v, g->sph.n);
    break;
  case CD_SH_SPRING: {
    float *p = scratch(g, cd_mesh_spring_floats(h->size[2]));
    int n = p ? cd_mesh_spring(p, h->size[0], h->size[1], h->size[2], h->width) : 0;
    if (n > 0) draw_mesh(p, n);
    break;
  }
  default: break;
  }
  glPopMatrix();
}

/* Camera: the orthographic projection of the picture's pixels x0..x1,
 * y0..y1 (from the bottom left) and the view matrix of the cd_camera. */
static void set_camera(const cd_camera *c, int x0, int y0, int x1, int y1) {
  glMatrixMode(GL_PROJECTION);
  glLoadIdentity();
  double sx = 2 * c->hw / c->width, sy = 2 * c->hh / c->height;
  glOrtho(-c->hw + sx * x0, -c->hw + sx * x1, -c->hh + sy * y0, -c->hh + sy * y1, c->dnear,
          c->dfar);
  glMatrixMode(GL_MODELVIEW);
  const double *r = c->r, *u = c->u, *f = c->f, *e = c->c;
  double m[16] = {r[0],
                  u[0],
                  -f[0],
                  0,
                  r[1],
                  u[1],
                  -f[1],
                  0,
                  r[2],
                  u[2],
                  -f[2],
                  0,
                  -(r[0] * e[0] + r[1] * e[1] + r[2] * e[2]),
                  -(u[0] * e[0] + u[1] * e[1] + u[2] * e[2]),
                  (f[0] * e[0] + f[1] * e[1] + f[2] * e[2]),
                  1};
  glLoadMatrixd(m);
}

/* Lights fixed to the camera: a key light from the upper left, a fill
 * light from the right, ambient for the shadowed sides. */
static void set_lights(void) {
  static const GLfloat key_dir[4] = {-0.45f, 0.65f, 0.62f, 0}, key_d[4] = {0.62f, 0.62f, 0.60f, 1};
  static const GLfloat fill_dir[4] = {0.7f, -0.1f, 0.7f, 0}, fill_d[4] = {0.22f, 0.23f, 0.25f, 1};
  static const GLfloat amb[4] = {0.36f, 0.36f, 0.37f, 1}, spec[4] = {0.18f, 0.18f, 0.18f, 1};
  static const GLfloat zero[4] = {0, 0, 0, 1};
  glMatrixMode(GL_MODELVIEW);
  glPushMatrix();
  glLoadIdentity();
  glLightfv(GL_LIGHT0, GL_POSITION, key_dir);
  glLightfv(GL_LIGHT0, GL_DIFFUSE, key_d);
  glLightfv(GL_LIGHT0, GL_SPECULAR, spec);
  glLightfv(GL_LIGHT0, GL_AMBIENT, zero);
  glLightfv(GL_LIGHT1, GL_POSITION, fill_dir);
  glLightfv(GL_LIGHT1, GL_DIFFUSE, fill_d);
  glLightfv(GL_LIGHT1, GL_SPECULAR, zero);
  glLightfv(GL_LIGHT1, GL_AMBIENT, zero);
  glPopMatrix();
  glLightModelfv(GL_LIGHT_MODEL_AMBIENT, amb);
  glMaterialfv(GL_FRONT_AND_BACK, GL_SPECULAR, spec);
  glMaterialf(GL_FRONT_AND_BACK, GL_SHININESS, 24.0f);
  glColorMaterial(GL_FRONT_AND_BACK, GL_AMBIENT_AND_DIFFUSE);
  glEnable(GL_COLOR_MATERIAL);
  glEnable(GL_LIGHT0);
  glEnable(GL_LIGHT1);
  glEnable(GL_LIGHTING);
  glEnable(GL_NORMALIZE);
}

/* Resolves (or, plain, copies) the tile's pixels x0.., y0.. (tw x th) of
 * framebuffer fbo into OSMesa's buffer. Only the spans of each band, where
 * the scene has something: the resolve costs ~10 ms a full picture in
 * llvmpipe (render/README.md), and the rest is the background, the clear
 * colour, which a plain clear writes for ~0.3 ms; the same bytes as a
 * whole resolve (tested). */
static void resolve(GLuint fbo, int x0, int y0, int tw, int th, const int *sx0, const int *sx1) {
  glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
  if (!sx0) {
    glBlitFramebuffer(0, 0, tw, th, x0, y0, x0 + tw, y0 + th, GL_COLOR_BUFFER_BIT, GL_NEAREST);
    return;
  }
  glEnable(GL_SCISSOR_TEST);
  glScissor(x0, y0, tw, th);
  glClear(GL_COLOR_BUFFER_BIT);
  glDisable(GL_SCISSOR_TEST); /* the scissor would cut the blits too */
  for (int b = y0 / BAND; b * BAND < y0 + th; b++) {
    const int r0 = b * BAND > y0 ? b * BAND : y0,
              r1 = (b + 1) * BAND < y0 + th ? (b + 1) * BAND : y0 + th;
    const int a = sx0[b] > x0 ? sx0[b] : x0, z = sx1[b] < x0 + tw ? sx1[b] : x0 + tw;
    if (a < z)
      glBlitFramebuffer(a - x0, r0 - y0, z - x0, r1 - y0, a, r0, z, r1, GL_COLOR_BUFFER_BIT,
                        GL_NEAREST);
  }
}

/* Is shape h drawn in the solid pass? */
static int solid(const cd_shape *h) { return h->color[3] >= 1 && h->kind != CD_SH_POLYLINE; }

/* Are n bytes the same (numbers compared bit for bit: -0 is not 0, a NaN
 * is itself)? */
static int same_bits(const void *a, const void *b, size_t n) { return memcmp(a, b, n) == 0; }

/* Are two shapes the same, bit for bit (the padding aside)? */
static int same_shape(const cd_shape *a, const cd_shape *b) {
  return a->kind == b->kind && a->part == b->part && a->body == b->body && a->first == b->first &&
         a->count == b->count && same_bits(a->M, b->M, sizeof a->M) &&
         same_bits(a->size, b->size, sizeof a->size) &&
         same_bits(&a->width, &b->width, sizeof a->width) &&
         same_bits(a->color, b->color, sizeof a->color);
}

/* Are two cameras the same, bit for bit? */
static int same_camera(const cd_camera *a, const cd_camera *b) {
  return a->width == b->width && a->height == b->height && same_bits(a->c, b->c, sizeof a->c) &&
         same_bits(a->r, b->r, sizeof a->r) && same_bits(a->u, b->u, sizeof a->u) &&
         same_bits(a->f, b->f, sizeof a->f) && same_bits(&a->hw, &b->hw, sizeof a->hw) &&
         same_bits(&a->hh, &b->hh, sizeof a->hh) &&
         same_bits(&a->dnear, &b->dnear, sizeof a->dnear) &&
         same_bits(&a->dfar, &b->dfar, sizeof a->dfar);
}

/* Does the framebuffer hold exactly the solid pass of s (same camera, same
 * solids in the same order, bit for bit)? */
static int holds_solids(const cd_gl *g, const cd_scene *s) {
  if (g->nkept < 0 || g->kept_fast != s->fast || !same_camera(&g->kept_cam, &s->cam)) return 0;
  const cd_shape *k = (const cd_shape *)(const void *)g->kept.p;
  int j = 0;
  for (int i = 0; i < s->nsh; i++)
    if (solid(&s->sh[i]) && (j >= g->nkept || !same_shape(&k[j++], &s->sh[i]))) return 0;
  return j == g->nkept;
}

/* Remembers the solids of s as what the framebuffer holds, or nothing
 * (ghosts drawn over them, several tiles, no memory). */
static void keep_solids(cd_gl *g, const cd_scene *s, int reusable) {
  g->nkept = -1;
  g->kept.oom = 0;
  if (!reusable || !cd_buf_room(&g->kept, sizeof(cd_shape) * (size_t)s->nsh)) return;
  cd_shape *k = (cd_shape *)(void *)g->kept.p;
  int n = 0;
  for (int i = 0; i < s->nsh; i++)
    if (solid(&s->sh[i])) k[n++] = s->sh[i];
  g->nkept = n;
  g->kept_cam = s->cam;
  g->kept_fast = s->fast;
}

/* Draws one tile (pixels x0.., y0.. from the bottom left, tw x th) of the
 * scene into the framebuffer's corner: opaque shapes (unless `held`: the
 * framebuffer holds them already), then ghosts blended over them; then
 * resolves it (spans sx0..sx1 per band, or all if NULL). */
static void draw_tile(cd_gl *g, const cd_scene *s, int x0, int y0, int tw, int th, const int *sx0,
                      const int *sx1, int held) {
  const GLuint fbo = g->fbo[s->fast ? 1 : 0];
  glBindFramebuffer(GL_FRAMEBUFFER, fbo);
  glViewport(0, 0, tw, th);
  glClearColor(1, 1, 1, 1);
  glClearDepth(1.0);
  if (!held) {
    glEnable(GL_SCISSOR_TEST); /* clear only the tile's corner of the framebuffer */
    glScissor(0, 0, tw, th);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glDisable(GL_SCISSOR_TEST);
  }
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LEQUAL);
  glEnable(GL_CULL_FACE); /* every mesh is closed and wound counter-clockwise outward */
  glCullFace(GL_BACK);
  glDisable(GL_BLEND);
  glDepthMask(GL_TRUE);
  glShadeModel(GL_SMOOTH);
  if (g->samples > 1 && !s->fast)
    glEnable(GL_MULTISAMPLE);
  else
    glDisable(GL_MULTISAMPLE);
  set_camera(&s->cam, x0, y0, x0 + tw, y0 + th);
  set_lights();
  glEnableClientState(GL_VERTEX_ARRAY);
  glEnableClientState(GL_NORMAL_ARRAY);
  for (int k = 0; k < s->nsh && !held; k++) /* solids; paths are the overlay's */
    if (solid(&s->sh[k])) draw_shape(g, &s->sh[k]);
  int any_ghost = 0;
  for (int k = 0; k < s->nsh; k++) any_ghost |= s->sh[k].color[3] < 1;
  if (any_ghost) { /* ghosts: blended over everything, not hiding each other */
    glEnable(GL_BLEND);
    glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    glDepthMask(GL_FALSE);
    for (int k = 0; k < s->nsh; k++)
      if (s->sh[k].color[3] < 1 && s->sh[k].kind != CD_SH_POLYLINE) draw_shape(g, &s->sh[k]);
    glDepthMask(GL_TRUE);
    glDisable(GL_BLEND);
  }
  glDisableClientState(GL_NORMAL_ARRAY);
  glDisableClientState(GL_VERTEX_ARRAY);
  /* resolve the samples into the tile's place in OSMesa's buffer */
  resolve(fbo, x0, y0, tw, th, sx0, sx1);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
}

/* Draws the scene tile by tile (one tile up to 1280 x 960). */
int cd_gl_draw(cd_gl *g, const cd_scene *s, const unsigned char **rgba) {
  int w = s->cam.width, h = s->cam.height, sx0[NBAND_MAX], sx1[NBAND_MAX];
  const int nb = (h + BAND - 1) / BAND;
  if (bind(g, w, h, s->fast) || nb > NBAND_MAX) {
    g->nkept = -1;
    return -1;
  }
  if (!s->whole) cd_scene_spans(s, BAND, nb, sx0, sx1);
  const int one_tile = w <= TILE_W && h <= TILE_H, held = one_tile && holds_solids(g, s);
  int ghosts = 0;
  for (int k = 0; k < s->nsh; k++) ghosts |= s->sh[k].color[3] < 1;
  for (int y0 = 0; y0 < h; y0 += TILE_H)
    for (int x0 = 0; x0 < w; x0 += TILE_W)
      draw_tile(g, s, x0, y0, w - x0 < TILE_W ? w - x0 : TILE_W, h - y0 < TILE_H ? h - y0 : TILE_H,
                s->whole ? NULL : sx0, s->whole ? NULL : sx1, held);
  keep_solids(g, s, one_tile && !ghosts);
  glFinish();
  if (glGetError() != GL_NO_ERROR) {
    g->nkept = -1;
    return -1;
  }
  *rgba = g->buf;
  return 0;
}
