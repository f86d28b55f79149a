// isolated_call.cpp — run_isolated (isolated_call.hpp). The pipe carries frames: a tag byte, the
// payload's length (8 bytes, host order: both ends are this process image) and the payload. The
// child ends with a "done" or an "error" frame; anything short of that is a child that died.
#include "isolated_call.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <exception>
#include <system_error>

namespace metacell::detail {
namespace {

enum class Tag : char { kData = 'D', kError = 'E', kDone = 'Z' };
constexpr std::size_t kHeaderSize = 1 + sizeof(std::uint64_t);
constexpr int kLostParentStatus = 121;  // the child's exit status when it cannot report

[[noreturn]] void throw_errno(const char* what) { throw std::system_error(errno, std::generic_category(), what); }

bool write_all(int fd, const char* data, std::size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

// Reads up to `size` bytes; fewer only at the end of the pipe.
std::size_t read_up_to(int fd, char* data, std::size_t size) {
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::read(fd, data + done, size - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw_errno("reading the isolated process's report");
    if (n == 0) break;
    done += static_cast<std::size_t>(n);
  }
  return done;
}

// In the child: a frame that cannot be sent means the parent is gone, so there is no one to tell.
void send_frame(int fd, Tag tag, std::string_view payload) {
  char header[kHeaderSize];
  header[0] = static_cast<char>(tag);
  const std::uint64_t length = payload.size();
  std::memcpy(header + 1, &length, sizeof length);
  if (!write_all(fd, header, sizeof header) || !write_all(fd, payload.data(), payload.size())) ::_exit(kLostParentStatus);
}

[[noreturn]] void run_child(int fd, pid_t parent, const IsolatedWork& work) {
  // Die with the parent (a fuzzer's timeout, a killed ingest) instead of computing on for no one.
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (::getppid() != parent) ::_exit(kLostParentStatus);
  // A crash ends the child by its signal, quietly: no core file, and none of the sanitizers' or the
  // fuzzer's crash handlers (the parent reports the signal).
  const rlimit no_core{0, 0};
  ::setrlimit(RLIMIT_CORE, &no_core);
  for (int signal_number : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT, SIGTRAP}) ::signal(signal_number, SIG_DFL);
  try {
    work([fd](std::string_view bytes) { send_frame(fd, Tag::kData, bytes); });
    send_frame(fd, Tag::kDone, {});
  } catch (const std::exception& e) {
    send_frame(fd, Tag::kError, e.what());
  } catch (...) {
    send_frame(fd, Tag::kError, "an exception of unknown type");
  }
  // _exit: no atexit handlers, destructors or stream flushes of the parent's copied state.
  ::_exit(0);
}

// What the parent read from the pipe.
struct Report {
  std::string data;
  std::string error;
  bool done = false;       // a "done" frame arrived
  bool errored = false;    // an "error" frame arrived
};

// Appends `length` bytes from the pipe to `out` in bounded steps (a damaged length cannot make the
// parent allocate beyond what the child really sent); false when the pipe ends first.
bool read_payload(int fd, std::uint64_t length, std::string& out) {
  constexpr std::uint64_t kStep = 1 << 20;
  while (length > 0) {
    const std::size_t step = static_cast<std::size_t>(std::min(length, kStep));
    const std::size_t old_size = out.size();
    out.resize(old_size + step);
    const std::size_t got = read_up_to(fd, out.data() + old_size, step);
    out.resize(old_size + got);
    if (got < step) return false;
    length -= step;
  }
  return true;
}

Report read_report(int fd) {
  Report report;
  for (;;) {
    char header[kHeaderSize];
    if (read_up_to(fd, header, sizeof header) < sizeof header) return report;
    std::uint64_t length = 0;
    std::memcpy(&length, header + 1, sizeof length);
    switch (static_cast<Tag>(header[0])) {
      case Tag::kData:
        if (!read_payload(fd, length, report.data)) return report;
        break;
      case Tag::kError:
        report.errored = read_payload(fd, length, report.error);
        return report;
      case Tag::kDone:
        report.done = length == 0;
        return report;
      default:
        return report;
    }
  }
}

// Owns the child until it is reaped: kills it if the parent leaves early (an exception).
class Child {
 public:
  Child(pid_t pid, int read_fd) : pid_(pid), read_fd_(read_fd) {}
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  ~Child() {
    ::close(read_fd_);
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      wait();
    }
  }
  int read_fd() const { return read_fd_; }
  // The child's wait status.
  int wait() {
    int status = 0;
    while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
    }
    pid_ = 0;
    return status;
  }

 private:
  pid_t pid_;
  int read_fd_;
};

std::string describe_end(int status) {
  if (WIFSIGNALED(status)) {
    const int signal_number = WTERMSIG(status);
    return "its process died of signal " + std::to_string(signal_number) + " (" + ::strsignal(signal_number) + ")";
  }
  if (WIFEXITED(status)) return "its process exited with status " + std::to_string(WEXITSTATUS(status)) + " without a result";
  return "its process ended without a result";
}

}  // namespace

IsolatedResult run_isolated(const IsolatedWork& work) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) throw_errno("pipe2");
  // Output still buffered here would be written twice if the work's code calls exit().
  std::fflush(stdout);
  std::fflush(stderr);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int error = errno;
    ::close(fds[0]);
    ::close(fds[1]);
    throw std::system_error(error, std::generic_category(), "fork");
  }
  if (pid == 0) {
    ::close(fds[0]);
    run_child(fds[1], parent, work);
  }
  ::close(fds[1]);
  Child child(pid, fds[0]);
  Report report = read_report(child.read_fd());
  const int status = child.wait();
  const bool exited_cleanly = WIFEXITED(status) && WEXITSTATUS(status) == 0;

  IsolatedResult result;
  if (exited_cleanly && report.done) {
    result.ok = true;
    result.bytes = std::move(report.data);
  } else if (exited_cleanly && report.errored) {
    result.failure = std::move(report.error);
  } else {
    result.failure = describe_end(status);
  }
  return result;
}

}  // namespace metacell::detail
