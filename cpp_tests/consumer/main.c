/* The consumer's C program (linked with the static library, or with the flags of
 * `pkg-config --cflags --libs octobatch`): batches a tiny scan. Exit code 0 on success. */
#include <octobatch/octobatch.h>

#include <stdio.h>

int main(void) {
  const float xyz[3][3] = {{1.0f, 0.0f, 0.0f}, {0.0f, -1.5f, 0.2f}, {0.3f, 0.4f, 2.0f}};
  const float origin[3] = {0.05f, 0.05f, 0.05f};
  ob_options options = ob_options_default();
  ob_updater *updater = NULL;
  ob_batch *batch = NULL;
  ob_batch_stats stats;
  ob_status s;

  options.threads = 1;
  s = ob_updater_new(0.1, &options, &updater);
  if (s == OB_OK) s = ob_batch_new(&batch);
  if (s == OB_OK) s = ob_updater_compute_update(updater, &xyz[0][0], 3, origin, NULL, NULL, batch);
  if (s == OB_OK) s = ob_batch_get_stats(batch, &stats);
  if (s != OB_OK) {
    fprintf(stderr, "octobatch failed: %s: %s\n", ob_status_str(s), ob_last_error_message());
    ob_batch_free(batch);
    ob_updater_free(updater);
    return 1;
  }
  ob_batch_free(batch);
  ob_updater_free(updater);
  if (stats.rays != 3 || stats.occupied_keys != 3 || stats.free_keys < 10) {
    fprintf(stderr, "unexpected batch: %lu rays, %lu occupied, %lu free keys\n",
            (unsigned long)stats.rays, (unsigned long)stats.occupied_keys,
            (unsigned long)stats.free_keys);
    return 1;
  }
  printf("consumer (C, octobatch %s): OK, %lu free and %lu occupied keys\n", ob_version_string(),
         (unsigned long)stats.free_keys, (unsigned long)stats.occupied_keys);
  return 0;
}
