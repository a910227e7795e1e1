// SPDX-License-Identifier: AGPL-3.0-or-later
// Running tasks in mesher processes: TetGen 1.5 keeps process-wide state (concurrent calls in one
// process give different meshes) and crashes instead of throwing on some of its error paths, so
// TetGen runs in processes of its own (the seistet-mesher program), one call at a time each; a
// crash becomes a MeshingError naming the subdomain. They are started with posix_spawn, not
// fork: a child forked from a process that already runs threads inherits every lock as it was
// at the fork, and one held by another thread (an allocator's, as the sanitizer allocator showed
// in tetgenio's destructor) is never released in the child. A spawned program starts clean. A
// mesher is kept for the next task; tasks travel as bytes through its standard input, results
// through its standard output.

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <new>
#include <stdexcept>
#include <string>
#include <utility>

#include "core/bytes.h"
#include "core/errors.h"
#include "subdomain/task.h"

extern char** environ;

namespace seistet::subdomain {
namespace {

/// What a message to a mesher holds: its options (once, first) or an encoded task.
enum class Request : std::uint8_t { kOptions = 0, kTask = 1 };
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

/// The mesher program: SEISTET_MESHER when set, else seistet-mesher beside the running program
/// (an installed or copied pair), else the one this build made (the tests' programs).
std::string mesher_program() {
  if (const char* path = std::getenv("SEISTET_MESHER"); path && *path) return path;
  char self[PATH_MAX];
  const ssize_t n = ::readlink("/proc/self/exe", self, sizeof self - 1);
  if (n > 0) {
    std::string beside(self, static_cast<std::size_t>(n));
    beside = beside.substr(0, beside.rfind('/') + 1) + "seistet-mesher";
    if (::access(beside.c_str(), X_OK) == 0) return beside;
  }
  return SEISTET_MESHER_BUILD_PATH;
}

}  // namespace

int serve_mesher_requests(int in, int out) {
  std::uint8_t kind = 0;
  std::vector<std::uint8_t> request;
  if (!receive_message(in, kind, request) || kind != static_cast<std::uint8_t>(Request::kOptions))
    return 2;
  ByteReader options_bytes(request);
  const auto options = options_bytes.get<VolumeOptions>();
  while (receive_message(in, kind, request)) {
    Outcome outcome = Outcome::kResult;
    std::vector<std::uint8_t> reply;
    std::string error;
    try {
      if (kind != static_cast<std::uint8_t>(Request::kTask))
        throw std::runtime_error("unknown mesher request");
      reply = encode(run_task(decode_task(request), options));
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
  return 0;
}

struct IsolatedMeshers::Child {
  pid_t pid = -1;
  int to_child = -1, from_child = -1;
};

IsolatedMeshers::IsolatedMeshers(const VolumeOptions& options)
    : options_(options), program_(mesher_program()) {
  // A mesher that died must not kill the parent when it writes the next task.
  ::signal(SIGPIPE, SIG_IGN);
}

IsolatedMeshers::~IsolatedMeshers() {
  for (Child& child : idle_) stop(child);
}

void IsolatedMeshers::stop(Child& child, int* status) {
  ::close(child.to_child);  // end of input: the mesher leaves
  ::close(child.from_child);
  int ignored = 0;
  while (::waitpid(child.pid, status ? status : &ignored, 0) < 0 && errno == EINTR) {
  }
}

IsolatedMeshers::Child IsolatedMeshers::start_child() {
  // Close-on-exec, so that no other mesher inherits these ends (it would keep this one from
  // seeing the end of its input).
  int down[2], up[2];
  if (::pipe2(down, O_CLOEXEC) != 0) throw MeshingError("cannot start a mesher process: pipe");
  if (::pipe2(up, O_CLOEXEC) != 0) {
    ::close(down[0]);
    ::close(down[1]);
    throw MeshingError("cannot start a mesher process: pipe");
  }
  // The mesher holds its two pipe ends as standard input and output, /dev/null as standard
  // error and nothing else: MPI's sockets or the forwarded stdout and stderr would keep mpirun
  // waiting for a mesher that outlives an aborted rank (it ends after its task, when the reply
  // finds the pipe closed). Errors travel in the reply.
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, down[0], 0);
  posix_spawn_file_actions_adddup2(&actions, up[1], 1);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addclosefrom_np(&actions, 3);
  char* argv[] = {program_.data(), nullptr};
  pid_t pid = -1;
  const int failed = ::posix_spawn(&pid, program_.c_str(), &actions, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(down[0]);
  ::close(up[1]);
  if (failed != 0) {
    ::close(down[1]);
    ::close(up[0]);
    throw MeshingError("cannot start the mesher program " + program_ + ": " +
                       std::strerror(failed));
  }
  // Results, and tasks with their model window, carry tens of MB: a 1 MiB pipe takes them in
  // far fewer switches.
  for (const int fd : {down[1], up[0]}) ::fcntl(fd, F_SETPIPE_SZ, 1 << 20);
  Child child{pid, down[1], up[0]};
  ByteWriter options;
  options.put(options_);
  if (!send_message(child.to_child, static_cast<std::uint8_t>(Request::kOptions), options.take())) {
    int status = 0;
    stop(child, &status);
    throw MeshingError("the mesher program " + program_ + " did not start (exit status " +
                       std::to_string(status) + ")");
  }
  return child;
}

SubdomainResult IsolatedMeshers::run_encoded(const std::vector<std::uint8_t>& task) {
  const auto [id, region] = encoded_task_header(task);
  const std::string name =
      "subdomain " + std::to_string(id) + " (region " + std::to_string(region) + ")";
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
    answered = send_message(child.to_child, static_cast<std::uint8_t>(Request::kTask), task) &&
               receive_message(child.from_child, outcome, reply);
  } catch (...) {  // out of memory here: the mesher's state is unknown, end it
    stop(child);
    throw;
  }
  if (!answered) {
    int status = 0;
    stop(child, &status);
    if (WIFSIGNALED(status)) {
      // Mostly TetGen; the mesher also decodes the task and samples the model.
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
