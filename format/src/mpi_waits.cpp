// Waiting for MPI messages without spinning.
//
// Open MPI busy-polls while a rank waits. The drivers' ranks wait for long stretches (a host
// between requests, a worker while the host welds), and on a machine with as many cores as ranks
// that spinning takes a core from the ranks doing the work. So waits poll with short sleeps that
// double up to 0.5 ms: at most that much latency is added per message.
#include <algorithm>
#include <chrono>
#include <thread>

#include "metacell/format.hpp"

namespace metacell::format {
namespace {

class Backoff {
 public:
  void pause() {
    std::this_thread::sleep_for(std::chrono::microseconds(sleep_us_));
    sleep_us_ = std::min(sleep_us_ * 2, 500);
  }

 private:
  int sleep_us_ = 20;
};

}  // namespace

int probe_politely(int source, int tag, MPI_Comm comm, MPI_Status& status) {
  Backoff backoff;
  for (;;) {
    int found = 0;
    if (const int rc = MPI_Iprobe(source, tag, comm, &found, &status); rc != MPI_SUCCESS) return rc;
    if (found) return MPI_SUCCESS;
    backoff.pause();
  }
}

int wait_politely(MPI_Request& request) {
  Backoff backoff;
  for (;;) {
    int done = 0;
    if (const int rc = MPI_Test(&request, &done, MPI_STATUS_IGNORE); rc != MPI_SUCCESS) return rc;
    if (done) return MPI_SUCCESS;
    backoff.pause();
  }
}

}  // namespace metacell::format
