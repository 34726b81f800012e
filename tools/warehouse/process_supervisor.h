// -----------------------------------------------------------------------------
// File: process_supervisor.h
// -----------------------------------------------------------------------------
//
// The child processes of forklane-warehouse: every service and simulator is
// started from a binary with its output going to its own log file, in its
// own process group (so that a Ctrl-C at the terminal reaches only the
// launcher, which then stops them in order), and with PR_SET_PDEATHSIG so
// that it gets SIGTERM even when the launcher dies without cleaning up.
// Stopping is SIGTERM to every group, a grace period, then SIGKILL and a
// reap of everything: no child is ever left behind.
//
// Signals: the launcher blocks SIGTERM, SIGINT and SIGCHLD and receives them
// synchronously with WaitForSignal (as services/common/server_runner.h does
// for the services, never in a handler); every wait of the launcher is a
// WaitForSignal, so it reacts at once to a stop request or a dying child.
#ifndef FORKLANE_TOOLS_WAREHOUSE_PROCESS_SUPERVISOR_H_
#define FORKLANE_TOOLS_WAREHOUSE_PROCESS_SUPERVISOR_H_

#include <sys/types.h>

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"
#include "absl/time/time.h"

namespace forklane::warehouse {

// Blocks SIGTERM, SIGINT and SIGCHLD in the calling thread and in every
// thread it starts afterwards: call it first thing in main(). Children get
// an empty signal mask back before they exec.
void BlockSignals();

// Waits up to `timeout` for SIGTERM, SIGINT or SIGCHLD; returns the signal
// number, or 0 when none came in time.
int WaitForSignal(absl::Duration timeout);

struct ChildSpec {
  std::string name;               // "routing", "forklift-F1": for messages
  std::string binary;             // path of the executable
  std::vector<std::string> args;  // its arguments, without argv[0]
  std::string log_path;           // stdout and stderr go here (truncated)
};

// A child that has ended.
struct ChildExit {
  std::string name;
  std::string log_path;
  std::string how;  // "exited with status 1", "was killed by signal 9"
};

class ProcessSupervisor {
 public:
  ProcessSupervisor() = default;
  // Stops whatever still runs (StopAll with the default grace).
  ~ProcessSupervisor();
  ProcessSupervisor(const ProcessSupervisor&) = delete;
  ProcessSupervisor& operator=(const ProcessSupervisor&) = delete;

  // Starts `spec`. kNotFound naming the log file when it cannot be created;
  // kInternal when fork fails. An exec failure shows as an exit with status
  // 127 and a line in the log.
  absl::Status Start(const ChildSpec& spec);

  // The children that ended since the last call, reaped; what is left of
  // their process groups gets SIGTERM.
  std::vector<ChildExit> ReapExited();

  bool Running(absl::string_view name) const;

  // SIGTERM to the process group of every running child, up to `grace` for
  // them to end, SIGKILL to the groups still there, and every child reaped.
  // Idempotent.
  void StopAll(absl::Duration grace = absl::Seconds(10));

 private:
  struct Child {
    ChildSpec spec;
    pid_t pid = 0;
    bool running = false;
  };
  // Reaps `child`, which has ended, after signalling what is left of its
  // process group (its pid stays reserved until the reap, so the group id
  // cannot have been reused).
  ChildExit Reap(Child& child, int leftover_signal);

  std::vector<Child> children_;
};

// "exited with status 2", "was killed by signal 9 (Killed)".
std::string DescribeWaitStatus(int wait_status);

// The last `lines` lines of the file at `path` ("" when it cannot be read).
std::string LogTail(const std::string& path, int lines);

}  // namespace forklane::warehouse

#endif  // FORKLANE_TOOLS_WAREHOUSE_PROCESS_SUPERVISOR_H_
