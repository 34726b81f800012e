#include "tools/load/virtual_fleet.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <limits>
#include <set>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "grpcpp/grpcpp.h"
#include "services/common/client.h"
#include "services/common/route_proto.h"
#include "spdlog/spdlog.h"

namespace forklane::load {

namespace fleet_v1 = ::forklane::fleet::v1;

namespace {

constexpr size_t kSentRing = 128;  // reports remembered per forklift, for the relay's latency

std::shared_ptr<grpc::Channel> ForkliftChannel(const std::string& address) {
  // The forklift's own channel options (forklift_agent.cc: the services'
  // keepalive, pinging also without calls, no limit on pings between data
  // frames, no retry filter), its reconnects 100 ms and then up to 2 s apart,
  // and one TCP connection per virtual forklift, as one process per forklift
  // would have.
  services::ChannelOptions options;
  options.keepalive_permit_without_calls = true;
  options.max_pings_without_data = 0;
  options.initial_reconnect_backoff = absl::Milliseconds(100);
  options.max_reconnect_backoff = absl::Seconds(2);
  options.own_connection = true;
  options.retries = false;
  return services::MakeChannel(address, options);
}

}  // namespace

struct VirtualFleet::Forklift {
  ForkliftInit init;
  mutable absl::Mutex mu;
  std::unique_ptr<VirtualBody> body ABSL_GUARDED_BY(mu);
  std::unique_ptr<Session> session ABSL_GUARDED_BY(mu);
  std::vector<std::unique_ptr<Session>> ended ABSL_GUARDED_BY(mu);  // kept until the fleet goes
  absl::Time next_report ABSL_GUARDED_BY(mu);
  absl::Time reconnect_at ABSL_GUARDED_BY(mu) = absl::InfinitePast();
  absl::Duration backoff ABSL_GUARDED_BY(mu) = absl::Milliseconds(100);
  int reported_step ABSL_GUARDED_BY(mu) = -1;
  bool done_reported ABSL_GUARDED_BY(mu) = true;
  bool death_reported ABSL_GUARDED_BY(mu) = false;
  Ticks died_at ABSL_GUARDED_BY(mu) = 0;
  std::array<std::pair<Ticks, double>, kSentRing> sent ABSL_GUARDED_BY(mu) = {};  // (report time, wall s)
  std::array<bool, kSentRing> measured ABSL_GUARDED_BY(mu) = {};
  size_t sent_next ABSL_GUARDED_BY(mu) = 0;
  std::vector<RouteArrival> routes ABSL_GUARDED_BY(mu);
  fleet_v1::Trajectory trajectory ABSL_GUARDED_BY(mu);
  std::vector<sim::NodeEvent> unreported ABSL_GUARDED_BY(mu);  // taken for Trajectories(), recorded
};

// One Connect stream. Start* calls are made outside the forklift's mutex
// (a reaction may run on the calling thread); at most one write is under
// way. A hold keeps the reactor open while it may still write.
class VirtualFleet::Session final : public grpc::ClientBidiReactor<fleet_v1::ForkliftMessage, fleet_v1::MonitorMessage> {
 public:
  Session(VirtualFleet& fleet, Forklift& forklift, fleet_v1::ForkliftMessage hello)
      : fleet_(fleet), forklift_(forklift), stub_(fleet_v1::FleetMonitor::NewStub(ForkliftChannel(fleet.config_.fleet_address))) {
    stub_->async()->Connect(&context_, this);
    AddHold();
    {
      absl::MutexLock lock(&mu_);
      queue_.push_back(std::move(hello));
    }
    StartRead(&in_);
    StartCall();
    Pump();
  }

