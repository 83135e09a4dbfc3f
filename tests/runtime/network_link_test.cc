// The ADMM iterates' wire format and the simulated network (firmware/plan/network_link.h):
// exact round trips, refusals of malformed, stale and duplicate messages, the faults drawn
// deterministically from the seed, the partition and the silence clock, no allocation.
#include "aclm/firmware/plan/network_link.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "aclm/testing/alloc_guard.h"

namespace aclm::firmware {
namespace {

using planning::IterateStamp;
using planning::LinkDirection;

constexpr int kN = 100;
constexpr int kDown = planning::kCouplingValues<kN>;
constexpr int kUp = planning::kIterateValues<kN>;

std::vector<double> Values(int count, double seed) {
  std::vector<double> v(static_cast<std::size_t>(count));
  for (int j = 0; j < count; ++j) v[static_cast<std::size_t>(j)] = std::sin(seed + 0.37 * j) * 1e3 / (1 + j % 7);
  v[static_cast<std::size_t>(count - 1)] = 1.0;  // a small integer: the coupling's window mode, the iterate's SQP status
  return v;
}

TEST(AdmmWire, BothMessagesRoundTripBitForBit) {
  AdmmWire wire;
  for (const auto& [d, count] : {std::pair{LinkDirection::kToRobot, kDown}, std::pair{LinkDirection::kToCoordinator, kUp}}) {
    std::vector<double> v = Values(count, 1.0);
    if (d == LinkDirection::kToCoordinator) v.back() = 2.0;  // the SQP status: a small integer
    AdmmWireHeader h;
    h.seq = 7;
    h.sender_ns = 1'234'567'000;
    h.stamp = IterateStamp{42, 1, 1};
    h.nodes = kN;
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(AdmmWire::EncodedBytes(d)));
    const int n = wire.Encode(d, h, v.data(), count, bytes.data(), static_cast<int>(bytes.size()));
    ASSERT_EQ(n, AdmmWire::EncodedBytes(d)) << ToString(d);
    std::vector<double> out(static_cast<std::size_t>(count), -1.0);
    AdmmWireHeader g;
    ASSERT_TRUE(wire.Decode(d, bytes.data(), n, &g, out.data(), count)) << ToString(d);
    EXPECT_EQ(out, v) << ToString(d);
    EXPECT_EQ(g.seq, 7);
    EXPECT_EQ(g.sender_ns, 1'234'567'000);
    EXPECT_EQ(g.stamp.solve, 42);
    EXPECT_EQ(g.stamp.iteration, 1);
    EXPECT_EQ(g.stamp.robot, 1);
    // Cut short, or read as the other direction's type: refused, the output untouched.
    std::vector<double> keep(static_cast<std::size_t>(count), 5.0);
    EXPECT_FALSE(wire.Decode(d, bytes.data(), n - 1, &g, keep.data(), count));
    const LinkDirection other = d == LinkDirection::kToRobot ? LinkDirection::kToCoordinator : LinkDirection::kToRobot;
    const int other_count = other == LinkDirection::kToRobot ? kDown : kUp;
    std::vector<double> other_out(static_cast<std::size_t>(other_count), 5.0);
    EXPECT_FALSE(wire.Decode(other, bytes.data(), n, &g, other_out.data(), other_count));
    EXPECT_EQ(keep, std::vector<double>(static_cast<std::size_t>(count), 5.0));
  }
  // A shorter horizon travels in the same fixed arrays and comes back exactly.
  constexpr int n50 = planning::kCouplingValues<50>;
  const std::vector<double> v = Values(n50, 2.0);
  AdmmWireHeader h;
  h.nodes = 50;
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(AdmmWire::EncodedBytes(LinkDirection::kToRobot)));
  const int n = wire.Encode(LinkDirection::kToRobot, h, v.data(), n50, bytes.data(), static_cast<int>(bytes.size()));
  std::vector<double> out(static_cast<std::size_t>(n50));
  AdmmWireHeader g;
  ASSERT_TRUE(wire.Decode(LinkDirection::kToRobot, bytes.data(), n, &g, out.data(), n50));
  EXPECT_EQ(out, v);
  // A receiver expecting N = 100 refuses it.
  std::vector<double> big(static_cast<std::size_t>(kDown));
  EXPECT_FALSE(wire.Decode(LinkDirection::kToRobot, bytes.data(), n, &g, big.data(), kDown));
}

TEST(AdmmWire, ANonFiniteValueIsRefusedOnArrival) {
  AdmmWire wire;
  std::vector<double> v = Values(kUp, 3.0);
  v[100] = std::numeric_limits<double>::quiet_NaN();
  AdmmWireHeader h;
  h.nodes = kN;
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(AdmmWire::EncodedBytes(LinkDirection::kToCoordinator)));
  const int n = wire.Encode(LinkDirection::kToCoordinator, h, v.data(), kUp, bytes.data(), static_cast<int>(bytes.size()));
  ASSERT_GT(n, 0);
  std::vector<double> out(static_cast<std::size_t>(kUp), 0.0);
  EXPECT_FALSE(wire.Decode(LinkDirection::kToCoordinator, bytes.data(), n, &h, out.data(), kUp));
  EXPECT_EQ(out[100], 0.0);
  // The coupling's window: a start that is not finite, or a mode no planner knows.
  std::vector<std::uint8_t> down(static_cast<std::size_t>(AdmmWire::EncodedBytes(LinkDirection::kToRobot)));
  std::vector<double> got(static_cast<std::size_t>(kDown), 0.0);
  for (const auto& [start, mode] : {std::pair{std::numeric_limits<double>::infinity(), 1.0}, std::pair{0.5, 3.0},
                                    std::pair{0.5, -1.0}}) {
    std::vector<double> c = Values(kDown, 3.5);
    c[static_cast<std::size_t>(kDown - 2)] = start;
    c[static_cast<std::size_t>(kDown - 1)] = mode;
    const int m = wire.Encode(LinkDirection::kToRobot, h, c.data(), kDown, down.data(), static_cast<int>(down.size()));
    ASSERT_GT(m, 0);
    EXPECT_FALSE(wire.Decode(LinkDirection::kToRobot, down.data(), m, &h, got.data(), kDown)) << start << " " << mode;
    EXPECT_EQ(got[0], 0.0);
  }
}

