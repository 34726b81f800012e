#include "tools/load/virtual_body.h"

#include <algorithm>
#include <cmath>

namespace forklane::load {

VirtualBody::VirtualBody(const map::WarehouseMap& map, map::NodeIndex start, double heading_deg, Ticks now)
    : map_(map), follower_(map, start, heading_deg), now_(now), tau_(now), last_node_(start) {}

void VirtualBody::SetRoute(routing::Route route, Ticks now) {
  if (dead_) return;
  Advance(now);
  // It stands where the route clock left it; the new route starts from now
  // (driven late when it came after its first departure).
  follower_.Delay(now_ - tau_);
  tau_ = now_;
  last_node_ = node();
  follower_.SetRoute(std::move(route), tau_);
  reported_block_step_ = -1;
  blocked_ahead_.reset();
}

void VirtualBody::Stop(Ticks now) { SetRoute(routing::Route{}, now); }

void VirtualBody::Stall(Ticks until, Ticks now) {
  Advance(now);
  stalled_until_ = until;
}

void VirtualBody::Slow(double factor, Ticks until, Ticks now) {
  Advance(now);
  slow_factor_ = std::clamp(factor, 0.01, 1.0);
  slow_until_ = until;
}

void VirtualBody::EndDelays(Ticks now) {
  Advance(now);
  stalled_until_ = 0;
  slow_until_ = 0;
}

void VirtualBody::Kill(Ticks now) {
  Advance(now);
  if (dead_) return;
  frozen_ = follower_.At(tau_).pose;
  dead_ = true;
}

void VirtualBody::BlockArc(const std::string& id, map::NodeIndex a, map::NodeIndex b) { blocks_[id] = {a, b}; }

void VirtualBody::ClearBlock(const std::string& id) { blocks_.erase(id); }

bool VirtualBody::Blocked(map::NodeIndex a, map::NodeIndex b, std::string* id) const {
  for (const auto& [fault, arc] : blocks_) {
    if ((arc.first == a && arc.second == b) || (arc.first == b && arc.second == a)) {
      *id = fault;
      return true;
    }
  }
  return false;
}

void VirtualBody::Advance(Ticks now) {
  while (now_ < now && !dead_) {
    Ticks end = now;
    double rate = 1.0;
    if (stalled_until_ > now_) {
      end = std::min(now, stalled_until_);
      rate = 0.0;
    } else if (slow_until_ > now_) {
      end = std::min(now, slow_until_);
      rate = slow_factor_;
    }
    Drive(end - now_, rate);
    now_ = end;
  }
  if (dead_) now_ = std::max(now_, now);
}

void VirtualBody::Drive(Ticks span, double rate) {
  if (span <= 0) return;
  if (rate <= 0.0) {  // standing still: what it had reached by now happened now
    for (sim::NodeEvent e : follower_.TakeEvents(tau_)) {
      e.time = now_;
      events_.push_back(e);
    }
    return;
  }
  Ticks target = tau_ + static_cast<Ticks>(std::llround(static_cast<double>(span) * rate));
  // Stop in front of a blocked arc: the route clock may not pass the
  // departure onto it.
  const std::vector<routing::RouteStep>& steps = follower_.route().steps;
  const Ticks lag = follower_.lag();  // a route that came late is driven late
  if (!blocks_.empty() && !steps.empty()) {
    const int from = std::max(0, follower_.At(tau_).reached_step);
    for (size_t k = static_cast<size_t>(from); k + 1 < steps.size() && steps[k].depart + lag <= target; ++k) {
      if (steps[k].node == steps[k + 1].node || steps[k].depart + lag < tau_) continue;
      std::string id;
      if (!Blocked(steps[k].node, steps[k + 1].node, &id)) continue;
      target = std::max(tau_, steps[k].depart + lag - 1);
      if (reported_block_step_ != static_cast<int>(k)) {
        reported_block_step_ = static_cast<int>(k);
        blocked_ahead_ = BlockedAhead{steps[k].node, steps[k + 1].node, id};
      }
      break;
    }
  }
  // The route clock runs at `rate` from tau_ (up to a blocked arc, then it
  // stands): an event at route time e happened (e - tau_) / rate after now_.
  const Ticks from_tau = tau_;
  for (const sim::NodeEvent& e : follower_.TakeEvents(target)) {
    sim::NodeEvent real = e;
    real.time = now_ + static_cast<Ticks>(std::llround(static_cast<double>(e.time - from_tau) / rate));
    real.time = std::clamp(real.time, now_, now_ + span);
    events_.push_back(real);
  }
  tau_ = target;
}

sim::Pose VirtualBody::pose() const { return frozen_ ? *frozen_ : follower_.At(tau_).pose; }

int VirtualBody::reached_step() const { return follower_.At(tau_).reached_step; }

map::NodeIndex VirtualBody::node() const {
  const int k = reached_step();
  return k >= 0 ? follower_.route().steps[static_cast<size_t>(k)].node : last_node_;
}

bool VirtualBody::route_done() const { return !dead_ && follower_.At(tau_).done; }

double VirtualBody::speed_factor() const {
  if (slow_until_ > now_) return slow_factor_;
  return 1.0;
}

std::vector<sim::NodeEvent> VirtualBody::TakeEvents() {
  std::vector<sim::NodeEvent> out;
  out.swap(events_);
  return out;
}

std::optional<BlockedAhead> VirtualBody::TakeBlockedAhead() {
  std::optional<BlockedAhead> out;
  out.swap(blocked_ahead_);
  return out;
}

bool VirtualBody::RouteAhead(map::NodeIndex a, map::NodeIndex b) const {
  const std::vector<routing::RouteStep>& steps = follower_.route().steps;
  if (dead_ || steps.empty()) return false;
  const int from = std::max(0, follower_.At(tau_).reached_step);
  for (size_t k = static_cast<size_t>(from); k + 1 < steps.size(); ++k) {
    const map::NodeIndex x = steps[k].node;
    const map::NodeIndex y = steps[k + 1].node;
    if ((x == a && y == b) || (x == b && y == a)) {
      if (steps[k].depart + follower_.lag() >= tau_) return true;
    }
  }
  return false;
}

}  // namespace forklane::load
