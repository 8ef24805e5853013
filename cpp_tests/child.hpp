// test::inChild: runs part of a test in a fork()ed child, for what must not happen in the test
// process itself (a hang, a crash, a limit on memory). Used by test_fork and test_out_of_memory.
#pragma once

#include "common.hpp"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <exception>
#include <string>

namespace test {

/// Runs `child` in a fork()ed child under an alarm of `seconds`; true when it returned true.
/// A child that throws, crashes, aborts or hangs is a failure, named after `what`.
template <class F>
bool inChild(const std::string& what, F child, unsigned seconds = 60) {
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid < 0) {
    fail(what + ": fork failed");
    return false;
  }
  if (pid == 0) {
    alarm(seconds);
    int rc = 1;
    try {
      rc = child() ? 0 : 1;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: the child threw: %s\n", what.c_str(), e.what());
    }
    std::fflush(nullptr);
    _exit(rc);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  if (WIFSIGNALED(status)) {
    fail(str(what, ": the child was killed by signal ", WTERMSIG(status),
             WTERMSIG(status) == SIGALRM ? " (it hung)" : ""));
    return false;
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    fail(str(what, ": the child failed (exit status ", WEXITSTATUS(status), ")"));
    return false;
  }
  return true;
}

}  // namespace test
