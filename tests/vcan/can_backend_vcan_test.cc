// The SocketCAN backend (hal/can) against the motor-driver emulator core (sim_hal/emulator)
// over real vcan interfaces, with can-utils as independent peers: candump captures the
// backend's frames (decoded here, bit for bit, by this file's own MIT packer), cansend
// injects malformed and error frames, the kernel's CAN_RAW filters do the filtering.
//
// Runs only where AF_CAN works (tests/vcan/vcan_harness.py: under qemu, or natively).
// Lockstep: backend and emulator share one simulated clock (VcanLockstepClock); whenever the
// backend waits, the emulator is pumped and reads its own vcan sockets. vcan delivers a
// frame to the other sockets inside the sending syscall, so a reply is normally queued
// before the backend looks; a short real-time grace poll covers a delivery deferred to
// ksoftirqd. Nothing here asserts on wall-clock time; round-trip times are reported as
// [vcan-metric] lines.

#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <poll.h>
#include <spawn.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "aclm/hal/can/bus_map.h"
#include "aclm/hal/can/can_backend.h"
#include "aclm/hal/can/can_clock.h"
#include "aclm/hal/can/transport.h"
#include "aclm/sim_hal/motor_emulator.h"
#include "aclm/testing/alloc_guard.h"

extern char** environ;

namespace {

namespace hcan = ::aclm::hal::can;
using aclm::hal::HalStatus;
using aclm::hal::Lifecycle;
using aclm::hal::RobotCommand;
using aclm::hal::RobotState;

constexpr int kGraceMs = 20;  // real time granted to a frame still in the kernel

std::int64_t MonotonicNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

bool ReadyNow(int fd) {
  pollfd p{fd, POLLIN, 0};
  return poll(&p, 1, 0) > 0 && (p.revents & POLLIN) != 0;
}

// Simulated time shared by backend and emulator (see the file comment).
class VcanLockstepClock final : public hcan::CanClock {
 public:
  void set_peer(hcan::ManualCanClock::Peer* peer, std::vector<int> peer_fds) {
    peer_ = peer;
    peer_fds_ = std::move(peer_fds);
  }
  void Advance(std::int64_t dt) { now_ += dt; }
  std::int64_t NowNs() noexcept override { return now_; }
  bool WaitReadable(int epoll_fd, std::int64_t deadline_ns) noexcept override {
    for (;;) {
      const std::int64_t next = peer_ != nullptr ? peer_->Pump(now_) : std::numeric_limits<std::int64_t>::max();
      if (ReadyNow(epoll_fd)) return true;
      if (GraceWait(epoll_fd)) continue;  // something arrived late: pump and look again
      if (now_ >= deadline_ns) return false;
      std::int64_t to = next < deadline_ns ? next : deadline_ns;
      if (to <= now_) to = now_ + 1;
      now_ = to;
    }
  }

 private:
  bool GraceWait(int epoll_fd) noexcept {
    std::array<pollfd, 1 + hcan::kMaxBuses> p{};
    std::size_t n = 0;
    p[n++] = pollfd{epoll_fd, POLLIN, 0};
    for (const int fd : peer_fds_) p[n++] = pollfd{fd, POLLIN, 0};
    return poll(p.data(), n, kGraceMs) > 0;
  }

  std::int64_t now_ = 1'000'000'000;
  hcan::ManualCanClock::Peer* peer_ = nullptr;
  std::vector<int> peer_fds_;
};

// Backend and emulator on vcan0..vcan6 (DefaultB1Z1BusMap("vcan")).
struct VcanRig {
  VcanLockstepClock clock;
  std::vector<std::unique_ptr<hcan::FdCanTransport>> emu_side;
  std::unique_ptr<aclm::sim_hal::MotorEmulator> emu;
  std::unique_ptr<hcan::CanRobotHal> hal;
  std::int64_t period_ns = 2'000'000;
  std::string error;