TEST(NetworkLink, LosslessDeliversEveryMessageExactlyWithoutAllocating) {
  LinkConfig c;
  c.lcm = true;
  NetworkLink link(c, 2, kN);
  link.SetNow(0);
  const std::vector<double> v = Values(kDown, 4.0);
  std::vector<double> out(static_cast<std::size_t>(kDown));
  link.Send(LinkDirection::kToRobot, {1, 0, 1}, v.data(), kDown);  // first touch outside the guard
  ASSERT_TRUE(link.Receive(LinkDirection::kToRobot, {1, 0, 1}, out.data(), kDown));
  {
    aclm::testing::AllocGuard guard;
    for (int m = 1; m < 20; ++m) {
      link.Send(LinkDirection::kToRobot, {1, m, 1}, v.data(), kDown);
      ASSERT_TRUE(link.Receive(LinkDirection::kToRobot, {1, m, 1}, out.data(), kDown));
    }
    EXPECT_EQ(guard.allocations(), 0);
  }
  EXPECT_EQ(out, v);
  const LinkCounts& k = link.counts(LinkDirection::kToRobot, 1);
  EXPECT_EQ(k.sent, 20);
  EXPECT_EQ(k.accepted, 20);
  EXPECT_EQ(k.bytes, 20 * AdmmWire::EncodedBytes(LinkDirection::kToRobot));
  EXPECT_EQ(link.Total().missed, 0);
  EXPECT_EQ(link.TakeSolveDelayNs(), 0);
}

// Sends `n` messages on one channel and returns which were received.
std::vector<bool> Fates(const LinkConfig& c, int n) {
  NetworkLink link(c, 1, kN);
  link.SetNow(0);
  const std::vector<double> v = Values(kUp, 5.0);
  std::vector<double> out(static_cast<std::size_t>(kUp));
  std::vector<bool> got;
  for (int m = 0; m < n; ++m) {
    link.Send(LinkDirection::kToCoordinator, {1, m, 0}, v.data(), kUp);
    got.push_back(link.Receive(LinkDirection::kToCoordinator, {1, m, 0}, out.data(), kUp));
  }
  return got;
}

