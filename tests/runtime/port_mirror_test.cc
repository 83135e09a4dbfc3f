// Port mirrors (firmware/runtime/port_mirror.h): two heap team buses in this process, the
// coordinator's and robot 1's, each with its mirror on loopback multicast (ttl 0, a group and
// port of the tests' own, channels named after the test's process). What one side writes
// appears on the other byte for byte; the wake events fire; lost, duplicated and reordered
// datagrams leave the latest value; foreign datagrams are refused and counted; the mode and
// the HAL-reset requests are repeated; the pumps allocate nothing.
//
// No timing is asserted: every wait has a deadline of seconds only so that a broken mirror
// fails instead of hanging. The pumps are called here directly (no threads) wherever the
// order of datagrams matters, with synthetic send times.
#include "aclm/firmware/runtime/port_mirror.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <aclmlcm/lcmt_port_value.hpp>
#include <algorithm>
#include <cstddef>
#include <cstring>
#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <string>
#include <vector>

#include "aclm/base/periodic_timer.h"
#include "aclm/firmware/runtime/team_bus.h"
#include "aclm/testing/alloc_guard.h"

namespace aclm::firmware {
namespace {

constexpr int kRobots = 2;
constexpr int kRobot = 1;  // the robot end under test (robot 0's channels must stay quiet)

PortMirrorConfig Config() {
  PortMirrorConfig c;
  c.net.group = "239.255.76.91";
  c.net.port = 8300 + static_cast<int>(::getpid() % 300);
  static int test = 0;
  c.channel_prefix = "ACLM_PM_" + std::to_string(::getpid()) + "_" + std::to_string(++test);
  c.robots = kRobots;
  return c;
}

// Raw bytes of a plain-data port value.
template <typename T>
const std::uint8_t* Bytes(const T& v) {
  return reinterpret_cast<const std::uint8_t*>(static_cast<const void*>(&v));
}
template <typename T>
std::uint8_t* Bytes(T* v) {
  return reinterpret_cast<std::uint8_t*>(static_cast<void*>(v));
}
// Fills every byte (padding included) with a pattern of its own, so that byte equality on the
// other side means the whole value crossed.
template <typename T>
void Pattern(T* v, int seed) {
  std::uint8_t* b = Bytes(v);
  for (std::size_t k = 0; k < sizeof(T); ++k) b[k] = static_cast<std::uint8_t>(k * 131u + static_cast<unsigned>(seed) * 7u + 1u);
}
// Patterns the writer's slot in place (an assignment would copy members, not padding) and
// publishes it: the bytes the writer's side holds.
template <typename T>
std::vector<std::uint8_t> PublishPattern(base::TripleBuffer<T>* port, int seed) {
  T& slot = port->WriteSlot();
  Pattern(&slot, seed);
  std::vector<std::uint8_t> bytes(Bytes(slot), Bytes(slot) + sizeof(T));
  port->Publish();
  return bytes;
}
// What the reader holds before anything arrived: all ones (NaN in every double).
template <typename T>
void Poison(T* v) {
  std::memset(static_cast<void*>(v), 0xff, sizeof(T));
}

struct Ends {
  std::unique_ptr<TeamBus> coordinator_bus = std::make_unique<TeamBus>();
  std::unique_ptr<TeamBus> robot_bus = std::make_unique<TeamBus>();
  std::unique_ptr<PortMirror> coordinator, robot;
  PortMirrorConfig config = Config();