  explicit VcanRig(aclm::sim_hal::EmulatorConfig ecfg = {}) {
    hcan::CanBackendConfig cfg;
    cfg.map = hcan::DefaultB1Z1BusMap("vcan");
    cfg.kp_ramp_ticks = 10;
    std::vector<hcan::CanTransport*> raw;
    std::vector<int> fds;
    for (const hcan::BusConfig& bus : cfg.map.buses) {
      std::string why;
      // The drivers' side accepts every frame (commands, the IMU request, injected junk).
      auto t = hcan::OpenSocketCan(bus.interface, nullptr, 0, 0, &why);
      if (t == nullptr) {
        error = bus.interface + ": " + why;
        return;
      }
      raw.push_back(t.get());
      fds.push_back(t->fd());
      emu_side.push_back(std::move(t));
    }
    ecfg.map = cfg.map;
    emu = std::make_unique<aclm::sim_hal::MotorEmulator>(ecfg, raw.data(), static_cast<int>(raw.size()));
    clock.set_peer(emu.get(), fds);
    hal = hcan::CanRobotHal::OpenSocketCan(cfg, &clock, &error);
    period_ns = static_cast<std::int64_t>(1e9 / cfg.map.control_rate_hz);
  }
  bool ok() const { return hal != nullptr && emu != nullptr; }

