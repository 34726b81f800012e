#include "services/fleet_monitor/session_registry.h"

#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"

namespace forklane::services::fleet_monitor {

SessionRegistry::Sent SessionRegistry::Session::Write(
    std::shared_ptr<const ::forklane::fleet::v1::MonitorMessage> message, int64_t seq) {
  absl::MutexLock lock(&mu_);
  if (link_ == nullptr) return Sent::kClosed;
  if (seq > 0) {
    if (seq <= last_seq_) return Sent::kStale;
    last_seq_ = seq;
  }
  return link_->Write(std::move(message)) ? Sent::kSent : Sent::kClosed;
}

bool SessionRegistry::Session::Cancel() {
  absl::MutexLock lock(&mu_);
  if (link_ == nullptr) return false;
  link_->Cancel();
  return true;
}

void SessionRegistry::Session::Close() {
  absl::MutexLock lock(&mu_);
  link_ = nullptr;
}

absl::StatusOr<std::shared_ptr<SessionRegistry::Session>> SessionRegistry::Open(const std::string& forklift,
                                                                                Link* link) {
  absl::MutexLock lock(&mu_);
  auto [it, added] = sessions_.try_emplace(forklift, nullptr);
  if (!added) return absl::AlreadyExistsError(absl::StrCat("forklift '", forklift, "' is already connected"));
  it->second = std::make_shared<Session>(link);
  return it->second;
}

void SessionRegistry::Close(const std::string& forklift, const std::shared_ptr<Session>& session) {
  {
    absl::MutexLock lock(&mu_);
    const auto it = sessions_.find(forklift);
    if (it != sessions_.end() && it->second == session) sessions_.erase(it);
  }
  session->Close();
}

std::shared_ptr<SessionRegistry::Session> SessionRegistry::Find(const std::string& forklift) const {
  absl::ReaderMutexLock lock(&mu_);
  const auto it = sessions_.find(forklift);
  return it == sessions_.end() ? nullptr : it->second;
}

SessionRegistry::Sent SessionRegistry::Send(const std::string& forklift,
                                            std::shared_ptr<const ::forklane::fleet::v1::MonitorMessage> message,
                                            int64_t seq) {
  const std::shared_ptr<Session> session = Find(forklift);
  if (session == nullptr) return Sent::kNoSession;
  return session->Write(std::move(message), seq);
}

bool SessionRegistry::Cancel(const std::string& forklift) {
  const std::shared_ptr<Session> session = Find(forklift);
  return session != nullptr && session->Cancel();
}

void SessionRegistry::CancelAll() {
  std::vector<std::shared_ptr<Session>> all;
  {
    absl::ReaderMutexLock lock(&mu_);
    for (const auto& [id, session] : sessions_) all.push_back(session);
  }
  for (const std::shared_ptr<Session>& session : all) session->Cancel();
}

}  // namespace forklane::services::fleet_monitor
