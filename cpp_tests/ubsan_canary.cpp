// Run only in the UndefinedBehaviorSanitizer build: a signed overflow that UBSan must report,
// which shows that the sanitizer flags reach the test programs (ctest expects UBSan's message).
#include <climits>
#include <cstdio>

int main(int argc, char**) {
  volatile int big = INT_MAX - 1 + argc;  // INT_MAX, hidden from the compiler
  const int v = big + 1;                  // signed overflow
  std::printf("ubsan_canary: the overflow was not detected (%d)\n", v);
  return 0;
}
