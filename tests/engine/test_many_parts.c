/* A crane of many parts runs: the reference crane with 40 SDEs, 300
 * tracked points, 300 loads and names of 300 bytes (the engine sizes
 * everything from the spec). Its result names every part, and its energy
 * balance closes as the reference crane's does. */
#include <cJSON.h>
#include <stdlib.h>
#include <string.h>

#include "test.h"
#include "util.h"

TEST(many_parts_crane_runs_and_names_every_part) {
  char longname[301];
  memset(longname, 'p', 300);
  longname[300] = 0;
  char *json = tu_many_parts_json(6, 40, 300, 300, longname);
  CHECK(json != NULL);
  if (!json) return;
  cd_model *m = tu_model_from_json(json);
  free(json);
  CHECK(m != NULL);
  if (!m) return;
  const cd_spec *s = cd_model_spec(m);
  CHECK(s->nsde == 40 && s->npoint == 300 && s->nload == 300);
  cd_data *d = cd_data_new(m);
  cd_result r;
  const cd_status st = cd_simulate(m, d, &r, NULL);
  CHECK_MSG(st == CD_OK, "%s", r.failure.message);
  CHECK(r.npoint == 300 && r.nsde == 40 && r.summary.point_excursion[299] > 0);
  const double rel = r.summary.energy_balance_error / r.summary.energy_scale;
  CHECK_MSG(rel < 1e-4, "energy balance %.3g of the energy moved", rel);
  cd_json_opts o = {0, 1};
  size_t len = 0;
  char *text = cd_result_json(m, &r, &o, &len);
  cJSON *root = text ? cJSON_Parse(text) : NULL;
  CHECK(root != NULL);
  const cJSON *pts = cJSON_GetObjectItem(root, "points");
  const cJSON *sum = cJSON_GetObjectItem(root, "summary");
  const cJSON *sdes = cJSON_GetObjectItem(sum, "sdes");
  CHECK(cJSON_GetArraySize(pts) == 300 && cJSON_GetObjectItem(pts, longname) != NULL);
  CHECK(cJSON_GetArraySize(sdes) == 40 && cJSON_GetObjectItem(sdes, longname) != NULL);
  /* the CSV's header names the long point too */
  char *csv = cd_result_csv(m, &r, &len);
  CHECK(csv && strstr(csv, longname) != NULL);
  free(csv);
  cJSON_Delete(root);
  free(text);
  cd_result_free(&r);
  cd_data_free(d);
  cd_model_free(m);
}
