// -----------------------------------------------------------------------------
// File: strong_index.h
// -----------------------------------------------------------------------------
//
// Dense indices that know what they index (OR-tools' StrongIndex idea): a
// node index and an arc index are distinct types, so one cannot be passed,
// assigned or compared where the other is meant, and neither is made from a
// plain integer by accident.
//
//   struct NodeIndexTag {};
//   using NodeIndex = StrongIndex<NodeIndexTag>;
//
//   NodeIndex v(3);              // explicit construction only
//   v.value();                   // 3, the integer
//   v.index();                   // 3 as a size_t, for std::vector positions
//   for (NodeIndex u : IndexRange(NodeIndex(0), NodeIndex(n))) { ... }
//   StrongVector<NodeIndex, double> cost(n);  // cost[v], not cost[3]
//
// A StrongIndex has the size, layout and calling convention of its `Rep`
// (trivially copyable, passed in a register), and every operation is an
// inline one-liner on the integer: it costs nothing at run time. It hashes
// exactly like `Rep` (absl and std containers: same values, same code),
// compares like `Rep` (==, <, <=> against its own type only), and prints as
// the bare integer (operator<<, so gtest failure messages and streams read as
// before). It is a trivial type, initialized as an int is (see the default
// constructor). There is no arithmetic but ++ and --: an index that needs
// arithmetic is converted on purpose, with value().
#ifndef FORKLANE_CORE_COMMON_STRONG_INDEX_H_
#define FORKLANE_CORE_COMMON_STRONG_INDEX_H_

#include <compare>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <iterator>
#include <ostream>
#include <type_traits>
#include <utility>
#include <vector>

namespace forklane {

// An integer index of the kind named by `Tag` (an empty struct that only
// tells the types apart).
template <typename Tag, typename Rep = int32_t>
class StrongIndex {
  static_assert(std::is_integral_v<Rep> && !std::is_same_v<Rep, bool>);

 public:
  using ValueType = Rep;

  // Like an int: NodeIndex() and NodeIndex{} hold 0, a NodeIndex declared
  // without an initializer holds garbage. (No default member initializer:
  // that keeps the type trivial, so vectors of indices are filled and moved
  // with memset and memmove, exactly as vectors of ints are.)
  constexpr StrongIndex() = default;
  constexpr explicit StrongIndex(Rep value) : value_(value) {}

  constexpr Rep value() const { return value_; }
  // The index as a container position: static_cast<size_t>(value()). A
  // negative index (a "none" such as -1) becomes larger than any container,
  // so `i.index() < v.size()` is a whole bounds check.
  constexpr size_t index() const { return static_cast<size_t>(value_); }

  constexpr StrongIndex& operator++() {
    ++value_;
    return *this;
  }
  constexpr StrongIndex operator++(int) {
    StrongIndex old = *this;
    ++value_;
    return old;
  }
  constexpr StrongIndex& operator--() {
    --value_;
    return *this;
  }
  constexpr StrongIndex operator--(int) {
    StrongIndex old = *this;
    --value_;
    return old;
  }

  friend constexpr bool operator==(const StrongIndex&, const StrongIndex&) = default;
  friend constexpr std::strong_ordering operator<=>(const StrongIndex&, const StrongIndex&) = default;

  // Hashes to what absl::Hash<Rep> gives the integer: absl's fast path for
  // integers widens them to 64 bits first, so this widens the same way (sign-
  // or zero-extending as Rep does). Then a hash table of indices computes the
  // very same hash, with the very same instructions, as one of integers.
  template <typename H>
  friend H AbslHashValue(H h, StrongIndex i) {
    using Wide = std::conditional_t<std::is_signed_v<Rep>, int64_t, uint64_t>;
    return H::combine(std::move(h), static_cast<Wide>(i.value_));
  }
  friend std::ostream& operator<<(std::ostream& os, StrongIndex i) { return os << i.value_; }

