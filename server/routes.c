/* The route table and the URL matcher. The dispatcher, the Allow header and
 * the OpenAPI test all read this one table. */
#include "cdserver.h"

#include <string.h>

static const cd_route routes[] = {
    {"/api/v1/health", CD_M_GET | CD_M_HEAD, CD_ROUTE_HEALTH, 0, 0},
    {"/api/v1/examples", CD_M_GET | CD_M_HEAD, CD_ROUTE_EXAMPLES, 1, 0},
    {"/api/v1/examples/{name}", CD_M_GET | CD_M_HEAD, CD_ROUTE_EXAMPLE, 1, 0},
    {"/api/v1/validate", CD_M_POST, CD_ROUTE_VALIDATE, 1, 0},
    {"/api/v1/simulations", CD_M_POST, CD_ROUTE_SIMULATIONS, 1, 0},
    {"/api/v1/simulations/{id}", CD_M_GET | CD_M_HEAD, CD_ROUTE_SIMULATION, 1, 0},
    {"/api/v1/simulations/{id}/images/{name}.png", CD_M_GET | CD_M_HEAD, CD_ROUTE_IMAGE, 1, 0},
    {"/api/v1/simulations/{id}/result.csv", CD_M_GET | CD_M_HEAD, CD_ROUTE_CSV, 1, 0},
    {"/api/v1/simulations/{id}/modes", CD_M_GET | CD_M_HEAD, CD_ROUTE_MODES, 1, 0},
    {"/api/v1/simulations/{id}/modes/{k}.png", CD_M_GET | CD_M_HEAD, CD_ROUTE_MODE_IMAGE, 1, 0},
    {"/api/v1/simulations/{id}/modes/{k}.mp4", CD_M_GET | CD_M_HEAD, CD_ROUTE_MODE_VIDEO, 1, 0},
    {"/api/v1/simulations/{id}/modes/{k}.webm", CD_M_GET | CD_M_HEAD, CD_ROUTE_MODE_VIDEO, 1, 0},
    {"/api/v1/simulations/{id}/animation.mp4", CD_M_GET | CD_M_HEAD, CD_ROUTE_ANIMATION, 1, 0},
    {"/api/v1/simulations/{id}/animation.webm", CD_M_GET | CD_M_HEAD, CD_ROUTE_ANIMATION, 1, 0},
    {"/api/v1/simulations/{id}/scene.glb", CD_M_GET | CD_M_HEAD, CD_ROUTE_SCENE, 1, 0},
    {"/api/v1/studies", CD_M_POST, CD_ROUTE_STUDIES, 1, 0},
    {"/api/v1/studies/{id}", CD_M_GET | CD_M_HEAD, CD_ROUTE_STUDY, 1, 0},
    {"/api/v1/studies/{id}/images/{name}.png", CD_M_GET | CD_M_HEAD, CD_ROUTE_STUDY_IMAGE, 1, 0},
    {"/api/v1/studies/{id}/variants/{k}", CD_M_GET | CD_M_HEAD, CD_ROUTE_STUDY_VARIANT, 1, 0},
    {"/api/v1/studies/{id}/result.csv", CD_M_GET | CD_M_HEAD, CD_ROUTE_STUDY_CSV, 1, 0},
    {"/api/v1/reports", CD_M_POST, CD_ROUTE_REPORTS, 1, 0},
    {"/api/v1/openapi.json", CD_M_GET | CD_M_HEAD, CD_ROUTE_OPENAPI, 1, 0},
    {"/api/v1/schemas/{name}.json", CD_M_GET | CD_M_HEAD, CD_ROUTE_SCHEMA, 1, 0},
    {"/metrics", CD_M_GET | CD_M_HEAD, CD_ROUTE_METRICS, 1, 0},
    /* the page and its assets are public: a browser must load the page
     * before it can send a token */
    {"/", CD_M_GET | CD_M_HEAD, CD_ROUTE_STATIC, 0, 0},
    {"/{path}", CD_M_GET | CD_M_HEAD, CD_ROUTE_STATIC, 0, 1},
};
enum { NROUTES = sizeof routes / sizeof routes[0] };

/* The table. */
const cd_route *cd_http_routes(int *n) {
  *n = NROUTES;
  return routes;
}

/* Matches one template against url; fills par. */
static int match_one(const cd_route *r, const char *url, char par[2][128]) {
  const char *t = r->pattern, *u = url;
  int np = 0;
  while (*t && *u) {
    if (*t == '{') {
      const char *close = strchr(t, '}');
      const char *suffix = close + 1; /* literal after the parameter */
      size_t sl = strcspn(suffix, "/");
      size_t ul = r->tail && !suffix[0] ? strlen(u) : strcspn(u, "/");
      if (ul <= sl || strncmp(u + ul - sl, suffix, sl) != 0) return 0;
      size_t vl = ul - sl;
      if (np >= 2 || vl >= 128) return 0;
      memcpy(par[np], u, vl);
      par[np][vl] = 0;
      np++;
      t = suffix + sl;
      u += ul;
      continue;
    }
    if (*t != *u) return 0;
    t++;
    u++;
  }
  return !*t && !*u;
}

/* First route that matches url. The catch-all static route never takes
 * API paths, so an unknown /api/ path is a 404 problem, not a file. */
const cd_route *cd_http_match(const char *url, char par[2][128]) {
  for (int i = 0; i < NROUTES; i++) {
    if (routes[i].tail && (strncmp(url, "/api/", 5) == 0 || strcmp(url, "/api") == 0)) continue;
    if (match_one(&routes[i], url, par)) return &routes[i];
  }
  return NULL;
}

/* Allow header value of a method set. */
const char *cd_http_allow(unsigned m) {
  static const char *const tab[16] = {
      "OPTIONS",       "GET, OPTIONS",       "POST, OPTIONS",       "GET, POST, OPTIONS",
      "HEAD, OPTIONS", "GET, HEAD, OPTIONS", "POST, HEAD, OPTIONS", "GET, POST, HEAD, OPTIONS",
      "OPTIONS",       "GET, OPTIONS",       "POST, OPTIONS",       "GET, POST, OPTIONS",
      "HEAD, OPTIONS", "GET, HEAD, OPTIONS", "POST, HEAD, OPTIONS", "GET, POST, HEAD, OPTIONS"};
  return tab[m & 15];
}
