// SPDX-License-Identifier: AGPL-3.0-or-later
// Running tasks in child processes: TetGen 1.5 keeps process-wide state (concurrent calls in one
// process give different meshes) and crashes instead of throwing on some of its error paths, so
// TetGen runs in children, one call at a time each; a crash becomes a MeshingError naming the
// subdomain. Children are kept for the next task: a child forked per task from a process that
// holds the whole model meshed slower (copy-on-write faults; 3.0 s instead of 2.2 s for the
// largest seed task at 8 Hz) and took ~0.2 s more to fork and tear down.

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <new>
#include <string>

#include "core/bytes.h"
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

bool read_exactly(int fd, std::uint8_t* data, std::size_t n) {
  while (n > 0) {
    const ssize_t r = ::read(fd, data, n);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return false;
    data += r;
    n -= static_cast<std::size_t>(r);
  }
  return true;
}

/// A message: its length (8 bytes) and its bytes.
bool send_message(int fd, const std::vector<std::uint8_t>& bytes) {
  const std::uint64_t n = bytes.size();
  return write_all(fd, reinterpret_cast<const std::uint8_t*>(&n), sizeof n) &&
         write_all(fd, bytes.data(), bytes.size());
}

bool receive_message(int fd, std::vector<std::uint8_t>& bytes) {
  std::uint64_t n = 0;
  if (!read_exactly(fd, reinterpret_cast<std::uint8_t*>(&n), sizeof n)) return false;
  bytes.resize(n);
  return read_exactly(fd, bytes.data(), n);
}

/// The child: meshes the tasks it is sent until its input closes, answering each with an outcome
/// byte and the encoded result or the error message. Leaves with _exit, so none of the parent's
/// exit handlers (MPI, static destructors) run here.
[[noreturn]] void serve_tasks(int in, int out, const VolumeOptions& options) {
  std::vector<std::uint8_t> request;
  while (receive_message(in, request)) {
    std::vector<std::uint8_t> reply(1, static_cast<std::uint8_t>(Outcome::kResult));
    std::string error;
    try {
      const std::vector<std::uint8_t> result = encode(run_task(decode_task(request), options));
      reply.insert(reply.end(), result.begin(), result.end());
    } catch (const InputError& e) {
      reply[0] = static_cast<std::uint8_t>(Outcome::kInputError);
      error = e.what();
    } catch (const std::bad_alloc&) {
      reply[0] = static_cast<std::uint8_t>(Outcome::kMeshingError);
      error = "out of memory";
    } catch (const std::exception& e) {
      reply[0] = static_cast<std::uint8_t>(Outcome::kMeshingError);
      error = e.what();
    }
    reply.insert(reply.end(), error.begin(), error.end());
    if (!send_message(out, reply)) break;
  }
  ::_exit(0);
}

}  // namespace

struct IsolatedMeshers::Child {
  pid_t pid = -1;
  int to_child = -1, from_child = -1;
};

IsolatedMeshers::IsolatedMeshers(const VolumeOptions& options) : options_(options) {
  // A child that died must not kill the parent when it writes the next task.
  ::signal(SIGPIPE, SIG_IGN);
}

IsolatedMeshers::~IsolatedMeshers() {
  for (Child& child : idle_) stop(child);
}

void IsolatedMeshers::stop(Child& child, int* status) {
  ::close(child.to_child);  // end of input: the child leaves
  ::close(child.from_child);
  int ignored = 0;
  while (::waitpid(child.pid, status ? status : &ignored, 0) < 0 && errno == EINTR) {
  }
}

IsolatedMeshers::Child IsolatedMeshers::start_child() {
  int down[2], up[2];
  if (::pipe(down) != 0) throw MeshingError("cannot start a mesher process: pipe failed");
  if (::pipe(up) != 0) {
    ::close(down[0]);
    ::close(down[1]);
    throw MeshingError("cannot start a mesher process: pipe failed");
  }
  const pid_t pid = ::fork();
  if (pid < 0) {
    for (int fd : {down[0], down[1], up[0], up[1]}) ::close(fd);
    throw MeshingError(std::string("cannot start a mesher process: ") + std::strerror(errno));
  }
  if (pid == 0) {
    // Hold no inherited descriptor but the two pipe ends: other children's pipes would keep
    // them from seeing the end of their input, and MPI's sockets or the forwarded stdout and
    // stderr would keep mpirun waiting for a child that outlives an aborted rank (it then ends
    // after its task, when the reply finds the pipe closed). Errors travel in the reply.
    const int in = down[0], out = up[1];
    const int null = ::open("/dev/null", O_RDWR);
    for (const int fd : {0, 1, 2}) ::dup2(null, fd);
    const int low = std::min(in, out), high = std::max(in, out);
    ::close_range(3, low - 1, 0);
    ::close_range(low + 1, high - 1, 0);
    ::close_range(high + 1, ~0U, 0);
    serve_tasks(in, out, options_);
  }
  ::close(down[0]);
  ::close(up[1]);
  // Tasks carry tens of MB (the model window): a 1 MiB pipe takes them in far fewer switches.
  for (const int fd : {down[1], up[0]}) ::fcntl(fd, F_SETPIPE_SZ, 1 << 20);
  return Child{pid, down[1], up[0]};
}

SubdomainResult IsolatedMeshers::run(const SubdomainTask& task) {
  Child child;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!idle_.empty()) {
      child = idle_.back();
      idle_.pop_back();
    }
  }
  if (child.pid < 0) child = start_child();

  const std::string name =
      "subdomain " + std::to_string(task.id) + " (region " + std::to_string(task.region) + ")";
  std::vector<std::uint8_t> reply;
  bool answered = false;
  try {
    answered = send_message(child.to_child, encode(task)) &&
               receive_message(child.from_child, reply) && !reply.empty();
  } catch (...) {  // out of memory here: the child's state is unknown, end it
    stop(child);
    throw;
  }
  if (!answered) {
    int status = 0;
    stop(child, &status);
    if (WIFSIGNALED(status)) {
      throw MeshingError("TetGen crashed (" + std::string(strsignal(WTERMSIG(status))) + ") on " +
                         name);
    }
    throw MeshingError("the mesher process of " + name + " ended without a result");
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    idle_.push_back(child);
  }
  const auto outcome = static_cast<Outcome>(reply[0]);
  if (outcome == Outcome::kInputError)
    throw InputError(std::string(reply.begin() + 1, reply.end()));
  if (outcome == Outcome::kMeshingError) {
    throw MeshingError(std::string(reply.begin() + 1, reply.end()));
  }
  reply.erase(reply.begin());
  return decode_result(reply);
}

}  // namespace seistet::subdomain
