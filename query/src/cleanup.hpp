// Files to remove if the process is killed (SIGTERM from mpirun when another rank dies, SIGINT):
// scratch files and temporary outputs. The registry is a fixed array of fixed buffers so that the
// signal handler only calls unlink(), which is async-signal-safe.
#pragma once

#include <filesystem>

namespace metacell::query::cleanup {

// Returns a slot number, or -1 when the registry is full (the file is then simply not covered).
int add(const std::filesystem::path& path);
void forget(int slot);
// Installs handlers for SIGTERM, SIGINT, SIGHUP and SIGPIPE that unlink every registered file and
// then die of the same signal.
void install_signal_handlers();

}  // namespace metacell::query::cleanup
