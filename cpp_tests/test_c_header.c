/* The C header from plain C: <octobatch/octobatch.h> compiles as C11 with -Wall -Wextra -Werror
 * -pedantic, and a tiny scan goes through the C ABI (updater, batch, keys, stats, key math). */
#include <octobatch/octobatch.h>

#include <stdio.h>
#include <string.h>

static int failures = 0;

#define CHECK(cond)                                                            \
  do {                                                                         \
    if (!(cond)) {                                                             \
      fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
      ++failures;                                                              \
    }                                                                          \
  } while (0)

#define CHECK_OK(call)                                                                     \
  do {                                                                                     \
    ob_status s_ = (call);                                                                 \
    if (s_ != OB_OK) {                                                                     \
      fprintf(stderr, "%s:%d: %s: %s (%s)\n", __FILE__, __LINE__, #call, ob_status_str(s_), \
              ob_last_error_message());                                                    \
      ++failures;                                                                          \
    }                                                                                      \
  } while (0)

int main(void) {
  /* Four points around a sensor at (0.05, 0.05, 0.05), 0.1 m cells. */
  const float xyz[4][3] = {{1.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f}, {0.0f, 0.0f, 1.0f}, {-1.0f, -1.0f, 0.5f}};
  const float origin[3] = {0.05f, 0.05f, 0.05f};
  ob_options options = ob_options_default();
  ob_update_params params = ob_update_params_default();
  ob_updater *updater = NULL;
  ob_batch *batch = NULL;
  ob_batch_stats stats;
  const ob_key *free_keys = NULL, *occupied_keys = NULL;
  size_t n_free = 0, n_occupied = 0;
  double resolution = 0.0;
  ob_key key;
  float centre[3];

  CHECK(strcmp(ob_version_string(), OCTOBATCH_VERSION_STRING) == 0);
  CHECK(strcmp(ob_status_str(OB_OUT_OF_RANGE), "OB_OUT_OF_RANGE") == 0);
  CHECK(sizeof(ob_key) == 6);

  options.threads = 2;
  options.method = OB_METHOD_AUTO;
  CHECK_OK(ob_updater_new(0.1, &options, &updater));
  CHECK_OK(ob_batch_new(&batch));
  if (updater == NULL || batch == NULL) {
    fprintf(stderr, "cannot create an updater and a batch\n");
    return 1;
  }
  CHECK_OK(ob_updater_resolution(updater, &resolution));
  CHECK(resolution == 0.1);

  params.maxrange = 5.0;
  CHECK_OK(ob_updater_compute_update(updater, &xyz[0][0], 4, origin, NULL, &params, batch));
  CHECK_OK(ob_batch_free_cells(batch, &free_keys, &n_free));
  CHECK_OK(ob_batch_occupied_cells(batch, &occupied_keys, &n_occupied));
  CHECK_OK(ob_batch_get_stats(batch, &stats));
  CHECK(n_occupied == 4 && occupied_keys != NULL);
  CHECK(n_free > 20 && free_keys != NULL);
  CHECK(stats.points == 4 && stats.rays == 4 && stats.skipped_points == 0);
  CHECK(stats.free_keys == n_free && stats.occupied_keys == n_occupied);

  /* The end point (1, 0, 0) is one of the occupied keys, and its centre maps back to it. */
  CHECK_OK(ob_updater_coord_to_key(updater, xyz[0], &key));
  {
    size_t i;
    int found = 0;
    for (i = 0; i < n_occupied; ++i) {
      if (memcmp(&occupied_keys[i], &key, sizeof key) == 0) found = 1;
    }
    CHECK(found);
  }
  CHECK(key.k[0] == OB_TREE_MAX_VAL + 10 && key.k[1] == OB_TREE_MAX_VAL && key.k[2] == OB_TREE_MAX_VAL);
  CHECK_OK(ob_updater_key_to_coord(updater, key, centre));
  CHECK(centre[0] > 1.0f && centre[0] < 1.1f);

  /* A failure from C: a status and a message, no crash. */
  CHECK(ob_updater_compute_update(updater, NULL, 4, origin, NULL, NULL, batch) == OB_NULL_ARGUMENT);
  CHECK(ob_last_error_message()[0] != '\0');

  ob_batch_free(batch);
  ob_updater_free(updater);
  ob_batch_free(NULL);
  ob_updater_free(NULL);

  if (failures) {
    fprintf(stderr, "test_c_header: %d checks failed\n", failures);
    return 1;
  }
  printf("test_c_header: OK (%lu free, %lu occupied keys)\n", (unsigned long)n_free,
         (unsigned long)n_occupied);
  return 0;
}
