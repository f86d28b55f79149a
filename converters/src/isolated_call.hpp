// isolated_call.hpp — runs work in a fork()ed child process, for third-party code that can take the
// process down on input it refuses (TetGen 1.5.0 crashes while unwinding from its own errors). The
// child sends its result through a pipe and _exit()s; the caller only ever sees bytes or a failure.
#pragma once

#include <functional>
#include <string>
#include <string_view>

namespace metacell::detail {

// Sends bytes to the parent; the work may call it any number of times.
using IsolatedWriter = std::function<void(std::string_view)>;
using IsolatedWork = std::function<void(const IsolatedWriter&)>;

struct IsolatedResult {
  bool ok = false;
  std::string bytes;    // everything the work wrote, when ok
  std::string failure;  // otherwise: the work's exception message, or how its process ended
};

// Runs work(writer) in a child process and waits for it. ok only when the work returned and the
// child reported so completely; an exception from the work gives its what(); a child that died by
// a signal or exited without reporting gives a description of that. Throws std::system_error when
// no child process can be made.
IsolatedResult run_isolated(const IsolatedWork& work);

}  // namespace metacell::detail
