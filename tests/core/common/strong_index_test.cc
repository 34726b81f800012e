// Unit tests of StrongIndex, IndexRange and StrongVector: what does not
// compile (checked at compile time), and what the types do at run time.
#include "core/common/strong_index.h"

#include <climits>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <sstream>
#include <type_traits>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/container/flat_hash_set.h"
#include "absl/hash/hash.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace forklane {
namespace {

using ::testing::ElementsAre;
using ::testing::IsEmpty;

struct AppleTag {};
struct PearTag {};
using Apple = StrongIndex<AppleTag>;
using Pear = StrongIndex<PearTag>;
using Wide = StrongIndex<AppleTag, int64_t>;

// --- What does not compile. ---

// Whether `a + b`, `a - b`, `a += b`, `v[i]` compile (a requires-expression
// only answers "no" instead of failing inside a template).
template <typename A, typename B>
concept Addable = requires(A a, B b) { a + b; };
template <typename A, typename B>
concept Subtractable = requires(A a, B b) { a - b; };
template <typename A, typename B>
concept AddAssignable = requires(A a, B b) { a += b; };
template <typename V, typename I>
concept Subscriptable = requires(V v, I i) { v[i]; };
// (They can say yes.)
static_assert(Addable<int, int> && Subtractable<int, int> && AddAssignable<int&, int>);

// No implicit way in from an integer, out to one, or across kinds.
static_assert(!std::is_convertible_v<int, Apple>);
static_assert(!std::is_convertible_v<Apple, int>);
static_assert(!std::is_convertible_v<Apple, size_t>);
static_assert(!std::is_convertible_v<Apple, Pear>);
static_assert(!std::is_convertible_v<Pear, Apple>);
static_assert(!std::is_constructible_v<Pear, Apple>);
static_assert(!std::is_constructible_v<int, Apple>);
static_assert(!std::is_assignable_v<Apple&, int>);
static_assert(!std::is_assignable_v<Apple&, Pear>);
static_assert(!std::is_convertible_v<Apple, bool>);
// Comparisons only within one kind.
static_assert(std::totally_ordered<Apple>);
static_assert(!std::equality_comparable_with<Apple, int>);
static_assert(!std::equality_comparable_with<Apple, Pear>);
static_assert(!std::totally_ordered_with<Apple, int>);
// No arithmetic but ++ and --.
static_assert(!Addable<Apple, int>);
static_assert(!Addable<Apple, Apple>);
static_assert(!Subtractable<Apple, Apple>);
static_assert(!AddAssignable<Apple&, int>);
// A StrongVector is indexed by its own kind only.
static_assert(Subscriptable<StrongVector<Apple, double>, Apple>);
static_assert(!Subscriptable<StrongVector<Apple, double>, int>);
static_assert(!Subscriptable<StrongVector<Apple, double>, size_t>);
static_assert(!Subscriptable<StrongVector<Apple, double>, Pear>);
// Explicit construction is the way in.
static_assert(std::is_constructible_v<Apple, int>);
static_assert(Apple(7).value() == 7);

// Zero cost: the integer's size, layout and copy; usable in constant
// expressions.
static_assert(sizeof(Apple) == sizeof(int32_t));
static_assert(alignof(Apple) == alignof(int32_t));
static_assert(sizeof(Wide) == sizeof(int64_t));
static_assert(std::is_trivially_copyable_v<Apple>);
static_assert(std::is_trivial_v<Apple>);  // vectors of them use memset/memmove
static_assert(std::is_standard_layout_v<Apple>);
static_assert(std::is_trivially_destructible_v<Apple>);
static_assert(std::is_same_v<Apple::ValueType, int32_t>);
static_assert(std::is_same_v<Wide::ValueType, int64_t>);
constexpr Apple kSeven(7);
static_assert(kSeven == Apple(7) && kSeven < Apple(8) && kSeven.index() == 7u);

// --- At run time. ---

TEST(StrongIndexTest, ValueInitializedIsZeroLikeAnInt) {
  EXPECT_EQ(Apple().value(), 0);
  EXPECT_EQ(Apple{}.value(), 0);
  const std::vector<Apple> v(3);
  EXPECT_THAT(v, ElementsAre(Apple(0), Apple(0), Apple(0)));
}

TEST(StrongIndexTest, ValueAndIndex) {
  const Apple a(42);
  EXPECT_EQ(a.value(), 42);
  EXPECT_EQ(a.index(), size_t{42});
  EXPECT_EQ(Apple(-1).value(), -1);
}

TEST(StrongIndexTest, IncrementsAndDecrements) {
  Apple a(1);
  EXPECT_EQ(++a, Apple(2));
  EXPECT_EQ(a++, Apple(2));
  EXPECT_EQ(a, Apple(3));
  EXPECT_EQ(--a, Apple(2));
  EXPECT_EQ(a--, Apple(2));
  EXPECT_EQ(a, Apple(1));
}

TEST(StrongIndexTest, ComparesLikeItsValue) {
  EXPECT_TRUE(Apple(1) == Apple(1));
  EXPECT_TRUE(Apple(1) != Apple(2));
  EXPECT_TRUE(Apple(-1) < Apple(0));
  EXPECT_TRUE(Apple(2) >= Apple(2));
  EXPECT_TRUE(Apple(3) > Apple(2));
  EXPECT_TRUE(Apple(2) <= Apple(3));
  EXPECT_EQ(Apple(1) <=> Apple(2), std::strong_ordering::less);
}

TEST(StrongIndexTest, HashesLikeItsValue) {
  for (const int32_t v : {0, 1, 12345, -1, INT32_MIN, INT32_MAX}) {
    EXPECT_EQ(absl::Hash<Apple>()(Apple(v)), absl::Hash<int32_t>()(v)) << v;
    EXPECT_EQ(absl::Hash<Wide>()(Wide(v)), absl::Hash<int64_t>()(v)) << v;
  }
  using Unsigned = StrongIndex<AppleTag, uint32_t>;
  EXPECT_EQ(absl::Hash<Unsigned>()(Unsigned(4000000000u)), absl::Hash<uint32_t>()(4000000000u));
  EXPECT_EQ(std::hash<Apple>()(Apple(12345)), std::hash<int32_t>()(12345));
  absl::flat_hash_set<Apple> set = {Apple(1), Apple(2)};
  EXPECT_TRUE(set.contains(Apple(2)));
  EXPECT_FALSE(set.contains(Apple(3)));
  absl::flat_hash_map<std::pair<Apple, Pear>, int> pairs;
  pairs[{Apple(1), Pear(2)}] = 3;
  EXPECT_EQ(pairs.at({Apple(1), Pear(2)}), 3);
}

TEST(StrongIndexTest, PrintsAsTheBareValue) {
  std::ostringstream os;
  os << Apple(5) << " " << Pear(-1);
  EXPECT_EQ(os.str(), "5 -1");
  EXPECT_EQ(::testing::PrintToString(Apple(5)), "5");
}

TEST(IndexRangeTest, IteratesHalfOpenRange) {
  std::vector<Apple> seen;
  for (Apple a : IndexRange(Apple(2), Apple(5))) seen.push_back(a);
  EXPECT_THAT(seen, ElementsAre(Apple(2), Apple(3), Apple(4)));
  EXPECT_EQ(IndexRange(Apple(2), Apple(5)).size(), 3u);
}

TEST(IndexRangeTest, EmptyAndInvertedRangesHaveNothing) {
  EXPECT_TRUE(IndexRange(Apple(3), Apple(3)).empty());
  EXPECT_TRUE(IndexRange(Apple(3), Apple(1)).empty());
  EXPECT_EQ(IndexRange(Apple(3), Apple(1)).size(), 0u);
  std::vector<Apple> seen;
  for (Apple a : IndexRange(Apple(3), Apple(1))) seen.push_back(a);
  EXPECT_THAT(seen, IsEmpty());
}

TEST(StrongVectorTest, IndexedByItsKind) {
  StrongVector<Apple, double> v(3, 0.5);
  v[Apple(1)] = 2.0;
  v.push_back(4.0);
  EXPECT_EQ(v.size(), 4u);
  EXPECT_EQ(v[Apple(1)], 2.0);
  EXPECT_EQ(v[Apple(3)], 4.0);
  EXPECT_EQ(v.end_index(), Apple(4));
  EXPECT_THAT(v.vector(), ElementsAre(0.5, 2.0, 0.5, 4.0));
  std::vector<Apple> indices;
  for (Apple a : v.indices()) indices.push_back(a);
  EXPECT_THAT(indices, ElementsAre(Apple(0), Apple(1), Apple(2), Apple(3)));
}

TEST(StrongVectorTest, WrapsAPlainVector) {
  const StrongVector<Apple, int> v(std::vector<int>{7, 8});
  EXPECT_EQ(v[Apple(0)], 7);
  EXPECT_EQ(v.front(), 7);
  EXPECT_EQ(v.back(), 8);
  EXPECT_EQ(v, (StrongVector<Apple, int>{7, 8}));
  EXPECT_TRUE((StrongVector<Apple, int>().empty()));
}

}  // namespace
}  // namespace forklane