  HalStatus Step(const RobotCommand& cmd) {
    clock.Advance(period_ns);
    (void)emu->Pump(clock.NowNs());
    return hal->Write(cmd);
  }
  HalStatus PollStep() {
    clock.Advance(period_ns);
    (void)emu->Pump(clock.NowNs());
    return hal->Poll();
  }
  // Activates and runs the bumpless ramp to its end with `cmd`.
  void ActivateAndRamp(const RobotCommand& cmd) {
    for (int i = 0; i < 3; ++i) (void)PollStep();  // inactive: zero-gain polls
    ASSERT_EQ(hal->Activate(), HalStatus::kOk);
    ASSERT_EQ(hal->lifecycle(), Lifecycle::kActive);
    for (int i = 0; i < 12; ++i) ASSERT_EQ(Step(cmd), HalStatus::kOk) << "ramp tick " << i;
    for (int j = 0; j < aclm::hal::kJoints; ++j) ASSERT_EQ(hal->ramp(j), 1.0) << "joint " << j;
  }
};

RobotCommand HoldCommand(double q, double kp = 20.0, double kd = 1.0) {
  RobotCommand c;
  for (int j = 0; j < aclm::hal::kJoints; ++j) {
    c.joints[static_cast<std::size_t>(j)] = aclm::hal::JointCommand{q * (1 + j % 3) / 3.0, 0.0, kp, kd, 0.0};
  }
  return c;
}

// ---- can-utils as child processes. ----------------------------------------------------

pid_t Spawn(const std::vector<std::string>& argv, const std::string& stdout_path) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  if (!stdout_path.empty()) {
    posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, stdout_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  }
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

// Waits up to `timeout_ms` (a hang guard, not a timing check); exit status or -1.
int WaitExit(pid_t pid, int timeout_ms) {
  for (int waited = 0; waited <= timeout_ms; waited += 10) {
    int status = 0;
    const pid_t r = waitpid(pid, &status, WNOHANG);
    if (r == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    usleep(10'000);
  }
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  return -1;
}

int Cansend(const std::string& iface, const std::string& frame) {
  const pid_t pid = Spawn({"cansend", iface, frame}, "");
  return pid < 0 ? -1 : WaitExit(pid, 30'000);
}

// Receivers registered on `iface` over all of the kernel's CAN receive lists.
int Receivers(const std::string& iface) {
  int n = 0;
  for (const char* list : {"all", "fil", "inv", "sff", "eff", "err"}) {
    std::ifstream in(std::string("/proc/net/can/rcvlist_") + list);
    for (std::string line; std::getline(in, line);) {
      std::istringstream words(line);
      std::string first;
      words >> first;
      if (first == iface) ++n;
    }
  }
  return n;
}

// ---- The MIT command layout, packed independently of hal/can's codec (docs/can.md):
// u = floor((clamp(x) − min) · (2^bits − 1) / (max − min) + 1e-6), big-endian
// p 16 | v 12 | kp 12 | kd 12 | τ 12.
std::uint32_t Quantize(double x, double lo, double hi, int bits) {
  x = std::min(std::max(x, lo), hi);
  const double full = static_cast<double>((1u << bits) - 1u);
  return static_cast<std::uint32_t>(std::floor((x - lo) * full / (hi - lo) + 1e-6));
}

std::array<std::uint8_t, 8> PackCommand(const hcan::MotorRange& r, const aclm::hal::JointCommand& c) {
  const std::uint32_t p = Quantize(c.q_des, r.p_min, r.p_max, 16);
  const std::uint32_t v = Quantize(c.dq_des, r.v_min, r.v_max, 12);
  const std::uint32_t kp = Quantize(c.kp, r.kp_min, r.kp_max, 12);
  const std::uint32_t kd = Quantize(c.kd, r.kd_min, r.kd_max, 12);
  const std::uint32_t t = Quantize(c.tau_ff, r.t_min, r.t_max, 12);
  return {static_cast<std::uint8_t>(p >> 8), static_cast<std::uint8_t>(p & 0xFF),
          static_cast<std::uint8_t>(v >> 4), static_cast<std::uint8_t>(((v & 0xF) << 4) | (kp >> 8)),
          static_cast<std::uint8_t>(kp & 0xFF), static_cast<std::uint8_t>(kd >> 4),
          static_cast<std::uint8_t>(((kd & 0xF) << 4) | (t >> 8)), static_cast<std::uint8_t>(t & 0xFF)};
}

std::string Hex(const std::uint8_t* d, int n) {
  std::string s;
  char buf[3];
  for (int i = 0; i < n; ++i) {
    std::snprintf(buf, sizeof(buf), "%02X", d[i]);
    s += buf;
  }
  return s;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t i = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
  return v[i];
}

// ---- Tests. ---------------------------------------------------------------------------

TEST(CanBackendVcan, HandshakeThousandTicksClosedLoopAndStop) {
  VcanRig rig;
  ASSERT_TRUE(rig.ok()) << rig.error;
  // Inactive: zero-gain polls are answered, the drivers stay in rest mode.
  for (int i = 0; i < 3; ++i) EXPECT_EQ(rig.PollStep(), HalStatus::kOk) << "poll " << i;
  for (int m = 0; m < rig.emu->motor_count(); ++m) EXPECT_FALSE(rig.emu->motor(m).motor_mode);
  ASSERT_EQ(rig.hal->Activate(), HalStatus::kOk);
  EXPECT_EQ(rig.hal->counters().handshakes, 1u);
  for (int m = 0; m < rig.emu->motor_count(); ++m) {
    EXPECT_TRUE(rig.emu->motor(m).motor_mode) << "motor " << m << " did not enter motor mode";
    EXPECT_EQ(rig.emu->motor(m).zeros, 0u) << "set-zero is never sent";
  }
  const RobotCommand cmd = HoldCommand(0.3);
  constexpr int kTicks = 1000;
  std::vector<double> rtt_us, tick_us;
  rtt_us.reserve(kTicks);
  tick_us.reserve(kTicks);
  const std::uint64_t tx0 = rig.hal->counters().bus[0].tx_frames;
  int ok_ticks = 0;
  for (int i = 0; i < kTicks; ++i) {
    const std::int64_t t0 = MonotonicNs();
    const HalStatus s = rig.Step(cmd);
    tick_us.push_back(1e-3 * static_cast<double>(MonotonicNs() - t0));
    if (s == HalStatus::kOk) ++ok_ticks;
    const std::int64_t rtt = rig.hal->counters().last_rtt_kernel_ns;
    if (rtt > 0) rtt_us.push_back(1e-3 * static_cast<double>(rtt));
  }
  EXPECT_EQ(ok_ticks, kTicks);
  // Exactly one command per motor per tick on bus 0 (the LF leg: 3 motors).
  EXPECT_EQ(rig.hal->counters().bus[0].tx_frames - tx0, 3u * kTicks);
  for (int m = 0; m < rig.hal->motor_count(); ++m) {
    EXPECT_EQ(rig.hal->counters().motor[static_cast<std::size_t>(m)].missing, 0u) << "motor " << m;
  }
  // Closed loop: after 2 s of simulated time every joint sits at its target.
  RobotState st;
  EXPECT_EQ(rig.hal->Read(&st), HalStatus::kOk);
  for (int j = 0; j < aclm::hal::kJoints; ++j) {
    const double target = cmd.joints[static_cast<std::size_t>(j)].q_des;
    EXPECT_NEAR(rig.emu->joint_q(j), target, 0.01) << "joint " << j;
    EXPECT_NEAR(st.joints[static_cast<std::size_t>(j)].q, target, 0.01) << "joint " << j;
    EXPECT_NE(st.joints[static_cast<std::size_t>(j)].status & aclm::hal::kJointValid, 0u) << "joint " << j;
  }
  EXPECT_TRUE(st.imu.valid);
  EXPECT_GT(rig.hal->counters().imu_samples, static_cast<std::uint64_t>(kTicks - 1));
  // Stop: exit frames to every motor.
  EXPECT_EQ(rig.hal->Deactivate(), HalStatus::kOk);
  (void)rig.emu->Pump(rig.clock.NowNs());
  for (int m = 0; m < rig.emu->motor_count(); ++m) {
    EXPECT_FALSE(rig.emu->motor(m).motor_mode) << "motor " << m << " still in motor mode";
    EXPECT_GE(rig.emu->motor(m).exits, 1u) << "motor " << m;
  }
  // Reported, not asserted: real time from the send phase to the kernel's receive stamp of
  // the tick's last reply, and the wall time of a whole tick (software emulation in qemu).
  std::printf("[vcan-metric] can_vcan_rtt_median %.1f us\n", Percentile(rtt_us, 0.5));
  std::printf("[vcan-metric] can_vcan_rtt_p90 %.1f us\n", Percentile(rtt_us, 0.9));
  std::printf("[vcan-metric] can_vcan_rtt_max %.1f us\n", Percentile(rtt_us, 1.0));
  std::printf("[vcan-metric] can_vcan_tick_wall_median %.1f us\n", Percentile(tick_us, 0.5));
  std::printf("[vcan-metric] can_vcan_tick_wall_p90 %.1f us\n", Percentile(tick_us, 0.9));
}

TEST(CanBackendVcan, CandumpSeesEveryCommandBitForBit) {
  VcanRig rig;
  ASSERT_TRUE(rig.ok()) << rig.error;
  ASSERT_NO_FATAL_FAILURE(rig.ActivateAndRamp(HoldCommand(0.0)));
  // candump on the LF leg's bus, only the three command ids (replies use id 0x000).
  constexpr int kTicks = 60;
  const std::string log = "/tmp/aclm_vcan_candump_" + std::to_string(getpid()) + ".log";
  const int before = Receivers("vcan0");
  const pid_t dump = Spawn({"candump", "-L", "-n", std::to_string(3 * kTicks), "vcan0,001:7FF,002:7FF,003:7FF"}, log);
  ASSERT_GT(dump, 0) << "cannot start candump (can-utils)";
  for (int i = 0; i < 3000 && Receivers("vcan0") < before + 3; ++i) usleep(10'000);
  ASSERT_GE(Receivers("vcan0"), before + 3) << "candump never registered its filters";

  const hcan::BusMap map = hcan::DefaultB1Z1BusMap("vcan");
  std::vector<std::array<std::uint8_t, 8>> expected;
  std::vector<std::uint32_t> expected_id;
  for (int i = 0; i < kTicks; ++i) {
    RobotCommand cmd;
    const double ph = 0.1 * i;
    for (int j = 0; j < aclm::hal::kJoints; ++j) {
      // Inside every range, so nothing is clamped; varied so each field's bits move.
      cmd.joints[static_cast<std::size_t>(j)] =
          aclm::hal::JointCommand{0.3 * std::sin(ph + j), 0.5 * std::cos(ph), 20.0 + 5.0 * std::sin(ph),
                                  1.0 + 0.2 * std::cos(ph + 1.0), 2.0 * std::sin(2.0 * ph)};
    }
    ASSERT_EQ(rig.Step(cmd), HalStatus::kOk) << "tick " << i;
    for (int m = 0; m < static_cast<int>(map.motors.size()); ++m) {
      const hcan::MotorConfig& mc = map.motors[static_cast<std::size_t>(m)];
      if (mc.bus != 0) continue;
      ASSERT_EQ(mc.direction, 1.0);  // leg motors: joint frame = motor frame
      ASSERT_EQ(mc.offset, 0.0);
      expected.push_back(PackCommand(map.models[static_cast<std::size_t>(mc.model)].range,
                                     cmd.joints[static_cast<std::size_t>(mc.joint)]));
      expected_id.push_back(mc.can_id);
    }
  }
  ASSERT_EQ(WaitExit(dump, 60'000), 0) << "candump did not see " << 3 * kTicks << " frames";
  std::ifstream in(log);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  std::remove(log.c_str());
  ASSERT_EQ(lines.size(), expected.size());
  for (std::size_t k = 0; k < lines.size(); ++k) {
    // "(1797101251.504766) vcan0 001#0123456789ABCDEF"
    char want[64];
    std::snprintf(want, sizeof(want), " vcan0 %03X#%s", expected_id[k], Hex(expected[k].data(), 8).c_str());
    const std::size_t close = lines[k].find(')');
    ASSERT_NE(close, std::string::npos) << lines[k];
    EXPECT_EQ(lines[k].substr(close + 1), want) << "frame " << k << " (tick " << k / 3 << ")";
  }
}

TEST(CanBackendVcan, CansendMalformedAndErrorFramesAreCountedOrFilteredAndIgnored) {
  VcanRig rig;
  ASSERT_TRUE(rig.ok()) << rig.error;
  const RobotCommand cmd = HoldCommand(0.1);
  ASSERT_NO_FATAL_FAILURE(rig.ActivateAndRamp(cmd));
  const hcan::CanBusCounters& b0 = rig.hal->counters().bus[0];
  auto inject_then_tick = [&](const char* frame) {
    EXPECT_EQ(Cansend("vcan0", frame), 0) << "cansend vcan0 " << frame;
    return rig.Step(cmd);
  };
  // The kernel's CAN_RAW_FILTER (reply id, exact, standard data frames only) drops these:
  // only the tick's three replies are read.
  for (const char* filtered : {"123#00", "000#R", "00000000#000102030405"}) {
    const std::uint64_t rx = b0.rx_frames;
    EXPECT_EQ(inject_then_tick(filtered), HalStatus::kOk) << filtered;
    EXPECT_EQ(b0.rx_frames - rx, 3u) << filtered << " reached the backend";
  }
  // On the reply id: counted and ignored, the robot stays active.
  std::uint64_t n = b0.rx_wrong_length;
  EXPECT_EQ(inject_then_tick("000#0102"), HalStatus::kOk);
  EXPECT_EQ(b0.rx_wrong_length - n, 1u);
  n = b0.rx_unknown_id;
  EXPECT_EQ(inject_then_tick("000#09AABBCCDDEE"), HalStatus::kOk);  // motor id 9: not on this bus
  EXPECT_EQ(b0.rx_unknown_id - n, 1u);
  // A stray reply from a known motor outside its tick: late, not taken as this tick's.
  n = b0.rx_late;
  EXPECT_EQ(inject_then_tick("000#017FFF7FF7FF"), HalStatus::kOk);
  EXPECT_EQ(b0.rx_late - n, 1u);
  // Error frames (CAN_RAW_ERR_FILTER): a controller error is counted; bus-off marks the bus
  // and is recovered by a fresh enter-motor-mode handshake.
  n = b0.error_frames;
  EXPECT_EQ(inject_then_tick("20000004#0004000000000000"), HalStatus::kOk);
  EXPECT_EQ(b0.error_frames - n, 1u);
  EXPECT_EQ(b0.last_error_class, static_cast<std::uint32_t>(CAN_ERR_CRTL));
  EXPECT_EQ(b0.bus_off_events, 0u);
  const std::uint64_t enters = rig.emu->motor(0).enters;
  (void)inject_then_tick("20000040#0000000000000000");
  EXPECT_EQ(b0.bus_off_events, 1u);
  int ok = 0;
  for (int i = 0; i < 20; ++i) ok += rig.Step(cmd) == HalStatus::kOk ? 1 : 0;
  EXPECT_EQ(b0.recoveries, 1u);
  EXPECT_EQ(b0.state, hcan::BusState::kOk);
  EXPECT_GT(rig.emu->motor(0).enters, enters) << "no fresh handshake after bus-off";
  EXPECT_GE(ok, 10) << "the bus did not come back";
  EXPECT_EQ(rig.hal->lifecycle(), Lifecycle::kActive);
  EXPECT_EQ(rig.hal->counters().damping_entries, 0u);
}

TEST(CanBackendVcan, SilentDriversGoStaleThenDampingLatchedUntilReset) {
  VcanRig rig;
  ASSERT_TRUE(rig.ok()) << rig.error;
  const RobotCommand cmd = HoldCommand(0.1);
  ASSERT_NO_FATAL_FAILURE(rig.ActivateAndRamp(cmd));
  rig.emu->faults().silent = true;
  rig.emu->faults().silent_bus = 2;  // the LH leg's bus
  EXPECT_EQ(rig.Step(cmd), HalStatus::kOk) << "one missing tick is tolerated";
  EXPECT_EQ(rig.Step(cmd), HalStatus::kStale) << "two missing ticks: stale";
  int fault_tick = -1;
  for (int i = 3; i <= 12 && fault_tick < 0; ++i) {
    if (rig.Step(cmd) == HalStatus::kFault) fault_tick = i;
  }
  EXPECT_EQ(fault_tick, 10) << "damping after 10 missing ticks";
  EXPECT_EQ(rig.hal->lifecycle(), Lifecycle::kFault);
  EXPECT_STREQ(rig.hal->counters().fault_reason, "missing");
  // Damping on the wire, seen by the emulator's motors on a healthy bus: kp 0, τ 0, kd > 0.
  EXPECT_EQ(rig.Step(cmd), HalStatus::kFault);
  (void)rig.emu->Pump(rig.clock.NowNs());
  EXPECT_EQ(rig.emu->motor(0).cmd.kp, 0.0);
  EXPECT_NEAR(rig.emu->motor(0).cmd.tau_ff, 0.0, 0.05);  // 1 LSB of the ±100 N·m, 12-bit field
  EXPECT_GT(rig.emu->motor(0).cmd.kd, 0.5);
  // The drivers answer again: still latched.
  rig.emu->faults().silent = false;
  for (int i = 0; i < 5; ++i) EXPECT_EQ(rig.Step(cmd), HalStatus::kFault);
  EXPECT_EQ(rig.hal->Activate(), HalStatus::kFault) << "activation refused while latched";
  // Explicit reset, fresh handshake, healthy again.
  EXPECT_EQ(rig.hal->ResetFault(), HalStatus::kOk);
  EXPECT_EQ(rig.hal->lifecycle(), Lifecycle::kInactive);
  EXPECT_EQ(rig.hal->Activate(), HalStatus::kOk);
  int ok = 0;
  for (int i = 0; i < 20; ++i) ok += rig.Step(cmd) == HalStatus::kOk ? 1 : 0;
  EXPECT_EQ(ok, 20);
  EXPECT_EQ(rig.hal->counters().damping_entries, 1u);
}

TEST(CanBackendVcan, DelayedRepliesWithinTheDeadlineAreFineBeyondItAreLate) {
  VcanRig rig;
  ASSERT_TRUE(rig.ok()) << rig.error;
  const RobotCommand cmd = HoldCommand(0.1);
  ASSERT_NO_FATAL_FAILURE(rig.ActivateAndRamp(cmd));
  rig.emu->faults().delay_ns = 200'000;  // well inside every bus's deadline (≈ 1 ms)
  for (int i = 0; i < 5; ++i) EXPECT_EQ(rig.Step(cmd), HalStatus::kOk) << "tick " << i;
  const std::uint64_t missing0 = rig.hal->counters().motor[0].missing;
  EXPECT_EQ(missing0, 0u);
  const std::uint64_t late0 = rig.hal->counters().bus[0].rx_late;
  rig.emu->faults().delay_ns = 1'500'000;  // past every deadline, within the 2 ms period
  EXPECT_EQ(rig.Step(cmd), HalStatus::kOk) << "one late tick is one missing tick";
  EXPECT_EQ(rig.hal->counters().motor[0].missing - missing0, 1u);
  rig.emu->faults().delay_ns = 0;
  EXPECT_EQ(rig.Step(cmd), HalStatus::kOk);
  // The three LF replies of the delayed tick were drained at the next tick's start as late.
  EXPECT_EQ(rig.hal->counters().bus[0].rx_late - late0, 3u);
  EXPECT_EQ(rig.hal->counters().motor[0].missing - missing0, 1u);
  EXPECT_EQ(rig.hal->lifecycle(), Lifecycle::kActive);
}

TEST(CanBackendVcan, FullTickOnRealSocketsAllocatesNothingAndServesEveryMotor) {
  VcanRig rig;
  ASSERT_TRUE(rig.ok()) << rig.error;
  const RobotCommand cmd = HoldCommand(0.2);
  ASSERT_NO_FATAL_FAILURE(rig.ActivateAndRamp(cmd));
  std::vector<std::uint64_t> replies(static_cast<std::size_t>(rig.hal->motor_count()));
  for (int m = 0; m < rig.hal->motor_count(); ++m) {
    replies[static_cast<std::size_t>(m)] = rig.hal->counters().motor[static_cast<std::size_t>(m)].replies;
  }
  HalStatus s = HalStatus::kFault;
  {
    aclm::testing::AllocGuard guard;
    s = rig.Step(cmd);
    EXPECT_EQ(guard.allocations(), 0);
  }
  EXPECT_EQ(s, HalStatus::kOk);
  for (int m = 0; m < rig.hal->motor_count(); ++m) {
    EXPECT_EQ(rig.hal->counters().motor[static_cast<std::size_t>(m)].replies - replies[static_cast<std::size_t>(m)], 1u)
        << "motor " << m << " not served";
  }
}

}  // namespace
