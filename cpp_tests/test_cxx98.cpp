// Compiled as C++98 (the test_cxx98_error test), the C++ headers must stop at their #error that
// names the minimum standard, C++11, instead of failing with a page of errors.
#include <octobatch/octomap.hpp>
#include <octobatch/octobatch.hpp>

int main() { return 0; }
