// The live forklift links of the fleet monitor: one session per connected
// forklift (its Connect stream), by forklift id. Commands from the fleet
// supervisor reach forklifts through it.
//
// A session's stream belongs to its Connect handler, which ends it by
// returning; Close() is called before that, and after Close() returns no
// write reaches the stream (a write racing with it waits, then finds the
// session closed). Directives (routes, stops) carry the sequence number the
// supervisor gave them: one older than the last delivered to that forklift
// is stale and dropped. Thread-safe.
#ifndef FORKLANE_SERVICES_FLEET_MONITOR_SESSION_REGISTRY_H_
#define FORKLANE_SERVICES_FLEET_MONITOR_SESSION_REGISTRY_H_

#include <cstdint>
#include <memory>
#include <string>

#include "absl/container/flat_hash_map.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "forklane/fleet/v1/fleet_monitor_service.grpc.pb.h"
#include "grpcpp/server_context.h"

namespace forklane::services::fleet_monitor {

class SessionRegistry {
 public:
  using Stream =
      grpc::ServerReaderWriter<::forklane::fleet::v1::MonitorMessage, ::forklane::fleet::v1::ForkliftMessage>;
  class Session;

  enum class Sent { kSent, kNoSession, kClosed, kStale };

  // Opens the session of `forklift`. kAlreadyExists while it has one.
  absl::StatusOr<std::shared_ptr<Session>> Open(const std::string& forklift, grpc::ServerContext* context,
                                                Stream* stream);
  // Closes `session` and removes it, if it is still `forklift`'s.
  void Close(const std::string& forklift, const std::shared_ptr<Session>& session);

  // Writes `message` to the forklift's stream. `seq` > 0 for a directive.
  Sent Send(const std::string& forklift, const ::forklane::fleet::v1::MonitorMessage& message, int64_t seq = 0);
  // Cancels the forklift's stream (its Connect handler then ends); false
  // when it has no session.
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
  Session(grpc::ServerContext* context, Stream* stream) : context_(context), stream_(stream) {}

  Sent Write(const ::forklane::fleet::v1::MonitorMessage& message, int64_t seq);
  bool Cancel();
  void Close();

 private:
  absl::Mutex mu_;
  grpc::ServerContext* context_ ABSL_GUARDED_BY(mu_);  // null once closed
  Stream* stream_ ABSL_GUARDED_BY(mu_);
  int64_t last_seq_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace forklane::services::fleet_monitor

#endif  // FORKLANE_SERVICES_FLEET_MONITOR_SESSION_REGISTRY_H_
