// -----------------------------------------------------------------------------
// File: recent_max.h
// -----------------------------------------------------------------------------
//
// The largest of the last `window` values recorded: an estimate that covers
// the worst recent case, as a lead time must (how long planning and sending
// a route take under the load of now), and forgets a spike once `window`
// newer values came. Not thread-safe.
#ifndef FORKLANE_CORE_COMMON_RECENT_MAX_H_
#define FORKLANE_CORE_COMMON_RECENT_MAX_H_

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace forklane {

class RecentMax {
 public:
  // `window` >= 1 values are kept.
  explicit RecentMax(size_t window) : window_(std::max<size_t>(window, 1)) { values_.reserve(window_); }

  void Add(int64_t value) {
    if (values_.size() < window_) {
      values_.push_back(value);
    } else {
      values_[next_] = value;
    }
    next_ = (next_ + 1) % window_;
  }

  // The largest of the values kept; `none` while there are none.
  int64_t Max(int64_t none = 0) const {
    return values_.empty() ? none : *std::max_element(values_.begin(), values_.end());
  }

 private:
  size_t window_;
  std::vector<int64_t> values_;
  size_t next_ = 0;  // where the next value goes once the window is full
};

}  // namespace forklane

#endif  // FORKLANE_CORE_COMMON_RECENT_MAX_H_