TEST(NetworkLink, LossIsDrawnFromTheSeedAtItsRate) {
  LinkConfig c;
  c.lcm = true;
  c.loss = 0.2;
  c.seed = 11;
  const std::vector<bool> a = Fates(c, 2000), b = Fates(c, 2000);
  EXPECT_EQ(a, b);  // the same seed, the same fate for every message
  const double delivered = static_cast<double>(std::count(a.begin(), a.end(), true)) / 2000.0;
  EXPECT_NEAR(delivered, 0.8, 0.04);  // 0.2 loss: σ ≈ 0.009 over 2000
  c.seed = 12;
  EXPECT_NE(Fates(c, 2000), a);
}

TEST(NetworkLink, ALateMessageMissesItsIterationAndIsRefusedAsStaleLater) {
  LinkConfig c;
  c.lcm = true;
  c.delay_min = c.delay_max = 0.003;  // every message 3 ms late against a 2 ms deadline
  NetworkLink link(c, 1, kN);
  link.SetNow(0);
  const std::vector<double> a = Values(kUp, 6.0), b = Values(kUp, 7.0);
  std::vector<double> out(static_cast<std::size_t>(kUp), 0.0);
  link.Send(LinkDirection::kToCoordinator, {1, 0, 0}, a.data(), kUp);
  EXPECT_FALSE(link.Receive(LinkDirection::kToCoordinator, {1, 0, 0}, out.data(), kUp));
  link.Send(LinkDirection::kToCoordinator, {1, 1, 0}, b.data(), kUp);
  EXPECT_FALSE(link.Receive(LinkDirection::kToCoordinator, {1, 1, 0}, out.data(), kUp));  // iteration 0's lands now
  const LinkCounts& k = link.counts(LinkDirection::kToCoordinator, 0);
  EXPECT_EQ(k.late, 2);
  EXPECT_EQ(k.refused_stale, 1);
  EXPECT_EQ(k.missed, 2);
  EXPECT_EQ(out, std::vector<double>(static_cast<std::size_t>(kUp), 0.0));
  // Each exchange waited the whole deadline (the warm start has no coupling leg).
  EXPECT_EQ(link.TakeSolveDelayNs(), 2 * 2'000'000);
}

TEST(NetworkLink, ADuplicateIsAcceptedOnceAndItsCopyRefused) {
  LinkConfig c;
  c.lcm = true;
  c.duplicate = 1.0;
  NetworkLink link(c, 1, kN);
  link.SetNow(0);
  const std::vector<double> a = Values(kDown, 8.0), b = Values(kDown, 9.0);
  std::vector<double> out(static_cast<std::size_t>(kDown));
  link.Send(LinkDirection::kToRobot, {3, 0, 0}, a.data(), kDown);
  ASSERT_TRUE(link.Receive(LinkDirection::kToRobot, {3, 0, 0}, out.data(), kDown));
  link.Send(LinkDirection::kToRobot, {3, 1, 0}, b.data(), kDown);
  ASSERT_TRUE(link.Receive(LinkDirection::kToRobot, {3, 1, 0}, out.data(), kDown));
  EXPECT_EQ(out, b);  // not iteration 0's copy, which landed in the same receive
  const LinkCounts& k = link.counts(LinkDirection::kToRobot, 0);
  EXPECT_EQ(k.duplicated, 2);
  EXPECT_EQ(k.accepted, 2);
  EXPECT_EQ(k.refused_duplicate, 1);  // iteration 0's copy, landing with iteration 1's message
  EXPECT_EQ(k.refused_stale, 0);
}

