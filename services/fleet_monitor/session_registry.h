// The live forklift links of the fleet monitor: one session per connected
// forklift (its Connect stream), by forklift id. Commands from the fleet
// supervisor reach forklifts through it.
//
// A session writes through its Link, the write end of the forklift's stream
// (the Connect reactor, fleet_monitor_service.cc), which queues and never
// blocks. The link belongs to its stream's handler, which calls Close()
// before the stream ends; after Close() returns no write reaches the link
// (a write racing with it waits, then finds the session closed). Directives
// (routes, stops) carry the sequence number the supervisor gave them: one
// older than the last delivered to that forklift is stale and dropped.
// Thread-safe.
#ifndef FORKLANE_SERVICES_FLEET_MONITOR_SESSION_REGISTRY_H_
#define FORKLANE_SERVICES_FLEET_MONITOR_SESSION_REGISTRY_H_

#include <cstdint>
#include <memory>
#include <string>

#include "absl/container/flat_hash_map.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "forklane/fleet/v1/fleet_monitor_service.pb.h"

namespace forklane::services::fleet_monitor {

class SessionRegistry {
 public:
  // The write end of one forklift's stream.
  class Link {
   public:
    virtual ~Link() = default;
    // Hands `message` to the stream without waiting for it to be sent;
    // false when the stream is known to be closed.
    virtual bool Write(std::shared_ptr<const ::forklane::fleet::v1::MonitorMessage> message) = 0;
    // Cancels the stream: its handler then ends it.
    virtual void Cancel() = 0;
  };
  class Session;

  enum class Sent { kSent, kNoSession, kClosed, kStale };

  // Opens the session of `forklift` over `link`, which must stay valid
  // until the session is closed. kAlreadyExists while it has one.
  absl::StatusOr<std::shared_ptr<Session>> Open(const std::string& forklift, Link* link);
  // Closes `session` and removes it, if it is still `forklift`'s.
  void Close(const std::string& forklift, const std::shared_ptr<Session>& session);

  // Writes `message` to the forklift's stream. `seq` > 0 for a directive.
  Sent Send(const std::string& forklift, std::shared_ptr<const ::forklane::fleet::v1::MonitorMessage> message,
            int64_t seq = 0);
  // Cancels the forklift's stream (its handler then ends it); false when it
  // has no session.
  bool Cancel(const std::string& forklift);
  // Cancels every stream.
  void CancelAll();

 private:
  std::shared_ptr<Session> Find(const std::string& forklift) const;

  mutable absl::Mutex mu_;
  absl::flat_hash_map<std::string, std::shared_ptr<Session>> sessions_ ABSL_GUARDED_BY(mu_);
};

class SessionRegistry::Session {
 public:
  explicit Session(Link* link) : link_(link) {}

  Sent Write(std::shared_ptr<const ::forklane::fleet::v1::MonitorMessage> message, int64_t seq);
  bool Cancel();
  void Close();

 private:
  absl::Mutex mu_;
  Link* link_ ABSL_GUARDED_BY(mu_);  // null once closed
  int64_t last_seq_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace forklane::services::fleet_monitor

#endif  // FORKLANE_SERVICES_FLEET_MONITOR_SESSION_REGISTRY_H_
