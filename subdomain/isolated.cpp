// SPDX-License-Identifier: AGPL-3.0-or-later
// Running tasks in child processes: TetGen 1.5 keeps process-wide state (concurrent calls in one
// process give different meshes) and crashes instead of throwing on some of its error paths, so
// TetGen runs in children, one call at a time each; a crash becomes a MeshingError naming the
// subdomain. Children are kept for the next task: a child forked per task from a process that
// holds the whole model meshed slower (copy-on-write faults; 3.0 s instead of 2.2 s for the
// largest seed task at 8 Hz) and took ~0.2 s more to fork and tear down. A child forked after
// the model was prepared builds the process's own tasks from its copy-on-write view of it (only
// the index crosses the pipe); tasks from other ranks arrive encoded and pass through as bytes.

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <new>
#include <stdexcept>
#include <string>
#include <utility>

#include "core/bytes.h"
#include "core/errors.h"
#include "subdomain/task.h"

namespace seistet::subdomain {
namespace {

/// What a request holds: an encoded task, or the index of a task the child builds itself.
enum class Request : std::uint8_t { kEncodedTask = 0, kLocalTask = 1 };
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

/// A message: the length of its body (8 bytes), its kind (what the body is) and its body.
bool send_message(int fd, std::uint8_t kind, const std::vector<std::uint8_t>& body) {
  const std::uint64_t n = body.size();
  return write_all(fd, reinterpret_cast<const std::uint8_t*>(&n), sizeof n) &&
         write_all(fd, &kind, 1) && write_all(fd, body.data(), body.size());
}

bool receive_message(int fd, std::uint8_t& kind, std::vector<std::uint8_t>& body) {
  std::uint64_t n = 0;
  if (!read_exactly(fd, reinterpret_cast<std::uint8_t*>(&n), sizeof n)) return false;
  if (!read_exactly(fd, &kind, 1)) return false;
  body.resize(n);
  return read_exactly(fd, body.data(), n);
}

/// The task a request stands for.
SubdomainTask requested_task(Request kind, const std::vector<std::uint8_t>& body,
                             const TaskSource& local) {
  if (kind == Request::kEncodedTask) return decode_task(body);
  if (kind != Request::kLocalTask) throw std::runtime_error("unknown mesher request");
  ByteReader r(body);
  return local(r.get<std::uint64_t>());
}

/// The child: meshes the tasks it is sent until its input closes, answering each with an outcome
/// byte and the encoded result or the error message. Leaves with _exit, so none of the parent's
/// exit handlers (MPI, static destructors) run here.
[[noreturn]] void serve_tasks(int in, int out, const VolumeOptions& options,
                              const TaskSource& local) {
  std::uint8_t kind = 0;
  std::vector<std::uint8_t> request;
  while (receive_message(in, kind, request)) {
    Outcome outcome = Outcome::kResult;
    std::vector<std::uint8_t> reply;
    std::string error;
    try {
      reply = encode(run_task(requested_task(static_cast<Request>(kind), request, local), options));
    } catch (const InputError& e) {
      outcome = Outcome::kInputError;
      error = e.what();
    } catch (const std::bad_alloc&) {
      outcome = Outcome::kMeshingError;
      error = "out of memory";
    } catch (const std::exception& e) {
      outcome = Outcome::kMeshingError;
      error = e.what();
    }
    if (outcome != Outcome::kResult) reply.assign(error.begin(), error.end());
    if (!send_message(out, static_cast<std::uint8_t>(outcome), reply)) break;
  }
  ::_exit(0);
}

}  // namespace

struct IsolatedMeshers::Child {
  pid_t pid = -1;
  int to_child = -1, from_child = -1;
};

IsolatedMeshers::IsolatedMeshers(const VolumeOptions& options, TaskSource local_tasks)
    : options_(options), local_tasks_(std::move(local_tasks)) {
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
    serve_tasks(in, out, options_, local_tasks_);
  }
  ::close(down[0]);
  ::close(up[1]);
  // Results, and tasks from other ranks (with their model window), carry tens of MB: a 1 MiB
  // pipe takes them in far fewer switches.
  for (const int fd : {down[1], up[0]}) ::fcntl(fd, F_SETPIPE_SZ, 1 << 20);
  return Child{pid, down[1], up[0]};
}

SubdomainResult IsolatedMeshers::run_encoded(const std::vector<std::uint8_t>& task) {
  const auto [id, region] = encoded_task_header(task);
  return run_message(
      static_cast<std::uint8_t>(Request::kEncodedTask), task,
      "subdomain " + std::to_string(id) + " (region " + std::to_string(region) + ")");
}

SubdomainResult IsolatedMeshers::run_local(std::size_t s, std::int32_t region) {
  if (!local_tasks_) throw std::logic_error("IsolatedMeshers::run_local without a task source");
  ByteWriter index;
  index.put<std::uint64_t>(s);
  return run_message(static_cast<std::uint8_t>(Request::kLocalTask), index.take(),
                     "subdomain " + std::to_string(s) + " (region " + std::to_string(region) + ")");
}

SubdomainResult IsolatedMeshers::run_message(std::uint8_t kind,
                                             const std::vector<std::uint8_t>& body,
                                             const std::string& name) {
  Child child;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!idle_.empty()) {
      child = idle_.back();
      idle_.pop_back();
    }
  }
  if (child.pid < 0) child = start_child();

  std::uint8_t outcome = 0;
  std::vector<std::uint8_t> reply;
  bool answered = false;
  try {
    answered = send_message(child.to_child, kind, body) &&
               receive_message(child.from_child, outcome, reply);
  } catch (...) {  // out of memory here: the child's state is unknown, end it
    stop(child);
    throw;
  }
  if (!answered) {
    int status = 0;
    stop(child, &status);
    if (WIFSIGNALED(status)) {
      // Mostly TetGen; the child also builds local tasks and samples the model.
      throw MeshingError("the mesher process crashed (" + std::string(strsignal(WTERMSIG(status))) +
                         ") on " + name);
    }
    throw MeshingError("the mesher process of " + name + " ended without a result");
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    idle_.push_back(child);
  }
  if (outcome == static_cast<std::uint8_t>(Outcome::kInputError)) {
    throw InputError(std::string(reply.begin(), reply.end()));
  }
  if (outcome == static_cast<std::uint8_t>(Outcome::kMeshingError)) {
    throw MeshingError(std::string(reply.begin(), reply.end()));
  }
  if (outcome != static_cast<std::uint8_t>(Outcome::kResult)) {
    throw MeshingError("the mesher process of " + name + " sent an unknown reply");
  }
  return decode_result(reply);
}

}  // namespace seistet::subdomain
