/* Loads the plugin of plugin.c with dlopen and runs it (the plugin_static test): octobatch's
 * static library works inside a shared library that a program loads at run time. */
#include <dlfcn.h>
#include <stdio.h>

int main(int argc, char** argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: load_plugin <plugin.so>\n");
    return 2;
  }
  void* plugin = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
  if (plugin == NULL) {
    fprintf(stderr, "dlopen: %s\n", dlerror());
    return 1;
  }
  long (*keys)(void);
  *(void**)(&keys) = dlsym(plugin, "plugin_keys");
  if (keys == NULL) {
    fprintf(stderr, "dlsym: %s\n", dlerror());
    return 1;
  }
  const long n = keys();
  printf("plugin: %ld keys\n", n);
  dlclose(plugin);
  return n > 2 ? 0 : 1;
}