  explicit Ends(const PortMirrorConfig* base = nullptr) {
    if (base != nullptr) config = *base;
    std::string error;
    coordinator = PortMirror::Open(config, coordinator_bus.get(), MirrorEnd::kCoordinator, 0, &error);
    EXPECT_TRUE(coordinator) << error;
    robot = PortMirror::Open(config, robot_bus.get(), MirrorEnd::kRobot, kRobot, &error);
    EXPECT_TRUE(robot) << error;
  }
};

// Pumps `m`'s receiving side until done() holds or 5 s have passed (a broken mirror fails).
template <typename F>
bool ReceiveUntil(PortMirror* m, F done) {
  const std::int64_t until = base::MonotonicNowNs() + 5'000'000'000;
  while (!done()) {
    const std::int64_t now = base::MonotonicNowNs();
    if (now >= until) return false;
    (void)m->PumpReceive(std::min(until, now + 20'000'000), 1);
  }
  return true;
}

// Everything robot i's end has done with a channel's datagrams.
std::int64_t Handled(const MirrorChannelCounts& c) {
  return c.accepted + c.repeats + c.duplicates + c.stale + c.wrong_size + c.other_sender;
}

TEST(PortMirror, ValuesWrittenOnOneSideAppearOnTheOtherByteForByte) {
  Ends e;
  ASSERT_TRUE(e.coordinator && e.robot);
  TeamBus& cb = *e.coordinator_bus;
  TeamBus& rb = *e.robot_bus;
  // The reader's copies start poisoned.
  for (TeamBus* b : {&cb, &rb}) {
    for (int s = 0; s < 3; ++s) {
      Poison(&b->subproblem[kRobot].window.WriteSlot());
      b->subproblem[kRobot].window.Publish();
    }
    (void)b->subproblem[kRobot].window.Update();
  }
  // Coordinator → robot 1: the window, the plan's header, the mode, a HAL reset, a trigger.
  const std::vector<std::uint8_t> window = PublishPattern(&cb.subproblem[kRobot].window, 1);
  RobotPlanMsg& plan = cb.robot[kRobot].plan_in.WriteSlot();
  Pattern(&plan, 2);
  plan.own_slice = true;
  std::vector<std::uint8_t> plan_sent(Bytes(plan), Bytes(plan) + sizeof(RobotPlanMsg));
  cb.robot[kRobot].plan_in.Publish();
  cb.robot[kRobot].mode.store(static_cast<std::uint8_t>(Mode::kCarry));
  cb.robot[kRobot].hal_reset.store(true);
  const std::vector<std::uint8_t> trigger = PublishPattern(&cb.black_box[kRobot], 3);
  // Robot 1 → coordinator: the receipt, the observation, the safety inputs, the progress.
  const std::vector<std::uint8_t> receipt = PublishPattern(&rb.subproblem[kRobot].receipt, 4);
  const std::vector<std::uint8_t> observed = PublishPattern(&rb.robot[kRobot].observed_out, 5);
  const std::vector<std::uint8_t> safety = PublishPattern(&rb.robot[kRobot].safety_out, 6);
  rb.robot[kRobot].progress_x.store(1.25);
  rb.robot[kRobot].progress_z.store(-0.5);
  // The run's state (the coordinator's, the same for every robot) and robot 1's start.
  cb.stop_at_ns.store(7'000'000'123);
  cb.stop_requested.store(true);
  cb.coordinator_done.store(true);
  rb.run_origin_ns.store(987'654'321);
  // --hal can: robot 1's first reading (the coordinator counts it on its `started`).
  Pattern(&rb.can.start[kRobot], 7);
  const std::vector<std::uint8_t> initial(Bytes(rb.can.start[kRobot]), Bytes(rb.can.start[kRobot]) + sizeof(hal::RobotState));
  rb.can.start_ready[kRobot].store(true);
  cb.can.Reset(2);

  const std::uint32_t window_gen = rb.subproblem[kRobot].window_event.generation();
  const std::uint32_t receipt_gen = cb.subproblem[kRobot].receipt_event.generation();
  const std::int64_t now = base::MonotonicNowNs();
  // Robot 1's six and robot 0's mode and run state (state is sent whether or not anyone listens).
  EXPECT_EQ(e.coordinator->PumpSend(now), 8);
  EXPECT_EQ(e.robot->PumpSend(now), 6);
  ASSERT_TRUE(ReceiveUntil(e.robot.get(), [&] { return e.robot->total().accepted == 6; }));
  ASSERT_TRUE(ReceiveUntil(e.coordinator.get(), [&] { return e.coordinator->total().accepted == 6; }));
  EXPECT_EQ(std::memcmp(Bytes(cb.can.start[kRobot]), initial.data(), sizeof(hal::RobotState)), 0);
  EXPECT_TRUE(cb.can.start_ready[kRobot].load());
  EXPECT_FALSE(cb.can.start_ready[0].load());
  EXPECT_EQ(cb.can.started.remaining(), 1u);  // robot 1 arrived, robot 0 not
  EXPECT_EQ(rb.stop_at_ns.load(), 7'000'000'123);
  EXPECT_TRUE(rb.stop_requested.load());
  EXPECT_TRUE(rb.coordinator_done.load());
  EXPECT_EQ(cb.robot_origin_ns[kRobot].load(), 987'654'321);
  EXPECT_EQ(cb.robot_origin_ns[0].load(), 0);
  EXPECT_GE(e.coordinator->last_heard_ns(kRobot), now);
  EXPECT_EQ(e.coordinator->last_heard_ns(0), 0);

  ASSERT_TRUE(rb.subproblem[kRobot].window.Update());
  EXPECT_EQ(std::memcmp(Bytes(rb.subproblem[kRobot].window.Read()), window.data(), sizeof(RobotWindow)), 0);
  EXPECT_NE(rb.subproblem[kRobot].window_event.generation(), window_gen);
  ASSERT_TRUE(rb.robot[kRobot].plan_in.Update());
  const RobotPlanMsg& got_plan = rb.robot[kRobot].plan_in.Read();
  const std::size_t head = offsetof(RobotPlanMsg, robot);
  EXPECT_EQ(std::memcmp(Bytes(got_plan), plan_sent.data(), head), 0);
  EXPECT_EQ(std::memcmp(&got_plan.payload_share, plan_sent.data() + offsetof(RobotPlanMsg, payload_share), 8), 0);
  EXPECT_TRUE(got_plan.own_slice);
  EXPECT_EQ(rb.robot[kRobot].mode.load(), static_cast<std::uint8_t>(Mode::kCarry));
  EXPECT_TRUE(rb.robot[kRobot].hal_reset.load());
  ASSERT_TRUE(rb.black_box[kRobot].Update());
  EXPECT_EQ(std::memcmp(Bytes(rb.black_box[kRobot].Read()), trigger.data(), sizeof(BlackBoxTrigger)), 0);

  ASSERT_TRUE(cb.subproblem[kRobot].receipt.Update());
  EXPECT_EQ(std::memcmp(Bytes(cb.subproblem[kRobot].receipt.Read()), receipt.data(), sizeof(RobotSliceReceipt)), 0);
  EXPECT_NE(cb.subproblem[kRobot].receipt_event.generation(), receipt_gen);
  ASSERT_TRUE(cb.robot[kRobot].observed_out.Update());
  EXPECT_EQ(std::memcmp(Bytes(cb.robot[kRobot].observed_out.Read()), observed.data(), sizeof(ObservedRobot)), 0);
  ASSERT_TRUE(cb.robot[kRobot].safety_out.Update());
  EXPECT_EQ(std::memcmp(Bytes(cb.robot[kRobot].safety_out.Read()), safety.data(), sizeof(RobotSafetyInputs)), 0);
  EXPECT_EQ(cb.robot[kRobot].progress_x.load(), 1.25);
  EXPECT_EQ(cb.robot[kRobot].progress_z.load(), -0.5);
  // Nothing of robot 0's crossed to robot 1's end, and neither end took anything of its own.
  EXPECT_FALSE(cb.robot[0].observed_out.Update());
  EXPECT_EQ(e.robot->counts(MirrorPort::kMode, 0).accepted, 0);
  EXPECT_EQ(e.robot->refusals().malformed + e.robot->refusals().other_layout + e.robot->refusals().unknown_port, 0);

  // A plan that carries its slice (the reference planner, one process) crosses whole.
  RobotPlanMsg& full = cb.robot[kRobot].plan_in.WriteSlot();
  Pattern(&full, 9);
  full.own_slice = false;
  std::vector<std::uint8_t> full_sent(Bytes(full), Bytes(full) + sizeof(RobotPlanMsg));
  cb.robot[kRobot].plan_in.Publish();
  EXPECT_EQ(e.coordinator->PumpSend(now + 1000), 1);
  ASSERT_TRUE(ReceiveUntil(e.robot.get(), [&] { return e.robot->counts(MirrorPort::kPlan, kRobot).accepted == 2; }));
  ASSERT_TRUE(rb.robot[kRobot].plan_in.Update());
  EXPECT_EQ(std::memcmp(Bytes(rb.robot[kRobot].plan_in.Read()), full_sent.data(), sizeof(RobotPlanMsg)), 0);
  EXPECT_EQ(e.coordinator->counts(MirrorPort::kPlan, kRobot).bytes_sent,
            2 * (8 + static_cast<std::int64_t>(e.coordinator->Channel(MirrorPort::kPlan, kRobot).size()) + 1 +
                 kPortHeaderBytes) +
                PortMirror::PlanHeaderBytes() + static_cast<std::int64_t>(sizeof(RobotPlanMsg)));
}

TEST(PortMirror, TheWakeEventsFireWhenTheMirrorThreadsRun) {
  Ends e;
  ASSERT_TRUE(e.coordinator && e.robot);
  std::string error;
  ASSERT_TRUE(e.coordinator->Start(&error)) << error;
  ASSERT_TRUE(e.robot->Start(&error)) << error;
  SubproblemPorts& robot_side = e.robot_bus->subproblem[kRobot];
  SubproblemPorts& coordinator_side = e.coordinator_bus->subproblem[kRobot];
  for (std::int64_t solve = 1; solve <= 3; ++solve) {
    // The coordinator opens a window; robot 1's subproblem thread (this one) waits on its event.
    const std::uint32_t seen = robot_side.window_event.generation();
    RobotWindow& w = coordinator_side.window.WriteSlot();
    w.solve = solve;
    w.t = 0.01 * static_cast<double>(solve);
    coordinator_side.window.Publish();
    e.coordinator->Notify();
    const timespec until = base::FromNanos(base::MonotonicNowNs() + 5'000'000'000);
    ASSERT_EQ(robot_side.window_event.WaitForChange(seen, &until), base::RtStatus::kOk);
    ASSERT_TRUE(robot_side.window.Update());
    EXPECT_EQ(robot_side.window.Read().solve, solve);
    EXPECT_EQ(robot_side.window.Read().t, 0.01 * static_cast<double>(solve));
    // Robot 1 answers with its receipt; the coordinator waits on its event.
    const std::uint32_t seen_receipt = coordinator_side.receipt_event.generation();
    robot_side.receipt.Write(RobotSliceReceipt{solve, 0, true, 0.5});
    e.robot->Notify();
    const timespec until2 = base::FromNanos(base::MonotonicNowNs() + 5'000'000'000);
    ASSERT_EQ(coordinator_side.receipt_event.WaitForChange(seen_receipt, &until2), base::RtStatus::kOk);
    ASSERT_TRUE(coordinator_side.receipt.Update());
    EXPECT_EQ(coordinator_side.receipt.Read().solve, solve);
    EXPECT_TRUE(coordinator_side.receipt.Read().finite);
  }
  e.coordinator->Stop();
  e.robot->Stop();
  EXPECT_EQ(e.robot->counts(MirrorPort::kWindow, kRobot).accepted, 3);
  EXPECT_EQ(e.coordinator->counts(MirrorPort::kReceipt, kRobot).accepted, 3);
}

// Writes window `solve` on the coordinator's bus and sends it; if it went out (not dropped),
// waits until robot 1's end has handled it. True if it went out.
bool SendWindow(Ends* e, std::int64_t solve, std::int64_t now) {
  SubproblemPorts& out = e->coordinator_bus->subproblem[kRobot];
  RobotWindow& w = out.window.WriteSlot();
  w.solve = solve;
  w.stamp_ns = 1000 * solve;
  out.window.Publish();
  const MirrorChannelCounts before = e->coordinator->counts(MirrorPort::kWindow, kRobot);
  (void)e->coordinator->PumpSend(now);
  const MirrorChannelCounts after = e->coordinator->counts(MirrorPort::kWindow, kRobot);
  const std::int64_t sent = after.sent - before.sent;
  if (sent == 0) return false;
  const std::int64_t want = Handled(e->robot->counts(MirrorPort::kWindow, kRobot)) + sent;
  EXPECT_TRUE(ReceiveUntil(e->robot.get(), [&] { return Handled(e->robot->counts(MirrorPort::kWindow, kRobot)) >= want; }));
  return true;
}

std::int64_t RobotWindowSolve(Ends* e) {
  SubproblemPorts& in = e->robot_bus->subproblem[kRobot];
  (void)in.window.Update();
  return in.window.Read().solve;
}

TEST(PortMirror, LostDatagramsLeaveTheLatestValueOnceTheNextOneArrives) {
  for (int variant = 0; variant < 2; ++variant) {
    SCOPED_TRACE(variant == 0 ? "every 3rd dropped" : "30 % dropped at random");
    Ends e;
    ASSERT_TRUE(e.coordinator && e.robot);
    std::int64_t now = 1'000'000'000;
    (void)e.coordinator->PumpSend(now);  // the modes' first send, before the faults
    MirrorFaults f;
    if (variant == 0) f.drop_every = 3;
    else f.drop_share = 0.3, f.seed = 7;
    e.coordinator->set_faults(f);
    std::int64_t held = 0;  // what robot 1 holds
    int lost = 0;
    for (std::int64_t solve = 1; solve <= 60; ++solve) {
      now += 1'000'000;  // 1 ms: no re-send of the modes (20 ms) in between
      if (SendWindow(&e, solve, now)) {
        held = solve;
      } else {
        ++lost;
      }
      // Whatever was lost, robot 1 holds the newest window that arrived: never an older one.
      EXPECT_EQ(RobotWindowSolve(&e), held) << "solve " << solve;
    }
    // The next value that gets through replaces every lost one.
    std::int64_t solve = 61;
    while (!SendWindow(&e, solve, now += 1'000'000)) ++solve;
    EXPECT_EQ(RobotWindowSolve(&e), solve);
    const MirrorChannelCounts sent = e.coordinator->counts(MirrorPort::kWindow, kRobot);
    const MirrorChannelCounts got = e.robot->counts(MirrorPort::kWindow, kRobot);
    EXPECT_GT(lost, 10);
    EXPECT_EQ(sent.dropped, lost + (solve - 61));
    EXPECT_EQ(got.accepted, sent.sent);
    EXPECT_EQ(got.stale + got.duplicates, 0);  // a gap in the sequence is no fault
  }
}

TEST(PortMirror, CopiesOfAWindowArriveOnceAndMakeUpForLostOnes) {
  PortMirrorConfig c = Config();
  c.copies = 2;
  Ends e(&c);
  ASSERT_TRUE(e.coordinator && e.robot);
  std::int64_t now = 1'000'000'000;
  (void)e.coordinator->PumpSend(now);  // the modes' first send, before the faults
  MirrorFaults f;
  f.drop_share = 0.3;
  f.seed = 7;
  e.coordinator->set_faults(f);
  std::int64_t held = 0, arrived = 0, gone = 0;
  for (std::int64_t solve = 1; solve <= 60; ++solve) {
    now += 1'000'000;
    if (SendWindow(&e, solve, now)) {  // at least one of its two copies went out
      held = solve;
      ++arrived;
    } else {
      ++gone;
    }
    EXPECT_EQ(RobotWindowSolve(&e), held) << "solve " << solve;
  }
  const MirrorChannelCounts sent = e.coordinator->counts(MirrorPort::kWindow, kRobot);
  const MirrorChannelCounts got = e.robot->counts(MirrorPort::kWindow, kRobot);
  EXPECT_EQ(sent.sent + sent.dropped, 2 * 60);  // two copies of each
  EXPECT_EQ(got.accepted, arrived);             // each window that got through applied once
  EXPECT_EQ(got.repeats, sent.sent - arrived);  // its other copy, a repeat
  EXPECT_GT(sent.dropped, 20);
  EXPECT_LT(gone, 15);  // both copies lost: about 0.3² of 60
}

TEST(PortMirror, DuplicatesAndReorderedDatagramsAreDroppedBySequence) {
  Ends e;
  ASSERT_TRUE(e.coordinator && e.robot);
  TeamBus& rb = *e.robot_bus;
  TeamBus& cb = *e.coordinator_bus;
  std::int64_t now = 1'000'000'000;
  (void)e.robot->PumpSend(now);  // the progress's first send, before the faults
  MirrorFaults f;
  f.duplicate_every = 3;
  f.reorder_every = 5;
  e.robot->set_faults(f);
  std::int64_t newest = -1;
  for (std::int64_t k = 1; k <= 50; ++k) {
    now += 1'000'000;
    ObservedRobot& o = rb.robot[kRobot].observed_out.WriteSlot();
    o.stamp_ns = k;
    rb.robot[kRobot].observed_out.Publish();
    (void)e.robot->PumpSend(now);
    const std::int64_t want = e.robot->counts(MirrorPort::kObserved, kRobot).sent;
    ASSERT_TRUE(ReceiveUntil(e.coordinator.get(),
                             [&] { return Handled(e.coordinator->counts(MirrorPort::kObserved, kRobot)) >= want; }));
    if (cb.robot[kRobot].observed_out.Update()) {
      const std::int64_t got = cb.robot[kRobot].observed_out.Read().stamp_ns;
      EXPECT_GT(got, newest) << "an older observation replaced a newer one at k = " << k;
      newest = got;
    }
  }
  // Without faults, the next one is the value the coordinator holds.
  e.robot->set_faults(MirrorFaults{});
  ObservedRobot& o = rb.robot[kRobot].observed_out.WriteSlot();
  o.stamp_ns = 51;
  rb.robot[kRobot].observed_out.Publish();
  (void)e.robot->PumpSend(now + 1'000'000);
  const std::int64_t want = e.robot->counts(MirrorPort::kObserved, kRobot).sent;
  ASSERT_TRUE(ReceiveUntil(e.coordinator.get(),
                           [&] { return Handled(e.coordinator->counts(MirrorPort::kObserved, kRobot)) >= want; }));
  ASSERT_TRUE(cb.robot[kRobot].observed_out.Update());
  EXPECT_EQ(cb.robot[kRobot].observed_out.Read().stamp_ns, 51);
  const MirrorChannelCounts got = e.coordinator->counts(MirrorPort::kObserved, kRobot);
  EXPECT_GE(got.duplicates, 10);  // every 3rd of ~50 datagrams sent twice
  EXPECT_GE(got.stale, 5);        // every 5th held back and overtaken by the next
  EXPECT_EQ(got.accepted + got.duplicates + got.stale, e.robot->counts(MirrorPort::kObserved, kRobot).sent);
}

// A forged datagram on robot 1's group and channel `channel` (LC02 framing, its own socket).
struct Forger {
  std::unique_ptr<LcmUdpSocket> socket;
  explicit Forger(const PortMirrorConfig& c) {
    std::string error;
    socket = LcmUdpSocket::Open(c.net, 65000, &error, 0);
    EXPECT_TRUE(socket) << error;
  }
  void Send(const std::string& channel, const PortDatagramHeader& h, const void* value) {
    const int n = EncodePortDatagram(h, value, socket->payload(), 65000);
    ASSERT_GT(n, 0);
    ASSERT_TRUE(socket->Send(channel.c_str(), n, 1 + kRobot));
  }
  void SendRaw(const std::string& channel, const void* bytes, int n) {
    std::memcpy(socket->payload(), bytes, static_cast<std::size_t>(n));
    ASSERT_TRUE(socket->Send(channel.c_str(), n, 1 + kRobot));
  }
};

TEST(PortMirror, ForeignDatagramsAreRefusedAndCountedAndNeverApplied) {
  Ends e;
  ASSERT_TRUE(e.coordinator && e.robot);
  Forger forge(e.config);
  // The real coordinator sends window 5 first: the channel's writer is known from then on.
  const std::int64_t now = base::MonotonicNowNs();
  ASSERT_TRUE(SendWindow(&e, 5, now));
  ASSERT_EQ(RobotWindowSolve(&e), 5);
  const std::string window = e.coordinator->Channel(MirrorPort::kWindow, kRobot);
  RobotWindow w;
  w.solve = 99;
  PortDatagramHeader good;
  good.layout_hash = PortMirror::LayoutHash();
  good.sender = e.coordinator->sender_id();
  good.sequence = 1000;
  good.generation = 1000;
  good.port = static_cast<int>(MirrorPort::kWindow);
  good.robot = kRobot;
  good.bytes = static_cast<int>(sizeof(RobotWindow));

  const char garbage[] = "not a port value at all, but long enough to have a header's length";
  forge.SendRaw(window, garbage, sizeof(garbage));  // 1 malformed
  PortDatagramHeader h = good;
  h.layout_hash ^= 1;
  forge.Send(window, h, &w);  // 2 another build
  h = good;
  h.port = 42;
  forge.Send(window, h, &w);  // 3 unknown port
  h = good;
  h.robot = 7;
  forge.Send(window, h, &w);  // 4 a robot the team lacks
  h = good;
  forge.Send(e.coordinator->Channel(MirrorPort::kPlan, kRobot), h, &w);  // 5 a window on the plan's channel
  h = good;
  h.bytes = 100;
  forge.Send(window, h, &w);  // 6 the wrong size
  h = good;
  h.sender ^= 0x5555;
  forge.Send(window, h, &w);  // 7 a second writer
  RobotPlanMsg plan;  // 8 a plan's header without own_slice: its slice would be stale
  plan.own_slice = false;
  h = good;
  h.port = static_cast<int>(MirrorPort::kPlan);
  h.bytes = PortMirror::PlanHeaderBytes();
  forge.Send(e.coordinator->Channel(MirrorPort::kPlan, kRobot), h, Bytes(plan));
  forge.SendRaw("SOMEONE_ELSES_CHANNEL", garbage, sizeof(garbage));  // 9 not this team's: ignored

  ASSERT_TRUE(ReceiveUntil(e.robot.get(), [&] {
    const MirrorRefusals r = e.robot->refusals();
    const MirrorChannelCounts wc = e.robot->counts(MirrorPort::kWindow, kRobot);
    const MirrorChannelCounts pc = e.robot->counts(MirrorPort::kPlan, kRobot);
    return r.malformed + r.other_layout + r.unknown_port + wc.wrong_size + wc.other_sender + pc.wrong_size >= 8 &&
           r.ignored >= 1;
  }));
  const MirrorRefusals r = e.robot->refusals();
  EXPECT_EQ(r.malformed, 1);
  EXPECT_EQ(r.other_layout, 1);
  EXPECT_EQ(r.unknown_port, 3);
  EXPECT_EQ(e.robot->counts(MirrorPort::kWindow, kRobot).wrong_size, 1);
  EXPECT_EQ(e.robot->counts(MirrorPort::kWindow, kRobot).other_sender, 1);
  EXPECT_EQ(e.robot->counts(MirrorPort::kPlan, kRobot).wrong_size, 1);
  EXPECT_GE(r.ignored, 1);
  EXPECT_NE(std::string(r.last.data()), "");
  // None of them was applied: robot 1 still holds window 5 and no plan.
  EXPECT_EQ(RobotWindowSolve(&e), 5);
  EXPECT_FALSE(e.robot_bus->robot[kRobot].plan_in.Update());
  EXPECT_EQ(e.robot->counts(MirrorPort::kWindow, kRobot).accepted, 1);
  // And the real writer's next window still arrives.
  ASSERT_TRUE(SendWindow(&e, 6, now + 1000));
  EXPECT_EQ(RobotWindowSolve(&e), 6);
}

TEST(PortMirror, TheModeAndTheHalResetAreRepeatedSoALostChangeArrives) {
  Ends e;
  ASSERT_TRUE(e.coordinator && e.robot);
  RobotPorts& out = e.coordinator_bus->robot[kRobot];
  RobotPorts& in = e.robot_bus->robot[kRobot];
  const std::int64_t period = 20'000'000;  // the config's resend_period
  std::int64_t now = 1'000'000'000;
  const auto mode_accepted = [&] { return e.robot->counts(MirrorPort::kMode, kRobot).accepted; };
  const auto mode_handled = [&] { return Handled(e.robot->counts(MirrorPort::kMode, kRobot)); };
  (void)e.coordinator->PumpSend(now);  // boot
  ASSERT_TRUE(ReceiveUntil(e.robot.get(), [&] { return mode_accepted() == 1; }));
  EXPECT_EQ(in.mode.load(), static_cast<std::uint8_t>(Mode::kBoot));

  // The change to carry is lost.
  out.mode.store(static_cast<std::uint8_t>(Mode::kCarry));
  MirrorFaults all;
  all.drop_every = 1;
  e.coordinator->set_faults(all);
  now += 1'000'000;
  EXPECT_EQ(e.coordinator->PumpSend(now), 1);
  EXPECT_EQ(e.coordinator->counts(MirrorPort::kMode, kRobot).dropped, 1);
  e.coordinator->set_faults(MirrorFaults{});
  EXPECT_EQ(e.coordinator->PumpSend(now + period / 2), 0);  // not due yet
  // Its re-send, one period later, carries it.
  EXPECT_EQ(e.coordinator->PumpSend(now + period), 4);  // robot 0's and robot 1's mode and run state
  ASSERT_TRUE(ReceiveUntil(e.robot.get(), [&] { return mode_accepted() == 2; }));
  EXPECT_EQ(in.mode.load(), static_cast<std::uint8_t>(Mode::kCarry));
  EXPECT_EQ(e.coordinator->counts(MirrorPort::kMode, kRobot).resent, 1);
  // A further re-send of the same mode is a repeat.
  now += 2 * period;
  EXPECT_EQ(e.coordinator->PumpSend(now), 4);
  ASSERT_TRUE(ReceiveUntil(e.robot.get(), [&] { return mode_handled() == 3; }));
  EXPECT_EQ(e.robot->counts(MirrorPort::kMode, kRobot).repeats, 1);
  EXPECT_EQ(in.mode.load(), static_cast<std::uint8_t>(Mode::kCarry));

  // A HAL reset: asked once, lost, repeated, done once by robot 1's loop (which consumes it).
  const auto reset_handled = [&] { return Handled(e.robot->counts(MirrorPort::kHalReset, kRobot)); };
  out.hal_reset.store(true);
  e.coordinator->set_faults(all);
  now += 1'000'000;
  (void)e.coordinator->PumpSend(now);
  e.coordinator->set_faults(MirrorFaults{});
  EXPECT_FALSE(out.hal_reset.load());  // taken by the mirror
  EXPECT_FALSE(in.hal_reset.load());
  now += period;
  (void)e.coordinator->PumpSend(now);
  ASSERT_TRUE(ReceiveUntil(e.robot.get(), [&] { return reset_handled() == 1; }));
  EXPECT_TRUE(in.hal_reset.exchange(false));  // robot 1's loop resets its HAL
  for (int k = 0; k < 3; ++k) {  // the request's re-sends do not reset it again
    now += period;
    (void)e.coordinator->PumpSend(now);
    ASSERT_TRUE(ReceiveUntil(e.robot.get(), [&] { return reset_handled() == 2 + k; }));
    EXPECT_FALSE(in.hal_reset.load());
  }
  EXPECT_EQ(e.robot->counts(MirrorPort::kHalReset, kRobot).repeats, 3);
  out.hal_reset.store(true);  // a second request resets it again
  (void)e.coordinator->PumpSend(now + 1000);
  ASSERT_TRUE(ReceiveUntil(e.robot.get(), [&] { return e.robot->counts(MirrorPort::kHalReset, kRobot).accepted == 2; }));
  EXPECT_TRUE(in.hal_reset.load());

  // A black-box trigger is sent black_box_repeats times, applied once.
  BlackBoxTrigger t;
  t.reason = 2;
  t.robot = 0;
  t.t_ns = 12345;
  e.coordinator_bus->black_box[kRobot].Write(t);
  for (int k = 0; k < e.config.black_box_repeats + 3; ++k) (void)e.coordinator->PumpSend(now += period);
  EXPECT_EQ(e.coordinator->counts(MirrorPort::kBlackBox, kRobot).sent, e.config.black_box_repeats);
  ASSERT_TRUE(ReceiveUntil(e.robot.get(), [&] {
    return Handled(e.robot->counts(MirrorPort::kBlackBox, kRobot)) == e.config.black_box_repeats;
  }));
  EXPECT_EQ(e.robot->counts(MirrorPort::kBlackBox, kRobot).accepted, 1);
  ASSERT_TRUE(e.robot_bus->black_box[kRobot].Update());
  EXPECT_EQ(e.robot_bus->black_box[kRobot].Read().t_ns, 12345);
  EXPECT_FALSE(e.robot_bus->black_box[kRobot].Update());
}

// The run's end reaches robot i's end however its datagrams fare: a lost change arrives with
// the next re-send, and a value overtaken on the way never clears what has latched. Robot i's
// start is sent only once it is known, then re-sent.
TEST(PortMirror, TheRunsEndAndTheRobotsStartAreRepeatedAndLatch) {
  Ends e;
  ASSERT_TRUE(e.coordinator && e.robot);
  TeamBus& cb = *e.coordinator_bus;
  TeamBus& rb = *e.robot_bus;
  const std::int64_t period = 20'000'000;
  std::int64_t now = 1'000'000'000;
  const auto run_accepted = [&] { return e.robot->counts(MirrorPort::kRun, kRobot).accepted; };
  const auto start_sent = [&] { return e.robot->counts(MirrorPort::kStart, kRobot).sent; };
  // Running: nothing has ended.
  (void)e.coordinator->PumpSend(now);
  ASSERT_TRUE(ReceiveUntil(e.robot.get(), [&] { return run_accepted() == 1; }));
  EXPECT_EQ(rb.stop_at_ns.load(), -1);
  EXPECT_FALSE(rb.stop_requested.load());
  EXPECT_FALSE(rb.coordinator_done.load());
  // No start yet: robot 1 says nothing of it, even when its re-sends are due.
  (void)e.robot->PumpSend(now);
  (void)e.robot->PumpSend(now + 2 * period);
  EXPECT_EQ(start_sent(), 0);

  // The stop sequence begins; the change is lost and arrives with the re-send.
  cb.stop_requested.store(true);
  MirrorFaults all;
  all.drop_every = 1;
  e.coordinator->set_faults(all);
  (void)e.coordinator->PumpSend(now += 1'000'000);
  EXPECT_GE(e.coordinator->counts(MirrorPort::kRun, kRobot).dropped, 1);
  e.coordinator->set_faults(MirrorFaults{});
  EXPECT_FALSE(rb.stop_requested.load());
  (void)e.coordinator->PumpSend(now += period);
  ASSERT_TRUE(ReceiveUntil(e.robot.get(), [&] { return run_accepted() == 2; }));
  EXPECT_TRUE(rb.stop_requested.load());
  EXPECT_EQ(rb.stop_at_ns.load(), -1);

  // The end and the last solve, sent with every 3rd datagram overtaken by the next.
  MirrorFaults reorder;
  reorder.reorder_every = 3;
  e.coordinator->set_faults(reorder);
  cb.stop_at_ns.store(9'000'000'000);
  cb.coordinator_done.store(true);
  for (int k = 0; k < 6; ++k) (void)e.coordinator->PumpSend(now += period);
  e.coordinator->set_faults(MirrorFaults{});
  (void)e.coordinator->PumpSend(now += period);  // sends what was held back
  ASSERT_TRUE(ReceiveUntil(e.robot.get(), [&] { return run_accepted() == 3; }));
  EXPECT_EQ(rb.stop_at_ns.load(), 9'000'000'000);
  EXPECT_TRUE(rb.stop_requested.load());
  EXPECT_TRUE(rb.coordinator_done.load());
  // A later word that says less clears nothing: a run that has ended does not start again.
  cb.stop_at_ns.store(-1);
  cb.stop_requested.store(false);
  cb.coordinator_done.store(false);
  (void)e.coordinator->PumpSend(now += 1000);
  ASSERT_TRUE(ReceiveUntil(e.robot.get(), [&] { return run_accepted() == 4; }));
  EXPECT_EQ(rb.stop_at_ns.load(), 9'000'000'000);
  EXPECT_TRUE(rb.stop_requested.load());
  EXPECT_TRUE(rb.coordinator_done.load());

  // Robot 1's start: sent once known, re-sent, applied once.
  rb.run_origin_ns.store(123'456'789);
  (void)e.robot->PumpSend(now);
  EXPECT_EQ(start_sent(), 1);
  for (int k = 1; k <= 3; ++k) (void)e.robot->PumpSend(now + k * period);
  EXPECT_EQ(start_sent(), 4);
  ASSERT_TRUE(ReceiveUntil(e.coordinator.get(),
                           [&] { return Handled(e.coordinator->counts(MirrorPort::kStart, kRobot)) == 4; }));
  EXPECT_EQ(e.coordinator->counts(MirrorPort::kStart, kRobot).accepted, 1);
  EXPECT_EQ(e.coordinator->counts(MirrorPort::kStart, kRobot).repeats, 3);
  EXPECT_EQ(cb.robot_origin_ns[kRobot].load(), 123'456'789);
}

TEST(PortMirror, ThePublishAndThePumpsAllocateNothing) {
  Ends e;
  ASSERT_TRUE(e.coordinator && e.robot);
  ASSERT_TRUE(aclm::testing::HooksInstalled());
  TeamBus& cb = *e.coordinator_bus;
  TeamBus& rb = *e.robot_bus;
  std::int64_t now = base::MonotonicNowNs();
  // One round first (set-up: the first sends of the state-like ports).
  (void)e.coordinator->PumpSend(now);
  (void)e.robot->PumpSend(now);
  ASSERT_TRUE(ReceiveUntil(e.robot.get(), [&] { return e.robot->total().accepted >= 1; }));       // robot 1's mode
  ASSERT_TRUE(ReceiveUntil(e.coordinator.get(), [&] { return e.coordinator->total().accepted >= 1; }));  // its progress
  const std::int64_t robot_before = e.robot->total().accepted;
  const std::int64_t coordinator_before = e.coordinator->total().accepted;
  {
    aclm::testing::AllocGuard guard;
    for (std::int64_t k = 1; k <= 5; ++k) {
      // The writers (RT threads): publish, tell the mirror.
      RobotWindow& w = cb.subproblem[kRobot].window.WriteSlot();
      w.solve = k;
      cb.subproblem[kRobot].window.Publish();
      RobotPlanMsg& p = cb.robot[kRobot].plan_in.WriteSlot();
      p.solve_index = k;
      p.own_slice = true;
      cb.robot[kRobot].plan_in.Publish();
      e.coordinator->Notify();
      ObservedRobot& o = rb.robot[kRobot].observed_out.WriteSlot();
      o.stamp_ns = k;
      rb.robot[kRobot].observed_out.Publish();
      rb.subproblem[kRobot].receipt.Write(RobotSliceReceipt{k, 0, true, 1.0});
      e.robot->Notify();
      // The mirrors' threads.
      now += 1'000'000;
      (void)e.coordinator->PumpSend(now);
      (void)e.robot->PumpSend(now);
      const std::int64_t rw = robot_before + 2 * k, cw = coordinator_before + 2 * k;
      ASSERT_TRUE(ReceiveUntil(e.robot.get(), [&] { return e.robot->total().accepted >= rw; }));
      ASSERT_TRUE(ReceiveUntil(e.coordinator.get(), [&] { return e.coordinator->total().accepted >= cw; }));
    }
    EXPECT_EQ(guard.allocations(), 0);
  }
  // The calls did their full work: every value crossed.
  ASSERT_TRUE(rb.subproblem[kRobot].window.Update());
  EXPECT_EQ(rb.subproblem[kRobot].window.Read().solve, 5);
  ASSERT_TRUE(rb.robot[kRobot].plan_in.Update());
  EXPECT_EQ(rb.robot[kRobot].plan_in.Read().solve_index, 5);
  ASSERT_TRUE(cb.robot[kRobot].observed_out.Update());
  EXPECT_EQ(cb.robot[kRobot].observed_out.Read().stamp_ns, 5);
  ASSERT_TRUE(cb.subproblem[kRobot].receipt.Update());
  EXPECT_EQ(cb.subproblem[kRobot].receipt.Read().solve, 5);
}

TEST(PortMirror, LcmsOwnClientDecodesTheDatagrams) {
  Ends e;
  ASSERT_TRUE(e.coordinator && e.robot);
  // Robot 1's ports go to the group + 2: an LCM client listening there.
  in_addr base{};
  ASSERT_EQ(inet_pton(AF_INET, e.config.net.group.c_str(), &base), 1);
  in_addr robot1{};
  robot1.s_addr = htonl(ntohl(base.s_addr) + 1 + kRobot);
  char group[INET_ADDRSTRLEN] = {};
  ASSERT_NE(inet_ntop(AF_INET, &robot1, group, sizeof(group)), nullptr);
  lcm::LCM lcm("udpm://" + std::string(group) + ":" + std::to_string(e.config.net.port) + "?ttl=0");
  ASSERT_TRUE(lcm.good());
  struct Sink {
    int got = 0;
    aclmlcm::lcmt_port_value last{};
    void On(const lcm::ReceiveBuffer*, const std::string&, const aclmlcm::lcmt_port_value* m) {
      ++got;
      last = *m;
    }
  } sink;
  lcm::Subscription* sub = lcm.subscribe(e.coordinator->Channel(MirrorPort::kWindow, kRobot), &Sink::On, &sink);
  RobotWindow& w = e.coordinator_bus->subproblem[kRobot].window.WriteSlot();
  Pattern(&w, 11);
  std::vector<std::uint8_t> sent(Bytes(w), Bytes(w) + sizeof(RobotWindow));
  e.coordinator_bus->subproblem[kRobot].window.Publish();
  (void)e.coordinator->PumpSend(base::MonotonicNowNs());
  for (int k = 0; k < 20 && sink.got == 0; ++k) lcm.handleTimeout(100);
  lcm.unsubscribe(sub);
  ASSERT_EQ(sink.got, 1);
  EXPECT_EQ(sink.last.port, static_cast<int>(MirrorPort::kWindow));
  EXPECT_EQ(sink.last.robot, kRobot);
  EXPECT_EQ(static_cast<std::uint64_t>(sink.last.layout_hash), PortMirror::LayoutHash());
  EXPECT_EQ(static_cast<std::uint64_t>(sink.last.sender), e.coordinator->sender_id());
  EXPECT_EQ(sink.last.sequence, 1);
  EXPECT_EQ(sink.last.generation, 1);
  ASSERT_EQ(sink.last.bytes, static_cast<int>(sizeof(RobotWindow)));
  EXPECT_EQ(std::vector<std::uint8_t>(sink.last.value.begin(), sink.last.value.end()), sent);
  EXPECT_EQ(e.coordinator->Channel(MirrorPort::kWindow, kRobot), e.config.channel_prefix + "_WINDOW_1");
}

TEST(PortMirror, BadSetUpIsRefusedWithTheReason) {
  auto bus = std::make_unique<TeamBus>();
  const auto refused = [&](PortMirrorConfig c, MirrorEnd end, int robot, const std::string& names) {
    std::string error;
    auto m = PortMirror::Open(c, bus.get(), end, robot, &error);
    EXPECT_FALSE(m);
    EXPECT_NE(error.find(names), std::string::npos) << error;
  };
  PortMirrorConfig c = Config();
  {
    std::string error;
    EXPECT_FALSE(PortMirror::Open(c, nullptr, MirrorEnd::kCoordinator, 0, &error));
    EXPECT_NE(error.find("team bus"), std::string::npos) << error;
  }
  PortMirrorConfig bad = c;
  bad.robots = 0;
  refused(bad, MirrorEnd::kCoordinator, 0, "robots 0");
  bad.robots = kMaxRobots + 1;
  refused(bad, MirrorEnd::kCoordinator, 0, "robots 9");
  refused(c, MirrorEnd::kRobot, 2, "robot 2 is not in [0, 1]");
  refused(c, MirrorEnd::kRobot, -1, "robot -1");
  bad = c;
  bad.resend_period = 0.0;
  refused(bad, MirrorEnd::kCoordinator, 0, "resend_period");
  bad = c;
  bad.poll_period = -1.0;
  refused(bad, MirrorEnd::kCoordinator, 0, "poll_period");
  bad = c;
  bad.fifo = true;
  bad.priority = 0;
  refused(bad, MirrorEnd::kCoordinator, 0, "priority 0");
  bad = c;
  bad.copies = 5;
  refused(bad, MirrorEnd::kCoordinator, 0, "copies 5");
  bad = c;
  bad.black_box_repeats = 0;
  refused(bad, MirrorEnd::kCoordinator, 0, "black_box_repeats");
  bad = c;
  bad.faults.drop_share = 1.5;
  refused(bad, MirrorEnd::kCoordinator, 0, "drop_share");
  bad = c;
  bad.faults.reorder_every = -2;
  refused(bad, MirrorEnd::kCoordinator, 0, "reorder_every");
  bad = c;
  bad.channel_prefix = std::string(60, 'A');
  refused(bad, MirrorEnd::kCoordinator, 0, "channel_prefix");
  bad = c;
  bad.channel_prefix.clear();
  refused(bad, MirrorEnd::kCoordinator, 0, "channel_prefix");
  bad = c;
  bad.net.group = "10.0.0.1";
  refused(bad, MirrorEnd::kCoordinator, 0, "not an IPv4 multicast address");
  bad = c;
  bad.net.port = 0;
  refused(bad, MirrorEnd::kCoordinator, 0, "port 0");
}

TEST(PortMirror, TheLayoutHashNamesThisBuildAndTheHeaderRoundTrips) {
  EXPECT_NE(PortMirror::LayoutHash(), 0u);
  EXPECT_EQ(PortMirror::PlanHeaderBytes(), static_cast<int>(offsetof(RobotPlanMsg, robot) + sizeof(double)));
  PortDatagramHeader h;
  h.utime_us = -5;
  h.layout_hash = 0x8000000000000001ull;
  h.sender = 42;
  h.sequence = 7;
  h.generation = 3;
  h.port = static_cast<int>(MirrorPort::kSafety);
  h.robot = 6;
  h.bytes = 3;
  const std::uint8_t value[3] = {1, 2, 3};
  std::uint8_t buffer[128];
  ASSERT_EQ(EncodePortDatagram(h, value, buffer, sizeof(buffer)), kPortHeaderBytes + 3);
  EXPECT_EQ(EncodePortDatagram(h, value, buffer, kPortHeaderBytes + 2), -1);  // does not fit
  PortDatagramHeader got;
  const std::uint8_t* v = nullptr;
  ASSERT_TRUE(DecodePortDatagram(buffer, kPortHeaderBytes + 3, &got, &v));
  EXPECT_EQ(got.utime_us, -5);
  EXPECT_EQ(got.layout_hash, h.layout_hash);
  EXPECT_EQ(got.sender, 42u);
  EXPECT_EQ(got.sequence, 7u);
  EXPECT_EQ(got.generation, 3u);
  EXPECT_EQ(got.port, h.port);
  EXPECT_EQ(got.robot, 6);
  EXPECT_EQ(got.bytes, 3);
  EXPECT_EQ(v[2], 3);
  EXPECT_FALSE(DecodePortDatagram(buffer, kPortHeaderBytes + 2, &got, &v));  // a length that does not add up
  buffer[0] ^= 1;
  EXPECT_FALSE(DecodePortDatagram(buffer, kPortHeaderBytes + 3, &got, &v));  // another type
}

}  // namespace
}  // namespace aclm::firmware
