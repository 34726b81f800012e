#include "tools/load/stats.h"

#include <dirent.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <numeric>
#include <sstream>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

namespace forklane::load {

LatencySummary Summarize(std::vector<float> ms) {
  LatencySummary s;
  s.count = static_cast<int64_t>(ms.size());
  if (ms.empty()) return s;
  std::sort(ms.begin(), ms.end());
  auto rank = [&](double p) {
    const size_t n = ms.size();
    size_t k = static_cast<size_t>(std::ceil(p / 100.0 * static_cast<double>(n)));
    k = std::clamp<size_t>(k, 1, n);
    return static_cast<double>(ms[k - 1]);
  };
  s.p50_ms = rank(50);
  s.p90_ms = rank(90);
  s.p99_ms = rank(99);
  s.max_ms = ms.back();
  s.mean_ms = std::accumulate(ms.begin(), ms.end(), 0.0) / static_cast<double>(ms.size());
  return s;
}

void LatencySeries::Add(double at_s, double ms) {
  absl::MutexLock lock(&mu_);
  if (seen_++ % stride_ != 0) return;
  samples_.push_back({static_cast<float>(at_s), static_cast<float>(ms)});
  if (samples_.size() >= cap_) {  // keep every other one, and take half as many from now on
    size_t j = 0;
    for (size_t i = 0; i < samples_.size(); i += 2) samples_[j++] = samples_[i];
    samples_.resize(j);
    stride_ *= 2;
  }
}

std::vector<LatencySample> LatencySeries::Samples() const {
  absl::MutexLock lock(&mu_);
  return samples_;
}

LatencySummary LatencySeries::Summary() const { return SummarySince(-std::numeric_limits<double>::infinity()); }

LatencySummary LatencySeries::SummarySince(double since_s) const {
  std::vector<float> ms;
  {
    absl::MutexLock lock(&mu_);
    for (auto it = samples_.rbegin(); it != samples_.rend() && it->at_s >= since_s; ++it) ms.push_back(it->ms);
  }
  return Summarize(std::move(ms));
}

namespace {

std::map<double, double> Buckets(const std::vector<MetricSample>& samples, absl::string_view name) {
  std::map<double, double> out;
  const std::string bucket = absl::StrCat(name, "_bucket");
  for (const MetricSample& s : samples) {
    if (s.name != bucket) continue;
    const auto le = s.labels.find("le");
    if (le == s.labels.end()) continue;
    double bound = std::numeric_limits<double>::infinity();
    if (le->second != "+Inf" && !absl::SimpleAtod(le->second, &bound)) continue;
    out[bound] += s.value;
  }
  return out;
}

}  // namespace

HistogramDelta HistogramBetween(const std::vector<MetricSample>& before, const std::vector<MetricSample>& after,
                                absl::string_view name) {
  HistogramDelta d;
  const std::map<double, double> b = Buckets(before, name);
  for (const auto& [le, count] : Buckets(after, name)) {
    const auto was = b.find(le);
    d.buckets.emplace_back(le, count - (was == b.end() ? 0.0 : was->second));
  }
  d.count = SumMetric(after, absl::StrCat(name, "_count")).value_or(0) -
            SumMetric(before, absl::StrCat(name, "_count")).value_or(0);
  d.sum = SumMetric(after, absl::StrCat(name, "_sum")).value_or(0) -
          SumMetric(before, absl::StrCat(name, "_sum")).value_or(0);
  return d;
}

double HistogramDelta::Quantile(double q) const {
  if (buckets.empty() || count <= 0) return 0.0;
  const double total = buckets.back().second;
  if (total <= 0) return 0.0;
  const double rank = q * total;
  double lower = 0.0, below = 0.0;
  for (const auto& [le, cumulative] : buckets) {
    if (cumulative >= rank) {
      if (std::isinf(le)) return lower;  // above the last finite bound: that bound
      const double in = cumulative - below;
      return in > 0 ? lower + (le - lower) * (rank - below) / in : le;
    }
    lower = le;
    below = cumulative;
  }
  return lower;
}

namespace {

// Inodes of the listening sockets on `port` in /proc/net/<file>.
std::vector<std::string> ListeningInodes(const std::string& file, int port) {
  std::vector<std::string> out;
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string sl, local, remote, state, queues, timer, retr, uid, timeout, inode;
    fields >> sl >> local >> remote >> state >> queues >> timer >> retr >> uid >> timeout >> inode;
    if (state != "0A") continue;  // TCP_LISTEN
    const size_t colon = local.rfind(':');
    if (colon == std::string::npos) continue;
    if (std::stoi(local.substr(colon + 1), nullptr, 16) == port) out.push_back(inode);
  }
  return out;
}

}  // namespace