  // Queues `m` and writes it when the previous write is done. False when
  // the stream no longer takes writes.
  bool Send(fleet_v1::ForkliftMessage m) ABSL_LOCKS_EXCLUDED(mu_) {
    {
      absl::MutexLock lock(&mu_);
      if (finished_ || closing_) return false;
      if (writing_ || !queue_.empty()) {
        // The previous write is still under way: a report is skipped (the
        // forklift's blocking write would have waited instead), any other
        // message waits its turn.
        if (m.has_progress()) return false;
      }
      queue_.push_back(std::move(m));
    }
    Pump();
    return true;
  }
  bool busy() const ABSL_LOCKS_EXCLUDED(mu_) {
    absl::MutexLock lock(&mu_);
    return writing_ || !queue_.empty();
  }
  // The last writes (Goodbye, or a dead forklift's last report) are queued:
  // then WritesDone.
  void Close() ABSL_LOCKS_EXCLUDED(mu_) {
    {
      absl::MutexLock lock(&mu_);
      closing_ = true;
    }
    Pump();
  }
  void Cancel() { context_.TryCancel(); }
  bool linked() const ABSL_LOCKS_EXCLUDED(mu_) {
    absl::MutexLock lock(&mu_);
    return linked_ && !done_;
  }
  bool done() const ABSL_LOCKS_EXCLUDED(mu_) {
    absl::MutexLock lock(&mu_);
    return done_;
  }
  // It ended itself (Goodbye or death): its end is no dropped stream.
  void ExpectEnd() ABSL_LOCKS_EXCLUDED(mu_) {
    absl::MutexLock lock(&mu_);
    expected_end_ = true;
  }

  void OnWriteDone(bool ok) override {
    {
      absl::MutexLock lock(&mu_);
      writing_ = false;
      if (!ok) {
        finished_ = true;  // the stream is broken: the read side will end too
        queue_.clear();
      } else {
        if (current_.has_hello()) linked_ = true;
        if (current_.has_hello()) fleet_.counters_.hellos++;
        if (current_.has_progress()) fleet_.counters_.reports++;
      }
    }
    Pump();
  }
  void OnWritesDoneDone(bool) override {
    {
      absl::MutexLock lock(&mu_);
      writes_done_in_flight_ = false;
      finished_ = true;
    }
    Pump();
  }
  void OnReadDone(bool ok) override {
    if (!ok) {
      {
        absl::MutexLock lock(&mu_);
        finished_ = true;
        queue_.clear();
      }
      Pump();
      return;
    }
    fleet_.OnMessage(forklift_, in_);
    StartRead(&in_);
  }
  void OnDone(const grpc::Status& status) override {
    bool dropped = false;
    {
      absl::MutexLock lock(&mu_);
      dropped = !expected_end_ && !fleet_.stopping_;
      done_ = true;
    }
    if (dropped && status.error_code() == grpc::StatusCode::CANCELLED &&
        absl::StrContains(status.error_message(), "Cancelled on the server side")) {
      fleet_.counters_.links_ended_by_monitor++;
      spdlog::info("link ended by the monitor forklift={}", forklift_.init.id);
    } else if (dropped) {
      fleet_.counters_.dropped_streams++;
      spdlog::warn("stream dropped forklift={} code={} message=\"{}\"", forklift_.init.id,
                   static_cast<int>(status.error_code()), status.error_message());
    }
  }

 private:
  // Starts the next write, WritesDone, or lets the reactor finish.
  void Pump() ABSL_LOCKS_EXCLUDED(mu_) {
    enum { kNothing, kWrite, kWritesDone, kRelease } action = kNothing;
    {
      absl::MutexLock lock(&mu_);
      if (writing_ || writes_done_in_flight_) return;
      if (!finished_ && !queue_.empty()) {
        current_ = std::move(queue_.front());
        queue_.pop_front();
        writing_ = true;
        action = kWrite;
      } else if (!finished_ && closing_ && !writes_done_sent_) {
        writes_done_sent_ = true;
        writes_done_in_flight_ = true;
        action = kWritesDone;
      } else if (finished_ && !released_) {
        released_ = true;
        action = kRelease;
      }
    }
    switch (action) {
      case kWrite: StartWrite(&current_); break;
      case kWritesDone: StartWritesDone(); break;
      case kRelease: RemoveHold(); break;
      case kNothing: break;
    }
  }

