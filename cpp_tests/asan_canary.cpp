// Run only in the AddressSanitizer build: a heap overflow that ASan must report, which shows that
// the sanitizer flags reach the test programs (ctest expects "AddressSanitizer" in the output).
#include <cstdio>

int main(int argc, char**) {
  volatile int n = 7 + argc;  // 8, hidden from the compiler
  int* a = new int[8];
  a[n] = 1;  // one past the end
  const int v = a[n];
  delete[] a;
  std::printf("asan_canary: the overflow was not detected (%d)\n", v);
  return 0;
}