absl::StatusOr<pid_t> PidListeningOn(int port) {
  std::vector<std::string> inodes = ListeningInodes("/proc/net/tcp", port);
  for (const std::string& i : ListeningInodes("/proc/net/tcp6", port)) inodes.push_back(i);
  if (inodes.empty()) return absl::NotFoundError(absl::StrCat("no process listens on TCP port ", port));
  std::vector<std::string> targets;
  for (const std::string& i : inodes) targets.push_back(absl::StrCat("socket:[", i, "]"));
  DIR* proc = opendir("/proc");
  if (proc == nullptr) return absl::NotFoundError("/proc cannot be read");
  std::optional<pid_t> found;
  while (dirent* entry = readdir(proc)) {
    int pid = 0;
    if (!absl::SimpleAtoi(entry->d_name, &pid)) continue;
    const std::string fd_dir = absl::StrCat("/proc/", pid, "/fd");
    DIR* fds = opendir(fd_dir.c_str());
    if (fds == nullptr) continue;
    while (dirent* fd = readdir(fds)) {
      char target[128];
      const std::string link = absl::StrCat(fd_dir, "/", fd->d_name);
      const ssize_t n = readlink(link.c_str(), target, sizeof(target) - 1);
      if (n <= 0) continue;
      target[n] = '\0';
      if (std::find(targets.begin(), targets.end(), target) != targets.end()) {
        found = pid;
        break;
      }
    }
    closedir(fds);
    if (found) break;
  }
  closedir(proc);
  if (!found) return absl::NotFoundError(absl::StrCat("the process listening on TCP port ", port, " is not visible"));
  return *found;
}

absl::StatusOr<ProcSample> ReadProc(pid_t pid) {
  std::ifstream stat(absl::StrCat("/proc/", pid, "/stat"));
  std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
  const size_t paren = text.rfind(')');
  if (text.empty() || paren == std::string::npos) return absl::NotFoundError(absl::StrCat("pid ", pid, " is gone"));
  // After "pid (comm)": state is field 3; utime and stime are fields 14 and 15.
  std::vector<std::string> fields = absl::StrSplit(text.substr(paren + 2), ' ', absl::SkipEmpty());
  if (fields.size() < 13) return absl::NotFoundError(absl::StrCat("/proc/", pid, "/stat: too short"));
  double utime = 0, stime = 0;
  if (!absl::SimpleAtod(fields[11], &utime) || !absl::SimpleAtod(fields[12], &stime)) {
    return absl::NotFoundError(absl::StrCat("/proc/", pid, "/stat: unreadable times"));
  }
  ProcSample s;
  s.cpu_s = (utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
  std::ifstream status(absl::StrCat("/proc/", pid, "/status"));
  std::string line;
  while (std::getline(status, line)) {
    if (absl::StartsWith(line, "VmRSS:")) {
      double kb = 0;
      std::istringstream(line.substr(6)) >> kb;
      s.rss_mb = kb / 1024.0;
    }
  }
  return s;
}

void ProcWatch::Sample(double wall_s, bool after_mark) {
  if (!alive_) return;
  const absl::StatusOr<ProcSample> s = ReadProc(pid_);
  if (!s.ok()) {
    alive_ = false;
    return;
  }
  if (!first_) {
    first_ = *s;
    first_wall_ = wall_s;
    rss_first_ = s->rss_mb;
  }
  if (last_ && wall_s - last_wall_ >= 0.5) {
    const double cores = (s->cpu_s - last_->cpu_s) / (wall_s - last_wall_);
    cpu_peak_ = std::max(cpu_peak_, cores);
    cpu_series_.emplace_back(wall_s, cores);
  }
  if (!last_ || wall_s - last_wall_ >= 0.5) {
    last_ = *s;
    last_wall_ = wall_s;
  }
  rss_peak_ = std::max(rss_peak_, s->rss_mb);
  rss_last_ = s->rss_mb;
  if (after_mark) {
    if (!rss_mark_) rss_mark_ = s->rss_mb;
    rss_peak_after_mark_ = std::max(rss_peak_after_mark_, s->rss_mb);
  }
}

std::optional<double> ProcWatch::rss_growth_after_mark_pct() const {
  if (!rss_mark_ || *rss_mark_ <= 0) return std::nullopt;
  return 100.0 * (rss_peak_after_mark_ - *rss_mark_) / *rss_mark_;
}

double ProcWatch::cpu_cores_mean() const {
  if (!first_ || !last_ || last_wall_ <= first_wall_) return 0.0;
  return (last_->cpu_s - first_->cpu_s) / (last_wall_ - first_wall_);
}

}  // namespace forklane::load
