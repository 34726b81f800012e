// Child processes in their own process groups, stopped and reaped for sure
// (see process_supervisor.h).
#include "tools/warehouse/process_supervisor.h"

#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <deque>
#include <fstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/time/clock.h"

namespace forklane::warehouse {
namespace {

sigset_t LauncherSignals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGCHLD);
  return set;
}

// Whether `pid` (our child) has ended, without reaping it.
bool HasEnded(pid_t pid) {
  siginfo_t info;
  std::memset(&info, 0, sizeof info);
  if (waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOHANG | WNOWAIT) != 0) {
    return errno == ECHILD;  // already gone: nothing left to wait for
  }
  return info.si_pid == pid;
}

}  // namespace

void BlockSignals() {
  const sigset_t set = LauncherSignals();
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
}

int WaitForSignal(absl::Duration timeout) {
  const sigset_t set = LauncherSignals();
  const timespec wait = absl::ToTimespec(std::max(timeout, absl::ZeroDuration()));
  const int signal = sigtimedwait(&set, nullptr, &wait);
  return signal > 0 ? signal : 0;
}

ProcessSupervisor::~ProcessSupervisor() { StopAll(); }

absl::Status ProcessSupervisor::Start(const ChildSpec& spec) {
  // Everything the child needs is prepared before fork: between fork and exec
  // a multi-threaded parent's child may only make async-signal-safe calls.
  const int log_fd = open(spec.log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (log_fd < 0) {
    return absl::NotFoundError(
        absl::StrCat(spec.log_path, ": cannot create log file: ", std::strerror(errno)));
  }
  const int null_fd = open("/dev/null", O_RDONLY | O_CLOEXEC);
  std::vector<std::string> args = {spec.binary};
  args.insert(args.end(), spec.args.begin(), spec.args.end());
  std::vector<char*> argv;
  for (std::string& arg : args) argv.push_back(arg.data());
  argv.push_back(nullptr);
  const std::string exec_failed = absl::StrCat("forklane-warehouse: cannot execute ", spec.binary, "\n");
  sigset_t none;
  sigemptyset(&none);
  const pid_t parent = getpid();

  const pid_t pid = fork();
  if (pid < 0) {
    const int error = errno;
    close(log_fd);
    if (null_fd >= 0) close(null_fd);
    return absl::InternalError(absl::StrCat("cannot start ", spec.name, ": fork: ", std::strerror(error)));
  }
  if (pid == 0) {
    setpgid(0, 0);
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() != parent) _exit(127);  // the launcher died before prctl
    sigprocmask(SIG_SETMASK, &none, nullptr);
    if (null_fd >= 0) dup2(null_fd, STDIN_FILENO);
    dup2(log_fd, STDOUT_FILENO);
    dup2(log_fd, STDERR_FILENO);
    execv(argv[0], argv.data());
    const ssize_t ignored = write(STDERR_FILENO, exec_failed.data(), exec_failed.size());
    (void)ignored;
    _exit(127);
  }
  setpgid(pid, pid);  // also here, so that the group exists before any kill
  close(log_fd);
  if (null_fd >= 0) close(null_fd);
  children_.push_back(Child{spec, pid, true});
  return absl::OkStatus();
}

ChildExit ProcessSupervisor::Reap(Child& child, int leftover_signal) {
  kill(-child.pid, leftover_signal);
  int status = 0;
  while (waitpid(child.pid, &status, 0) < 0 && errno == EINTR) {
  }
  child.running = false;
  return ChildExit{child.spec.name, child.spec.log_path, DescribeWaitStatus(status)};
}

std::vector<ChildExit> ProcessSupervisor::ReapExited() {
  std::vector<ChildExit> exits;
  for (Child& child : children_) {
    if (child.running && HasEnded(child.pid)) exits.push_back(Reap(child, SIGTERM));
  }
  return exits;
}

bool ProcessSupervisor::Running(absl::string_view name) const {
  for (const Child& child : children_) {
    if (child.spec.name == name) return child.running;
  }
  return false;
}

void ProcessSupervisor::StopAll(absl::Duration grace) {
  for (const Child& child : children_) {
    if (child.running) kill(-child.pid, SIGTERM);
  }
  const absl::Time deadline = absl::Now() + grace;
  auto any_running = [this] {
    for (const Child& child : children_) {
      if (child.running) return true;
    }
    return false;
  };
  while (any_running() && absl::Now() < deadline) {
    for (Child& child : children_) {
      if (child.running && HasEnded(child.pid)) Reap(child, SIGKILL);
    }
    absl::SleepFor(absl::Milliseconds(20));
  }
  for (Child& child : children_) {
    if (child.running) {
      kill(-child.pid, SIGKILL);
      Reap(child, SIGKILL);
    }
  }
}

std::string DescribeWaitStatus(int wait_status) {
  if (WIFEXITED(wait_status)) return absl::StrCat("exited with status ", WEXITSTATUS(wait_status));
  if (WIFSIGNALED(wait_status)) {
    const int signal = WTERMSIG(wait_status);
    return absl::StrCat("was killed by signal ", signal, " (", strsignal(signal), ")");
  }
  return absl::StrCat("ended with wait status ", wait_status);
}

std::string LogTail(const std::string& path, int lines) {
  std::ifstream in(path);
  if (!in) return "";
  std::deque<std::string> tail;
  std::string line;
  while (std::getline(in, line)) {
    tail.push_back(line);
    if (static_cast<int>(tail.size()) > lines) tail.pop_front();
  }
  return absl::StrJoin(tail, "\n");
}

}  // namespace forklane::warehouse
