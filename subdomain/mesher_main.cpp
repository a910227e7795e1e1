// SPDX-License-Identifier: AGPL-3.0-or-later
// seistet-mesher: the process IsolatedMeshers starts to run TetGen in. It reads its options and
// then encoded subdomain tasks from standard input and answers each on standard output, until
// its input closes. Not meant to be run by hand.

#include <signal.h>
#include <unistd.h>

#include "subdomain/task.h"

int main() {
  // A parent that went away closes the pipe: the next reply fails instead of killing us.
  ::signal(SIGPIPE, SIG_IGN);
  return seistet::subdomain::serve_mesher_requests(STDIN_FILENO, STDOUT_FILENO);
}