TEST(NetworkLink, APartitionCutsOneRobotOffAndItsSilenceGrows) {
  LinkConfig c;
  c.lcm = true;
  c.partition_robot = 1;
  c.partition_from = 1.0;
  c.partition_to = 2.0;
  c.silence_after = 0.1;
  NetworkLink link(c, 2, kN);
  const std::vector<double> up = Values(kUp, 10.0), down = Values(kDown, 11.0);
  std::vector<double> out(static_cast<std::size_t>(kDown));
  double silent = -1.0;
  // One solve's warm-start exchange both ways; how many robots got through.
  auto solve = [&](std::int64_t t_ns, std::int64_t index) {
    link.SetNow(t_ns);
    int got = 0;
    for (int i = 0; i < 2; ++i) {
      link.Send(LinkDirection::kToRobot, {index, 0, i}, down.data(), kDown);
      const bool a = link.Receive(LinkDirection::kToRobot, {index, 0, i}, out.data(), kDown);
      link.Send(LinkDirection::kToCoordinator, {index, 0, i}, up.data(), kUp);
      const bool b = link.Receive(LinkDirection::kToCoordinator, {index, 0, i}, out.data(), kUp);
      got += a && b ? 1 : 0;
    }
    return got;
  };
  EXPECT_EQ(solve(950'000'000, 1), 2);
  EXPECT_EQ(link.SilentRobot(&silent), -1);
  EXPECT_EQ(solve(1'000'000'000, 2), 1);  // the window opens: robot 1 is cut off
  EXPECT_EQ(link.SilentRobot(&silent), -1);  // 0.05 s after its last message: within the limit
  EXPECT_EQ(solve(1'050'000'000, 3), 1);
  EXPECT_EQ(solve(1'200'000'000, 4), 1);
  EXPECT_EQ(link.SilentRobot(&silent), 1);
  EXPECT_NEAR(silent, 0.25, 1e-9);  // heard last at 0.95 s
  EXPECT_EQ(link.counts(LinkDirection::kToCoordinator, 1).partitioned, 3);
  EXPECT_EQ(link.counts(LinkDirection::kToRobot, 1).partitioned, 3);
  EXPECT_EQ(solve(2'000'000'000, 5), 2);  // the window closes
  EXPECT_EQ(link.SilentRobot(&silent), -1);
}

TEST(NetworkLink, ALinkThatMissesTooOftenIsDegradedUntilWellBelowTheLimit) {
  LinkConfig c;
  c.lcm = true;
  c.partition_robot = 0;  // every message missed in [1, 2) s
  c.partition_from = 1.0;
  c.partition_to = 2.0;
  c.miss_limit = 0.3;
  NetworkLink link(c, 1, kN);
  const std::vector<double> up = Values(kUp, 12.0);
  std::vector<double> out(static_cast<std::size_t>(kUp));
  double share = -1.0;
  std::int64_t index = 0;
  auto exchange = [&](std::int64_t t_ns) {
    link.SetNow(t_ns);
    ++index;
    link.Send(LinkDirection::kToCoordinator, {index, 0, 0}, up.data(), kUp);
    (void)link.Receive(LinkDirection::kToCoordinator, {index, 0, 0}, out.data(), kUp);
    return link.DegradedRobot(&share);
  };
  EXPECT_EQ(exchange(500'000'000), -1);
  EXPECT_EQ(share, 0.0);
  // Cut off: the share climbs by 1/32 of what is left per missed message; 12 misses pass 0.3.
  int first_degraded = -1;
  for (int m = 0; m < 40; ++m) {
    if (exchange(1'000'000'000 + m * 10'000'000) == 0 && first_degraded < 0) first_degraded = m;
  }
  EXPECT_EQ(first_degraded, 11);  // 1 − (31/32)^12 = 0.317
  EXPECT_GT(share, 0.3);
  // Back: degraded until the share falls below half the limit, not just below the limit.
  int below_limit = -1, recovered = -1;
  for (int m = 0; m < 200 && recovered < 0; ++m) {
    const int d = exchange(2'000'000'000 + m * 10'000'000);
    if (below_limit < 0 && share < 0.3) below_limit = m;
    if (d < 0) recovered = m;
  }
  ASSERT_GE(below_limit, 0);
  EXPECT_GT(recovered, below_limit + 10);
  EXPECT_LT(share, 0.15);
}

TEST(NetworkLink, RefusesHorizonsTheMessagesCannotHold) {
  LinkConfig c;
  EXPECT_THROW(NetworkLink(c, 2, 101), std::invalid_argument);
  EXPECT_THROW(NetworkLink(c, 0, 50), std::invalid_argument);
}

}  // namespace
}  // namespace aclm::firmware