  VirtualFleet& fleet_;
  Forklift& forklift_;
  std::unique_ptr<fleet_v1::FleetMonitor::Stub> stub_;
  grpc::ClientContext context_;
  fleet_v1::MonitorMessage in_;
  fleet_v1::ForkliftMessage current_;  // the write under way
  mutable absl::Mutex mu_;
  std::deque<fleet_v1::ForkliftMessage> queue_ ABSL_GUARDED_BY(mu_);
  bool writing_ ABSL_GUARDED_BY(mu_) = false;
  bool closing_ ABSL_GUARDED_BY(mu_) = false;
  bool writes_done_sent_ ABSL_GUARDED_BY(mu_) = false;
  bool writes_done_in_flight_ ABSL_GUARDED_BY(mu_) = false;
  bool finished_ ABSL_GUARDED_BY(mu_) = false;  // no more writes
  bool released_ ABSL_GUARDED_BY(mu_) = false;
  bool linked_ ABSL_GUARDED_BY(mu_) = false;
  bool expected_end_ ABSL_GUARDED_BY(mu_) = false;
  bool done_ ABSL_GUARDED_BY(mu_) = false;
};

VirtualFleet::VirtualFleet(const map::WarehouseMap& map, const fleet::Clock& clock, FleetConfig config,
                           std::vector<ForkliftInit> forklifts, absl::Time run_start)
    : map_(map), clock_(clock), config_(std::move(config)), run_start_(run_start), rng_(config_.seed) {
  const Ticks now = clock_.Now();
  for (ForkliftInit& init : forklifts) {
    auto f = std::make_unique<Forklift>();
    absl::MutexLock lock(&f->mu);
    f->body = std::make_unique<VirtualBody>(map_, init.node, init.heading_deg, now);
    f->trajectory.set_forklift_id(init.id);
    f->init = std::move(init);
    by_id_[f->init.id] = f.get();
    forklifts_.push_back(std::move(f));
  }
}

VirtualFleet::~VirtualFleet() { Stop(absl::Seconds(5)); }

void VirtualFleet::Connect(Forklift& f) {
  fleet_v1::ForkliftMessage hello;
  const sim::Pose pose = f.body->pose();
  hello.mutable_hello()->set_forklift_id(f.init.id);
  hello.mutable_hello()->set_node(map_.node(f.body->node()).id);
  hello.mutable_hello()->mutable_pose()->set_x(pose.x);
  hello.mutable_hello()->mutable_pose()->set_y(pose.y);
  hello.mutable_hello()->mutable_pose()->set_heading_deg(pose.heading_deg);
  hello.mutable_hello()->set_battery(1.0);
  if (f.trajectory.visits_size() == 0) {
    fleet_v1::Visit* v = f.trajectory.add_visits();
    v->set_node(hello.hello().node());
    v->set_arrive_s(TicksToSeconds(clock_.Now()));
  }
  if (f.session) f.ended.push_back(std::move(f.session));
  f.session = std::make_unique<Session>(*this, f, std::move(hello));
}

void VirtualFleet::Start() {
  const absl::Time now = absl::Now();
  const int n = static_cast<int>(forklifts_.size());
  for (int i = 0; i < n; ++i) {
    Forklift& f = *forklifts_[static_cast<size_t>(i)];
    absl::MutexLock lock(&f.mu);
    // Reports spread evenly over the period, as independent forklifts' are.
    f.next_report = now + config_.report_period * (static_cast<double>(i) / std::max(1, n));
    Connect(f);
  }
  ticker_ = std::thread([this] { Tick(); });
}

std::string VirtualFleet::IdAt(int64_t index) const {
  if (index < 0 || static_cast<size_t>(index) >= forklifts_.size()) return "";
  return forklifts_[static_cast<size_t>(index)]->init.id;
}

int VirtualFleet::connected() const {
  int n = 0;
  for (const auto& f : forklifts_) {
    absl::MutexLock lock(&f->mu);
    if (f->session && f->session->linked()) ++n;
  }
  return n;
}

void VirtualFleet::Tick() {
  absl::Time last = absl::Now();
  while (!ticker_stop_) {
    const absl::Time now = absl::Now();
    const double dt_s = absl::ToDoubleSeconds(now - last);
    last = now;
    for (size_t i = 0; i < forklifts_.size(); ++i) {
      const absl::Time began = absl::Now();
      TickOne(*forklifts_[i], now, dt_s);
      const int64_t us = absl::ToInt64Microseconds(absl::Now() - began);
      if (us > counters_.ticker_one_max_us) {
        counters_.ticker_one_max_us = us;
        counters_.ticker_one_max_index = static_cast<int64_t>(i);
      }
    }
    const absl::Time ended = absl::Now();
    if (const int64_t us = absl::ToInt64Microseconds(ended - now); us > counters_.ticker_pass_max_us) {
      counters_.ticker_pass_max_us = us;
      counters_.ticker_pass_max_at_ms = absl::ToInt64Milliseconds(ended - run_start_);
    }
    absl::SleepFor(absl::Milliseconds(2));
  }
}

void VirtualFleet::TickOne(Forklift& f, absl::Time now, double dt_s) {
  Session* session = nullptr;
  fleet_v1::ForkliftMessage report;
  bool last_words = false;
  {
    absl::MutexLock lock(&f.mu);
    if (f.death_reported) return;
    if (!f.session || f.session->done()) {
      if (stopping_) return;
      if (f.reconnect_at == absl::InfinitePast()) {
        f.reconnect_at = now + f.backoff;
        f.backoff = std::min(f.backoff * 2, absl::Seconds(2));
        return;
      }
      if (now < f.reconnect_at) return;
      f.reconnect_at = absl::InfinitePast();
      f.body->Stop(clock_.Now());  // without its link it drives no further (forklift_agent.cc)
      f.done_reported = true;
      Connect(f);
      return;
    }
    if (f.session->linked()) f.backoff = absl::Milliseconds(100);
    // Local delays, at their rates, on moving forklifts.
    if (dt_s > 0 && !f.body->route().empty() && !f.body->route_done() && !f.body->dead() && !stopping_) {
      const double wh_hours = dt_s * config_.time_scale / 3600.0;
      const Ticks t = clock_.Now();
      absl::MutexLock rlock(&random_mu_);
      std::uniform_real_distribution<double> u(0.0, 1.0);
      if (config_.stalls_per_hour > 0 && u(rng_) < config_.stalls_per_hour * wh_hours) {
        f.body->Stall(t + SecondsToTicks(config_.stall_s), t);
        counters_.stalls++;
      } else if (config_.slows_per_hour > 0 && u(rng_) < config_.slows_per_hour * wh_hours) {
        f.body->Slow(config_.slow_factor, t + SecondsToTicks(config_.slow_s), t);
        counters_.slows++;
      }
    }
    if (now < f.next_report) return;
    f.next_report += config_.report_period;
    if (f.next_report < now) f.next_report = now + config_.report_period;  // fell behind: no burst
    if (!f.session->linked() && f.session->busy()) return;  // its Hello is still on the way
    if (f.session->busy()) {
      counters_.reports_skipped++;
      return;
    }
    report = Report(f, clock_.Now(), WallS(absl::Now()));  // the pass may have run a while
    last_words = f.death_reported;
    session = f.session.get();
    if (last_words) session->ExpectEnd();
  }
  // The session lives as long as the forklift (ended ones are kept).
  if (!session->Send(std::move(report))) counters_.reports_skipped++;
  if (last_words) session->Close();
}

// Its own record of what it drove (the monitor's GetTrajectories rules).
void VirtualFleet::Record(Forklift& f, const sim::NodeEvent& e) {
  const std::string& node = map_.node(e.node).id;
  fleet_v1::Visit* last =
      f.trajectory.visits_size() > 0 ? f.trajectory.mutable_visits(f.trajectory.visits_size() - 1) : nullptr;
  if (e.departed) {
    if (last != nullptr && !last->has_depart()) {
      last->set_has_depart(true);
      last->set_depart_s(TicksToSeconds(e.time));
    }
  } else if (last != nullptr && !last->has_depart() && last->node() == node) {
    // A route that starts where it stands: the same visit.
  } else {
    fleet_v1::Visit* v = f.trajectory.add_visits();
    v->set_node(node);
    v->set_arrive_s(TicksToSeconds(e.time));
  }
}

fleet_v1::ForkliftMessage VirtualFleet::Report(Forklift& f, Ticks now, double wall_s) {
  VirtualBody& body = *f.body;
  body.Advance(now);
  fleet_v1::ForkliftMessage m;
  fleet_v1::Progress* p = m.mutable_progress();
  const sim::Pose pose = body.pose();
  p->set_time_s(TicksToSeconds(now));
  p->mutable_pose()->set_x(pose.x);
  p->mutable_pose()->set_y(pose.y);
  p->mutable_pose()->set_heading_deg(pose.heading_deg);
  p->set_problem(fleet_v1::PROBLEM_NONE);
  p->set_battery(1.0);
  p->set_speed_factor(body.speed_factor());
  p->set_stalled_until_s(body.stalled_until() > now ? TicksToSeconds(body.stalled_until()) : 0.0);
  p->set_speed_mps(0.0);  // as the ideal forklift: not modelled
  std::vector<sim::NodeEvent> events = std::move(f.unreported);  // recorded already
  f.unreported.clear();
  const size_t recorded = events.size();
  for (const sim::NodeEvent& e : body.TakeEvents()) events.push_back(e);
  for (size_t i = 0; i < events.size(); ++i) {
    const sim::NodeEvent& e = events[i];
    fleet_v1::NodeEvent* out = p->add_node_events();
    out->set_node(map_.node(e.node).id);
    out->set_departed(e.departed);
    out->set_time_s(TicksToSeconds(e.time));
    if (i >= recorded) Record(f, e);
  }
  const int step = body.reached_step();
  if (step > f.reported_step && static_cast<size_t>(step) < body.route().steps.size()) {
    f.reported_step = step;
    p->set_reached_node(map_.node(body.route().steps[static_cast<size_t>(step)].node).id);
  }
  if (body.route_done() && !f.done_reported) {
    f.done_reported = true;
    p->set_route_done(true);
  }
  if (std::optional<BlockedAhead> blocked = body.TakeBlockedAhead()) {
    p->set_problem(fleet_v1::PROBLEM_BLOCKED_ARC);
    p->mutable_blocked_arc()->set_from(map_.node(blocked->from).id);
    p->mutable_blocked_arc()->set_to(map_.node(blocked->to).id);
    counters_.blocked_reports++;
    absl::MutexLock lock(&faults_mu_);
    first_block_report_.emplace(blocked->fault_id, wall_s);
  }
  if (body.dead() && !f.death_reported) {
    f.death_reported = true;
    f.died_at = now;
    p->set_problem(fleet_v1::PROBLEM_FAULT);
    counters_.killed++;
  }
  f.sent[f.sent_next] = {now, wall_s};
  f.measured[f.sent_next] = false;
  f.sent_next = (f.sent_next + 1) % kSentRing;
  return m;
}

void VirtualFleet::OnMessage(Forklift& f, const fleet_v1::MonitorMessage& message) {
  const Ticks now = clock_.Now();
  const double wall_s = WallS(absl::Now());
  if (message.has_body_seen()) {
    counters_.bodies_seen++;
    const fleet_v1::BodySeen& seen = message.body_seen();
    const auto it = by_id_.find(seen.forklift_id());
    if (it == by_id_.end() || it->second == &f) return;
    Forklift& other = *it->second;
    const Ticks t = SecondsToTicks(seen.time_s());
    // A forklift given a route is told at once of the bodies standing near
    // it, each with the time it was last relayed (up to a refresh ago):
    // those are no measure of a report's handling. Only a body reaching a
    // forklift that had its route before the report was made counts.
    double route_since = 0.0;
    {
      absl::MutexLock lock(&f.mu);
      if (!f.routes.empty()) route_since = f.routes.back().wall_s;
    }
    std::optional<double> latency_ms;
    {
      absl::MutexLock lock(&other.mu);
      for (size_t back = 1; back <= kSentRing; ++back) {  // newest first: usually the last one
        const size_t i = (other.sent_next + kSentRing - back) % kSentRing;
        if (other.sent[i].first == t && other.sent[i].second > 0 && !other.measured[i]) {
          if (other.sent[i].second < route_since) break;  // a replay for the new route
          other.measured[i] = true;
          latency_ms = (wall_s - other.sent[i].second) * 1000.0;
          break;
        }
      }
    }
    if (latency_ms) report_handling_.Add(wall_s, *latency_ms);
    return;
  }
  absl::MutexLock lock(&f.mu);
  VirtualBody& body = *f.body;
  if (message.has_route()) {
    absl::StatusOr<routing::Route> route = services::RouteFromProto(map_, message.route());
    if (!route.ok()) {
      counters_.bad_routes++;
      spdlog::warn("bad route forklift={} error=\"{}\"", f.init.id, std::string(route.status().message()));
      return;
    }
    counters_.routes++;
    body.SetRoute(*std::move(route), now);
    RouteArrival arrival{wall_s, now, {}};
    {
      absl::MutexLock watch_lock(&faults_mu_);
      for (size_t w = 0; w < watched_arcs_.size(); ++w) {
        if (body.RouteAhead(watched_arcs_[w].first, watched_arcs_[w].second)) {
          arrival.drives_watched.push_back(static_cast<int>(w));
        }
      }
    }
    f.routes.push_back(std::move(arrival));
    f.reported_step = -1;
    f.done_reported = false;
  } else if (message.has_stop()) {
    counters_.stops++;
    body.Stop(now);
    f.done_reported = true;
  } else if (message.has_fault()) {
    counters_.faults++;
    const fleet_v1::Fault& fault = message.fault();
    const bool own = fault.forklift_id() == f.init.id && !fault.has_position();
    switch (fault.kind()) {
      case fleet_v1::FAULT_KIND_KILL_FORKLIFT:
        if (own) body.Kill(now);
        break;
      case fleet_v1::FAULT_KIND_STALL_FORKLIFT:
        if (own) body.Stall(now + SecondsToTicks(fault.duration_s()), now);
        break;
      case fleet_v1::FAULT_KIND_SLOW_FORKLIFT:
        if (own) body.Slow(fault.speed_factor(), std::numeric_limits<Ticks>::max(), now);
        break;
      case fleet_v1::FAULT_KIND_BLOCK_ARC: {
        const std::optional<map::NodeIndex> a = map_.FindNode(fault.arc().from());
        const std::optional<map::NodeIndex> b = map_.FindNode(fault.arc().to());
        if (a && b) body.BlockArc(fault.id(), *a, *b);
        break;
      }
      default: break;  // obstacles, drains: nothing an ideal forklift senses
    }
  } else if (message.has_fault_cleared()) {
    body.ClearBlock(message.fault_cleared());
  }
}

void VirtualFleet::Stop(absl::Duration grace) {
  if (stopping_.exchange(true)) return;
  ticker_stop_ = true;
  if (ticker_.joinable()) ticker_.join();
  for (const auto& f : forklifts_) {
    Session* session = nullptr;
    {
      absl::MutexLock lock(&f->mu);
      if (!f->session || f->session->done()) continue;
      session = f->session.get();
      session->ExpectEnd();
    }
    fleet_v1::ForkliftMessage bye;
    bye.mutable_goodbye()->set_reason("shut down");
    (void)session->Send(std::move(bye));
    session->Close();
  }
  const absl::Time deadline = absl::Now() + grace;
  auto all_done = [this] {
    for (const auto& f : forklifts_) {
      absl::MutexLock lock(&f->mu);
      if (f->session && !f->session->done()) return false;
    }
    return true;
  };
  while (!all_done() && absl::Now() < deadline) absl::SleepFor(absl::Milliseconds(20));
  for (const auto& f : forklifts_) {
    absl::MutexLock lock(&f->mu);
    if (f->session && !f->session->done()) f->session->Cancel();
  }
  while (!all_done()) absl::SleepFor(absl::Milliseconds(20));
  absl::SleepFor(absl::Milliseconds(50));  // the last OnDone returns
}

std::vector<std::string> VirtualFleet::RoutesThrough(map::NodeIndex a, map::NodeIndex b) {
  std::vector<std::string> out;
  const Ticks now = clock_.Now();
  for (const auto& f : forklifts_) {
    absl::MutexLock lock(&f->mu);
    f->body->Advance(now);
    if (f->body->RouteAhead(a, b)) out.push_back(f->init.id);
  }
  return out;
}

std::string VirtualFleet::RandomMovingForklift(std::mt19937_64& rng) {
  std::vector<std::string> moving;
  for (const auto& f : forklifts_) {
    absl::MutexLock lock(&f->mu);
    if (!f->body->dead() && !f->death_reported && !f->body->route().empty() && !f->body->route_done() &&
        f->session && f->session->linked()) {
      moving.push_back(f->init.id);
    }
  }
  if (moving.empty()) return "";
  return moving[std::uniform_int_distribution<size_t>(0, moving.size() - 1)(rng)];
}

std::optional<std::pair<map::NodeIndex, map::NodeIndex>> VirtualFleet::BusiestArc() {
  std::map<std::pair<map::NodeIndex, map::NodeIndex>, int> count;
  const Ticks now = clock_.Now();
  for (const auto& f : forklifts_) {
    absl::MutexLock lock(&f->mu);
    f->body->Advance(now);
    const std::vector<routing::RouteStep>& steps = f->body->route().steps;
    const int from = std::max(0, f->body->reached_step());
    // Only arcs at least two steps ahead: one a forklift is about to drive
    // could not be blocked in front of it in time.
    for (size_t k = static_cast<size_t>(from) + 1; k + 1 < steps.size(); ++k) {
      map::NodeIndex x = steps[k].node, y = steps[k + 1].node;
      if (x == y) continue;
      if (y < x) std::swap(x, y);
      ++count[{x, y}];
    }
  }
  std::optional<std::pair<map::NodeIndex, map::NodeIndex>> best;
  int most = 0;
  for (const auto& [arc, n] : count) {
    if (n > most) {
      most = n;
      best = arc;
    }
  }
  return best;
}

FaultRouteFigures FaultRoutes(const BlockedArcRun& arc, const std::vector<std::string>& ids,
                              const std::function<std::vector<RouteArrival>(const std::string&)>& routes) {
  FaultRouteFigures out;
  const std::set<std::string> at_block(arc.drove_at_block.begin(), arc.drove_at_block.end());
  auto drives = [&arc](const RouteArrival& r) {
    return std::find(r.drives_watched.begin(), r.drives_watched.end(), arc.watch) != r.drives_watched.end();
  };
  for (const std::string& id : ids) {
    const std::vector<RouteArrival> got = routes(id);
    const RouteArrival* driven = nullptr;  // the route it drove at the report
    for (const RouteArrival& r : got) {
      if (r.wall_s <= arc.first_report_s) driven = &r;
    }
    const bool needs =
        driven == nullptr || driven->wall_s <= arc.blocked_s ? at_block.contains(id) : drives(*driven);
    if (!needs) {
      if (at_block.contains(id)) ++out.not_needed;
      continue;
    }
    bool found = false;
    for (const RouteArrival& r : got) {
      if (r.wall_s <= arc.first_report_s) continue;
      if (r.wall_s - arc.first_report_s <= 30.0) {
        out.samples.push_back(
            {static_cast<float>(r.wall_s), static_cast<float>((r.wall_s - arc.first_report_s) * 1000.0)});
        found = true;
      }
      break;
    }
    if (!found) ++out.missing;
  }
  return out;
}

int VirtualFleet::WatchArc(map::NodeIndex a, map::NodeIndex b) {
  absl::MutexLock lock(&faults_mu_);
  watched_arcs_.emplace_back(a, b);
  return static_cast<int>(watched_arcs_.size()) - 1;
}

std::optional<double> VirtualFleet::FirstBlockReport(const std::string& fault_id) const {
  absl::MutexLock lock(&faults_mu_);
  const auto it = first_block_report_.find(fault_id);
  if (it == first_block_report_.end()) return std::nullopt;
  return it->second;
}

std::vector<RouteArrival> VirtualFleet::Routes(const std::string& id) const {
  const auto it = by_id_.find(id);
  if (it == by_id_.end()) return {};
  absl::MutexLock lock(&it->second->mu);
  return it->second->routes;
}

std::vector<std::string> VirtualFleet::Killed() const {
  std::vector<std::string> out;
  for (const auto& f : forklifts_) {
    absl::MutexLock lock(&f->mu);
    if (f->death_reported) out.push_back(f->init.id);
  }
  return out;
}

void CutTrajectoryAt(fleet_v1::Trajectory& t, double end_s) {
  int keep = t.visits_size();
  while (keep > 0 && t.visits(keep - 1).arrive_s() > end_s) --keep;
  t.mutable_visits()->DeleteSubrange(keep, t.visits_size() - keep);
  if (keep > 0) {
    fleet_v1::Visit* last = t.mutable_visits(keep - 1);
    if (last->has_depart() && last->depart_s() > end_s) {
      last->set_has_depart(false);
      last->clear_depart_s();
    }
  }
}

fleet_v1::GetTrajectoriesResponse VirtualFleet::Trajectories() {
  fleet_v1::GetTrajectoriesResponse out;
  std::vector<Forklift*> sorted;
  for (const auto& f : forklifts_) sorted.push_back(f.get());
  std::sort(sorted.begin(), sorted.end(), [](const Forklift* a, const Forklift* b) { return a->init.id < b->init.id; });
  // Every trajectory up to one instant: each forklift's last report was made
  // at its own moment of the last period, and one that left a node after its
  // last report would seem to hold it still when another arrives there.
  const Ticks end = clock_.Now();
  for (Forklift* f : sorted) {
    absl::MutexLock lock(&f->mu);
    if (!f->death_reported) {
      f->body->Advance(end);
      for (const sim::NodeEvent& e : f->body->TakeEvents()) {
        Record(*f, e);
        f->unreported.push_back(e);  // its next report still carries them
      }
    }
    fleet_v1::Trajectory* t = out.add_trajectories();
    *t = f->trajectory;
    CutTrajectoryAt(*t, TicksToSeconds(end));
    if (f->death_reported) {
      t->set_out_of_service(true);
      if (t->visits_size() > 0 && !t->visits(t->visits_size() - 1).has_depart()) {
        fleet_v1::Visit* v = t->mutable_visits(t->visits_size() - 1);
        v->set_has_depart(true);
        v->set_depart_s(std::max(v->arrive_s(), TicksToSeconds(f->died_at)));
      }
    }
  }
  return out;
}

}  // namespace forklane::load
