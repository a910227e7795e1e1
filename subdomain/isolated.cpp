// SPDX-License-Identifier: AGPL-3.0-or-later
// Running a task in a child process: TetGen 1.5 keeps process-wide state (concurrent calls in one
// process give different meshes) and crashes instead of throwing on some of its error paths, so
// each call gets a fresh process; a crash becomes a MeshingError naming the subdomain.

#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <new>
#include <string>

#include "core/errors.h"
#include "subdomain/task.h"

namespace seistet::subdomain {
namespace {

enum class Outcome : std::uint8_t { kResult = 0, kMeshingError = 1, kInputError = 2 };

bool write_all(int fd, const std::uint8_t* data, std::size_t n) {
  while (n > 0) {
    const ssize_t w = ::write(fd, data, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    data += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

std::vector<std::uint8_t> read_all(int fd) {
  std::vector<std::uint8_t> bytes;
  std::uint8_t buffer[1 << 16];
  for (;;) {
    const ssize_t r = ::read(fd, buffer, sizeof buffer);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return bytes;
    bytes.insert(bytes.end(), buffer, buffer + r);
  }
}

/// The child: runs the task and writes the outcome byte and the result or message, then leaves
/// without running the parent's exit handlers (MPI, static destructors).
[[noreturn]] void child(int fd, const SubdomainTask& task, const VolumeOptions& options) {
  std::vector<std::uint8_t> message;
  Outcome outcome = Outcome::kResult;
  try {
    message = encode(run_task(task, options));
  } catch (const InputError& e) {
    outcome = Outcome::kInputError;
    message.assign(e.what(), e.what() + std::strlen(e.what()));
  } catch (const std::bad_alloc&) {
    outcome = Outcome::kMeshingError;
    const std::string text = "out of memory";
    message.assign(text.begin(), text.end());
  } catch (const std::exception& e) {
    outcome = Outcome::kMeshingError;
    message.assign(e.what(), e.what() + std::strlen(e.what()));
  }
  const auto code = static_cast<std::uint8_t>(outcome);
  const bool ok = write_all(fd, &code, 1) && write_all(fd, message.data(), message.size());
  ::close(fd);
  ::_exit(ok ? 0 : 1);
}

}  // namespace

SubdomainResult run_task_isolated(const SubdomainTask& task, const VolumeOptions& options) {
  const std::string name = "subdomain " + std::to_string(task.id) + " (region " +
                           std::to_string(task.region) + ")";
  int fds[2];
  if (::pipe(fds) != 0) throw MeshingError("cannot start the mesher of " + name + ": pipe failed");
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    throw MeshingError("cannot start the mesher of " + name + ": " + std::strerror(errno));
  }
  if (pid == 0) {
    ::close(fds[0]);
    child(fds[1], task, options);
  }
  ::close(fds[1]);
  const std::vector<std::uint8_t> bytes = read_all(fds[0]);
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFSIGNALED(status)) {
    throw MeshingError("TetGen crashed (" + std::string(strsignal(WTERMSIG(status))) + ") on " + name);
  }
  if (bytes.empty() || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw MeshingError("the mesher of " + name + " ended without a result");
  }
  const auto outcome = static_cast<Outcome>(bytes[0]);
  const std::string text(bytes.begin() + 1, bytes.end());
  if (outcome == Outcome::kInputError) throw InputError(text);
  if (outcome == Outcome::kMeshingError) throw MeshingError(text);
  return decode_result(std::vector<std::uint8_t>(bytes.begin() + 1, bytes.end()));
}

}  // namespace seistet::subdomain
