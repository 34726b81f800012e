#include "core/routing/reservation_table.h"

#include <algorithm>
#include <limits>

#include "absl/strings/str_cat.h"

namespace forklane::routing {
namespace {

const std::vector<ResourceId> kNoResources;

bool Overlaps(const Hold& h, Ticks lo, Ticks hi) { return h.lo <= hi && lo <= h.hi; }

}  // namespace

ReservationTable::ReservationTable(int num_nodes, int num_arcs)
    : num_nodes_(num_nodes), holds_(static_cast<size_t>(num_nodes + num_arcs)) {}

size_t ReservationTable::FirstEndingAtOrAfter(ResourceId resource, Ticks t) const {
  const std::vector<Hold>& v = holds_[resource.index()];
  // Holds are disjoint and sorted by lo, so their hi are sorted too.
  return static_cast<size_t>(
      std::partition_point(v.begin(), v.end(), [t](const Hold& h) { return h.hi < t; }) -
      v.begin());
}

absl::Status ReservationTable::Reserve(ResourceId resource, Ticks lo, Ticks hi, OwnerId owner) {
  if (!Contains(resource)) {
    return absl::InvalidArgumentError(
        absl::StrCat("reservation table: unknown resource ", resource.value()));
  }
  if (owner.value() < 0) return absl::InvalidArgumentError("reservation table: negative owner");
  if (lo > hi) {
    return absl::InvalidArgumentError(
        absl::StrCat("reservation table: empty interval [", lo, ", ", hi, "]"));
  }
  std::vector<Hold>& v = holds_[resource.index()];
  size_t first = FirstEndingAtOrAfter(resource, lo);
  size_t last = first;  // one past the last overlapping hold
  while (last < v.size() && v[last].lo <= hi) {
    if (v[last].owner != owner) {
      return absl::AlreadyExistsError(absl::StrCat(
          "reservation table: resource ", resource.value(), " interval [", lo, ", ", hi,
          "] ms overlaps the hold [", v[last].lo, ", ", v[last].hi, "] of owner ",
          v[last].owner.value()));
    }
    ++last;
  }
  Hold merged{lo, hi, owner};
  if (first < last) {  // merge with the same owner's overlapping holds
    merged.lo = std::min(lo, v[first].lo);
    merged.hi = std::max(hi, v[last - 1].hi);
    total_holds_ -= last - first;
    v.erase(v.begin() + static_cast<std::ptrdiff_t>(first),
            v.begin() + static_cast<std::ptrdiff_t>(last));
  }
  v.insert(v.begin() + static_cast<std::ptrdiff_t>(first), merged);
  ++total_holds_;
  if (owner.index() >= by_owner_.size()) by_owner_.resize(owner.index() + 1);
  by_owner_[owner].push_back(resource);
  return absl::OkStatus();
}

void ReservationTable::ReleaseAll(OwnerId owner) {
  ReleaseAfter(owner, std::numeric_limits<Ticks>::min());
}

void ReservationTable::ReleaseAfter(OwnerId owner, Ticks t) {
  if (owner.value() < 0 || owner.index() >= by_owner_.size()) return;
  std::vector<ResourceId>& mine = by_owner_[owner];
  std::sort(mine.begin(), mine.end());
  mine.erase(std::unique(mine.begin(), mine.end()), mine.end());
  std::vector<ResourceId> kept;
  for (ResourceId r : mine) {
    std::vector<Hold>& v = holds_[r.index()];
    bool still_held = false;
    size_t out = 0;
    for (size_t i = 0; i < v.size(); ++i) {
      Hold h = v[i];
      if (h.owner == owner) {
        if (h.lo > t) continue;  // dropped
        h.hi = std::min(h.hi, t);
        still_held = true;
      }
      v[out++] = h;
    }
    total_holds_ -= v.size() - out;
    v.resize(out);
    if (still_held) kept.push_back(r);
  }
  mine = std::move(kept);
}

size_t ReservationTable::PruneBefore(Ticks t) {
  size_t pruned = 0;
  for (std::vector<Hold>& v : holds_) {
    const size_t n = static_cast<size_t>(
        std::partition_point(v.begin(), v.end(), [t](const Hold& h) { return h.hi < t; }) - v.begin());
    if (n == 0) continue;
    v.erase(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(n));
    pruned += n;
  }
  if (pruned == 0) return 0;
  total_holds_ -= pruned;
  // Each owner's resources again, from the holds that are left (the lists
  // also grow by one entry per Reserve: this keeps them bounded too).
  for (std::vector<ResourceId>& mine : by_owner_) mine.clear();
  for (ResourceId r : resources()) {
    for (const Hold& h : holds_[r.index()]) {
      std::vector<ResourceId>& mine = by_owner_[h.owner];
      if (mine.empty() || mine.back() != r) mine.push_back(r);
    }
  }
  return pruned;
}

std::vector<Interval> ReservationTable::FreeIntervals(ResourceId resource, Ticks from, Ticks to,
                                                      OwnerId ignore) const {
  std::vector<Interval> free;
  if (!Contains(resource) || from > to) return free;
  const std::vector<Hold>& v = holds_[resource.index()];
  Ticks cursor = from;
  for (size_t i = FirstEndingAtOrAfter(resource, from); i < v.size() && v[i].lo <= to; ++i) {
    if (v[i].owner == ignore) continue;
    if (v[i].lo > cursor) free.push_back({cursor, v[i].lo - 1});
    if (v[i].hi >= kForever) return free;  // held for good: nothing is free after it
    cursor = std::max(cursor, v[i].hi + 1);
    if (cursor > to) return free;
  }
  if (cursor <= to) free.push_back({cursor, to});
  return free;
}

std::vector<Hold> ReservationTable::Conflicts(ResourceId resource, Ticks lo, Ticks hi,
                                              OwnerId ignore) const {
  std::vector<Hold> found;
  if (!Contains(resource)) return found;
  const std::vector<Hold>& v = holds_[resource.index()];
  for (size_t i = FirstEndingAtOrAfter(resource, lo); i < v.size() && v[i].lo <= hi; ++i) {
    if (v[i].owner != ignore && Overlaps(v[i], lo, hi)) found.push_back(v[i]);
  }
  return found;
}

const std::vector<ResourceId>& ReservationTable::resources_of(OwnerId owner) const {
  if (owner.value() < 0 || owner.index() >= by_owner_.size()) return kNoResources;
  return by_owner_[owner];
}

}  // namespace forklane::routing