 private:
  Rep value_;
};

// The half-open range [begin, end) of indices, for range-for loops:
// `for (NodeIndex v : map.node_indices())`.
template <typename Index>
class IndexRange {
 public:
  class iterator {
   public:
    using iterator_category = std::forward_iterator_tag;
    using value_type = Index;
    using difference_type = std::ptrdiff_t;
    using pointer = const Index*;
    using reference = Index;

    constexpr iterator() = default;
    constexpr explicit iterator(Index i) : i_(i) {}
    constexpr Index operator*() const { return i_; }
    constexpr iterator& operator++() {
      ++i_;
      return *this;
    }
    constexpr iterator operator++(int) {
      iterator old = *this;
      ++i_;
      return old;
    }
    friend constexpr bool operator==(const iterator&, const iterator&) = default;

   private:
    Index i_{};
  };

  constexpr IndexRange(Index begin, Index end) : begin_(begin), end_(end < begin ? begin : end) {}
  constexpr iterator begin() const { return iterator(begin_); }
  constexpr iterator end() const { return iterator(end_); }
  constexpr size_t size() const { return static_cast<size_t>(end_.value() - begin_.value()); }
  constexpr bool empty() const { return begin_ == end_; }

 private:
  Index begin_;
  Index end_;
};

// A std::vector whose positions are `Index`es: v[NodeIndex(3)] compiles,
// v[3] and v[ArcIndex(3)] do not. vector() gives the plain vector.
template <typename Index, typename T>
class StrongVector {
 public:
  using value_type = T;
  using reference = typename std::vector<T>::reference;
  using const_reference = typename std::vector<T>::const_reference;
  using iterator = typename std::vector<T>::iterator;
  using const_iterator = typename std::vector<T>::const_iterator;

  StrongVector() = default;
  explicit StrongVector(size_t n) : v_(n) {}
  StrongVector(size_t n, const T& value) : v_(n, value) {}
  StrongVector(std::initializer_list<T> init) : v_(init) {}
  explicit StrongVector(std::vector<T> v) : v_(std::move(v)) {}

  reference operator[](Index i) { return v_[i.index()]; }
  const_reference operator[](Index i) const { return v_[i.index()]; }

  size_t size() const { return v_.size(); }
  bool empty() const { return v_.empty(); }
  // The index one past the last element.
  Index end_index() const { return Index(static_cast<typename Index::ValueType>(v_.size())); }
  IndexRange<Index> indices() const { return {Index(0), end_index()}; }

  void reserve(size_t n) { v_.reserve(n); }
  void resize(size_t n) { v_.resize(n); }
  void resize(size_t n, const T& value) { v_.resize(n, value); }
  void assign(size_t n, const T& value) { v_.assign(n, value); }
  void clear() { v_.clear(); }
  void push_back(const T& value) { v_.push_back(value); }
  void push_back(T&& value) { v_.push_back(std::move(value)); }
  template <typename... Args>
  reference emplace_back(Args&&... args) {
    return v_.emplace_back(std::forward<Args>(args)...);
  }

  iterator begin() { return v_.begin(); }
  iterator end() { return v_.end(); }
  const_iterator begin() const { return v_.begin(); }
  const_iterator end() const { return v_.end(); }
  reference front() { return v_.front(); }
  const_reference front() const { return v_.front(); }
  reference back() { return v_.back(); }
  const_reference back() const { return v_.back(); }

  std::vector<T>& vector() { return v_; }
  const std::vector<T>& vector() const { return v_; }

  friend bool operator==(const StrongVector&, const StrongVector&) = default;

 private:
  std::vector<T> v_;
};

}  // namespace forklane

template <typename Tag, typename Rep>
struct std::hash<forklane::StrongIndex<Tag, Rep>> {
  size_t operator()(forklane::StrongIndex<Tag, Rep> i) const { return std::hash<Rep>{}(i.value()); }
};

#endif  // FORKLANE_CORE_COMMON_STRONG_INDEX_H_
