/* A plugin (a shared library loaded with dlopen) that links octobatch's static library: it
 * works, and exports only its own function, none of octobatch's or Rust's symbols (the
 * plugin_static test, with load_plugin.c). */
#include <octobatch/octobatch.h>

#include <stddef.h>

/* The number of keys that a small scan gives, or -1 on failure. */
__attribute__((visibility("default"))) long plugin_keys(void) {
  const float xyz[2][3] = {{1.0f, 0.2f, 0.1f}, {-0.5f, 0.7f, 0.3f}};
  const float origin[3] = {0.05f, 0.05f, 0.05f};
  struct ob_options options = ob_options_default();
  struct ob_update_params params = ob_update_params_default();
  struct ob_updater* updater = NULL;
  struct ob_batch* batch = NULL;
  const ob_key* keys = NULL;
  size_t n_free = 0, n_occupied = 0;
  long result = -1;
  options.threads = 2;
  if (ob_updater_new(0.1, &options, &updater) == OB_OK && ob_batch_new(&batch) == OB_OK &&
      ob_updater_compute_update(updater, &xyz[0][0], 2, origin, NULL, &params, batch) == OB_OK &&
      ob_batch_free_cells(batch, &keys, &n_free) == OB_OK &&
      ob_batch_occupied_cells(batch, &keys, &n_occupied) == OB_OK)
    result = (long)(n_free + n_occupied);
  ob_batch_free(batch);
  ob_updater_free(updater);
  return result;
}
