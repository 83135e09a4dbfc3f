// The CAN backend on real SocketCAN (vcan): run inside the qemu VM by tests/vcan (or natively
// on a host with vcan). Every case skips cleanly where AF_CAN or the interface is missing.
//
// Environment:
//   ACLM_CAN_IFACES       interfaces, comma or space separated (default: the harness's
//                         ACLM_VCAN_IFACES, else "vcan0"); the first is used by the one-bus
//                         cases, seven are needed by the full-robot case
//   ACLM_MOTOR_EMULATOR   path of aclm-motor-emulator (full-robot case against the process)
//   ACLM_CAN_CONFIG       path of firmware/config/can/b1-z1.toml (same case)
// can-utils (candump, cansend) must be on PATH for the cases that use them.
//
// Protocol behaviour is asserted (frames, order, counters, the fault ladder); time is not:
// the collect margin is generous and round-trip times are printed as [vcan-metric] lines.
#include <gtest/gtest.h>
#include <linux/can/error.h>
#include <fcntl.h>
#include <net/if.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "aclm/hal/can/can_backend.h"
#include "aclm/sim_hal/motor_emulator.h"

extern char** environ;

namespace aclm::testing {
namespace {

namespace hcan = ::aclm::hal::can;
using hal::HalStatus;
using hal::JointCommand;
using hal::Lifecycle;
using hal::RobotCommand;
using hal::RobotState;

// ACLM_CAN_IFACES, else the harness's ACLM_VCAN_IFACES, else "vcan0" (comma or space separated).
std::vector<std::string> Interfaces() {
  const char* env = std::getenv("ACLM_CAN_IFACES");
  if (env == nullptr || *env == '\0') env = std::getenv("ACLM_VCAN_IFACES");
  std::string s = env != nullptr && *env != '\0' ? env : "vcan0";
  std::replace(s.begin(), s.end(), ',', ' ');
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (ss >> item) out.push_back(item);
  return out;
}

// Empty when usable, else the reason to skip.
std::string Unavailable(std::size_t needed) {
  std::string why;
  if (!hcan::SocketCanAvailable(&why)) return "no AF_CAN on this kernel: " + why;
  const std::vector<std::string> ifs = Interfaces();
  if (ifs.size() < needed) return "needs " + std::to_string(needed) + " interfaces in ACLM_CAN_IFACES";
  for (std::size_t i = 0; i < needed; ++i) {
    if (if_nametoindex(ifs[i].c_str()) == 0) return "interface " + ifs[i] + " does not exist";
  }
  return "";
}

bool OnPath(const char* prog) {
  const char* path = std::getenv("PATH");
  std::stringstream ss(path != nullptr ? path : "/usr/bin:/bin");
  std::string dir;
  while (std::getline(ss, dir, ':')) {
    if (access((dir + "/" + prog).c_str(), X_OK) == 0) return true;
  }
  return false;
}

pid_t Spawn(const std::vector<std::string>& argv, const std::string& stdout_file) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  if (!stdout_file.empty()) {
    posix_spawn_file_actions_addopen(&fa, 1, stdout_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  }
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

int RunProgram(const std::vector<std::string>& argv) {
  const pid_t pid = Spawn(argv, "");
  if (pid < 0) return -1;
  int st = 0;
  waitpid(pid, &st, 0);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

void Stop(pid_t pid) {
  if (pid <= 0) return;
  kill(pid, SIGINT);
  int st = 0;
  waitpid(pid, &st, 0);
}

// One bus: arm_1 (id 1) and arm_2 driven by two motors (ids 2, 3), plus the IMU; 250 Hz keeps
// the worst-case load at 30.5 %.
hcan::CanBackendConfig OneBusConfig(const std::string& iface) {
  hcan::CanBackendConfig c;
  c.map.models = hcan::DefaultMotorModels();
  c.map.buses.push_back(hcan::BusConfig{iface, 1000000, 0x000});
  c.map.motors.push_back(hcan::MotorConfig{hal::ArmJoint(0), 0, 1, 3, 1.0, 0.0});
  c.map.motors.push_back(hcan::MotorConfig{hal::ArmJoint(1), 0, 2, 3, 1.0, 0.0});
  c.map.motors.push_back(hcan::MotorConfig{hal::ArmJoint(1), 0, 3, 3, -1.0, 0.0});
  c.map.imu = hcan::ImuConfig{true, 0, 0x050, 0x051};
  c.map.control_rate_hz = 250.0;
  c.collect_margin_ns = 50'000'000;  // software-emulated VM: protocol, not timing
  c.kp_ramp_ticks = 20;
  c.handshake_timeout_ns = 5'000'000'000;
  return c;
}

// The emulator core on its own thread with its own SocketCAN sockets (a real second peer on
// the bus). Fault switches are atomics copied into the core before every pump.
class EmulatorThread {
 public:
  explicit EmulatorThread(const hcan::BusMap& map) {
    std::vector<hcan::CanTransport*> raw;
    for (std::size_t b = 0; b < map.buses.size(); ++b) {
      std::vector<std::uint32_t> ids;
      for (const hcan::MotorConfig& m : map.motors) {
        if (m.bus == static_cast<int>(b)) ids.push_back(m.can_id);
      }
      if (map.imu.enabled && map.imu.bus == static_cast<int>(b)) ids.push_back(map.imu.request_id);
      std::string err;
      auto t = hcan::OpenSocketCan(map.buses[b].interface, ids.data(), static_cast<int>(ids.size()), 0, &err);
      EXPECT_NE(t, nullptr) << err;
      raw.push_back(t.get());
      owned_.push_back(std::move(t));
    }
    sim_hal::EmulatorConfig ec;
    ec.map = map;
    ec.watchdog_ns = 1'000'000'000;  // the VM's scheduling gaps exceed the drivers' 25 ms
    emu_ = std::make_unique<sim_hal::MotorEmulator>(ec, raw.data(), static_cast<int>(raw.size()));
    thread_ = std::thread([this] { Loop(); });
  }
  ~EmulatorThread() {
    stop_ = true;
    thread_.join();
  }
  std::atomic<bool> silent{false};
  std::atomic<int> drop_permille{0};
  std::atomic<std::int64_t> delay_ns{0};
  std::atomic<int> bus_off_request{-1};  // bus index; consumed by the thread
  // Let the thread see a switch before the next tick.
  static void Settle() { std::this_thread::sleep_for(std::chrono::milliseconds(20)); }

 private:
  void Loop() {
    hcan::MonotonicCanClock clock;
    while (!stop_) {
      const std::int64_t now = clock.NowNs();
      emu_->faults().silent = silent.load();
      emu_->faults().drop_fraction = drop_permille.load() / 1000.0;
      emu_->faults().delay_ns = delay_ns.load();
      const int b = bus_off_request.exchange(-1);
      if (b >= 0) emu_->InjectBusOff(b, now, 10'000'000);
      (void)emu_->Pump(now);
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
  }
  std::vector<std::unique_ptr<hcan::FdCanTransport>> owned_;
  std::unique_ptr<sim_hal::MotorEmulator> emu_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
};

RobotCommand Hold(double q, double kp, double kd) {
  RobotCommand c;
  for (JointCommand& j : c.joints) j = JointCommand{q, 0.0, kp, kd, 0.0};
  return c;
}

void PrintMetric(const char* name, std::vector<double> v) {
  if (v.empty()) return;
  std::sort(v.begin(), v.end());
  std::printf("[vcan-metric] %s median_us=%.1f p99_us=%.1f max_us=%.1f n=%zu\n", name, v[v.size() / 2] / 1e3,
              v[std::min(v.size() - 1, v.size() * 99 / 100)] / 1e3, v.back() / 1e3, v.size());
}

TEST(CanVcan, BackendAgainstEmulatorHandshake1000TicksStop) {
  const std::string why = Unavailable(1);
  if (!why.empty()) GTEST_SKIP() << why;
  const hcan::CanBackendConfig cfg = OneBusConfig(Interfaces()[0]);
  EmulatorThread emu(cfg.map);
  hcan::MonotonicCanClock clock;
  std::string err;
  std::unique_ptr<hcan::CanRobotHal> hal = hcan::CanRobotHal::OpenSocketCan(cfg, &clock, &err);
  ASSERT_NE(hal, nullptr) << err;
  ASSERT_EQ(hal->Activate(), HalStatus::kOk);
  const RobotCommand cmd = Hold(0.25, 30.0, 1.0);
  int ok = 0;
  std::vector<double> tick_ns, rtt_ns;
  for (int i = 0; i < 1000; ++i) {
    if (hal->Write(cmd) == HalStatus::kOk) ++ok;
    tick_ns.push_back(static_cast<double>(hal->counters().last_tick_ns));
    if (hal->counters().last_rtt_kernel_ns > 0) rtt_ns.push_back(static_cast<double>(hal->counters().last_rtt_kernel_ns));
  }
  EXPECT_GE(ok, 990);  // a reply later than the 50 ms margin is a VM hiccup, not a protocol error
  EXPECT_EQ(hal->lifecycle(), Lifecycle::kActive);
  const hcan::CanCounters& c = hal->counters();
  // Replies that a VM hiccup delayed past their tick's deadline (the same allowance as `ok`)
  // arrive in the next tick's window and count as duplicates there: a few are a hiccup, a
  // protocol error would duplicate on every tick.
  EXPECT_LE(c.bus[0].rx_duplicate, 30u);
  EXPECT_EQ(c.bus[0].rx_unknown_id, 0u);
  EXPECT_EQ(c.bus[0].tx_enobufs, 0u);
  for (int m = 0; m < 3; ++m) EXPECT_GE(c.motor[static_cast<std::size_t>(m)].replies, 990u) << m;
  RobotState s;
  (void)hal->Read(&s);
  EXPECT_NEAR(s.joints[static_cast<std::size_t>(hal::ArmJoint(0))].q, 0.25, 0.02);
  EXPECT_NEAR(s.joints[static_cast<std::size_t>(hal::ArmJoint(1))].q, 0.25, 0.02);
  EXPECT_TRUE(s.imu.valid);
  EXPECT_NEAR(s.imu.accel[2], 9.81, 5e-3);
  EXPECT_GT(c.imu_samples, 990u);
  ASSERT_EQ(hal->Deactivate(), HalStatus::kOk);
  PrintMetric("can_vcan_tick", tick_ns);
  PrintMetric("can_vcan_rtt_kernel", rtt_ns);
}

// Parses one `candump -L` line: "(1.000000) vcan0 001#7FFF7FF0000007FF".
bool ParseCandump(const std::string& line, std::uint32_t* id, std::vector<std::uint8_t>* data) {
  const std::size_t sp = line.rfind(' ');
  if (sp == std::string::npos) return false;
  const std::string f = line.substr(sp + 1);
  const std::size_t hash = f.find('#');
  if (hash == std::string::npos) return false;
  *id = static_cast<std::uint32_t>(std::stoul(f.substr(0, hash), nullptr, 16));
  data->clear();
  const std::string hex = f.substr(hash + 1);
  if (!hex.empty() && hex[0] == 'R') return true;
  for (std::size_t i = 0; i + 1 < hex.size(); i += 2) {
    data->push_back(static_cast<std::uint8_t>(std::stoul(hex.substr(i, 2), nullptr, 16)));
  }
  return true;
}

TEST(CanVcan, CandumpSeesTheCommandsBitForBit) {
  const std::string why = Unavailable(1);
  if (!why.empty()) GTEST_SKIP() << why;
  if (!OnPath("candump")) GTEST_SKIP() << "candump (can-utils) not on PATH";
  const std::string iface = Interfaces()[0];
  const hcan::CanBackendConfig cfg = OneBusConfig(iface);
  char tmpl[] = "/tmp/aclm_candump_XXXXXX";
  const int fd = mkstemp(tmpl);
  ASSERT_GE(fd, 0);
  close(fd);
  const pid_t dump = Spawn({"candump", "-L", iface}, tmpl);
  ASSERT_GT(dump, 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));  // candump has no ready signal
  std::vector<std::vector<std::vector<std::uint8_t>>> expected(3);  // [motor][tick] bytes
  std::vector<std::vector<JointCommand>> commanded(3);
  // The kp/τ ramp factor each command frame was encoded with: the backend's between ticks
  // (SendAll uses it; Finish advances it, or restarts it when a motor re-enters motor mode
  // after a VM hiccup). Seen in CI: the first Write re-entered (a special frame, skipped), so
  // the kept frames were one ramp tick ahead of their index.
  std::vector<std::vector<double>> ramp_at(3);
  {
    EmulatorThread emu(cfg.map);
    hcan::MonotonicCanClock clock;
    std::string err;
    auto hal = hcan::CanRobotHal::OpenSocketCan(cfg, &clock, &err);
    ASSERT_NE(hal, nullptr) << err;
    ASSERT_EQ(hal->Activate(), HalStatus::kOk);
    for (int t = 0; t < 40; ++t) {
      RobotCommand cmd = Hold(0.01 * t - 0.2, 2.0 * t, 0.05 * t);
      for (JointCommand& j : cmd.joints) j.tau_ff = 0.1 * t - 1.0;
      std::array<double, 3> ramp_before{};
      for (int m = 0; m < 3; ++m) ramp_before[static_cast<std::size_t>(m)] = hal->ramp(cfg.map.motors[static_cast<std::size_t>(m)].joint);
      (void)hal->Write(cmd);
      for (int m = 0; m < 3; ++m) {
        const can_frame& f = hal->last_sent(m);
        // A VM hiccup longer than the drivers' watchdog makes the backend re-enter motor mode
        // (a special frame, skipped on the candump side too): compare the command frames only.
        hcan::SpecialFrame special;
        if (hcan::DefaultMitCodec().IsSpecial(f.data, f.can_dlc, &special)) continue;
        expected[static_cast<std::size_t>(m)].emplace_back(f.data, f.data + f.can_dlc);
        commanded[static_cast<std::size_t>(m)].push_back(cmd.joints[static_cast<std::size_t>(cfg.map.motors[static_cast<std::size_t>(m)].joint)]);
        ramp_at[static_cast<std::size_t>(m)].push_back(ramp_before[static_cast<std::size_t>(m)]);
      }
    }
    ASSERT_EQ(hal->Deactivate(), HalStatus::kOk);
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  Stop(dump);
  std::ifstream in(tmpl);
  std::string line;
  std::vector<std::vector<std::vector<std::uint8_t>>> seen(3);
  int enters = 0, exits = 0;
  while (std::getline(in, line)) {
    std::uint32_t id;
    std::vector<std::uint8_t> d;
    if (!ParseCandump(line, &id, &d) || id < 1 || id > 3) continue;
    hcan::SpecialFrame which;
    if (hcan::DefaultMitCodec().IsSpecial(d.data(), static_cast<std::uint8_t>(d.size()), &which)) {
      enters += which == hcan::SpecialFrame::kEnterMotorMode;
      exits += which == hcan::SpecialFrame::kExitMotorMode;
      EXPECT_NE(which, hcan::SpecialFrame::kSetZero);
      continue;
    }
    seen[id - 1].push_back(d);
  }
  std::remove(tmpl);
  EXPECT_GE(enters, 3);
  EXPECT_EQ(exits, 3);
  const hcan::MotorRange r = cfg.map.models[3].range;
  for (int m = 0; m < 3; ++m) {
    const auto& s = seen[static_cast<std::size_t>(m)];
    const auto& e = expected[static_cast<std::size_t>(m)];
    ASSERT_GE(s.size(), e.size()) << "motor " << m;
    // The handshake may include zero-gain polls before the commands: compare the tail.
    const std::size_t off = s.size() - e.size();
    for (std::size_t t = 0; t < e.size(); ++t) {
      ASSERT_EQ(s[off + t], e[t]) << "motor " << m << " tick " << t;
      JointCommand d;
      ASSERT_EQ(hcan::DefaultMitCodec().DecodeCommand(r, s[off + t].data(), 8, &d), hcan::CodecStatus::kOk);
      const hcan::MotorConfig& mc = cfg.map.motors[static_cast<std::size_t>(m)];
      const JointCommand& c = commanded[static_cast<std::size_t>(m)][t];
      const double share = m == 0 ? 1.0 : 0.5;
      const double a = ramp_at[static_cast<std::size_t>(m)][t];
      // The ramp itself: from 0 in steps of 1/kp_ramp_ticks per command tick up to 1, or back
      // to the ramp's start at a re-entry into motor mode (0, or one or two steps on when the
      // re-entry's special frame, skipped here, took a tick: seen in CI's loaded VM).
      const double q = 1.0 / cfg.kp_ramp_ticks;
      if (t == 0) {
        EXPECT_LE(a, 2.0 * q + 1e-12) << m;
      } else {
        const double step = a - ramp_at[static_cast<std::size_t>(m)][t - 1];
        const bool up = std::abs(step - q) < 1e-12 || std::abs(step - 2 * q) < 1e-12;
        const bool restart = step < 0.0 && a <= 2.0 * q + 1e-12;
        EXPECT_TRUE(a == 0.0 || a == 1.0 || up || restart) << m << " " << t << " a " << a << " step " << step;
      }
      EXPECT_NEAR(d.kp, a * c.kp * share, hcan::Lsb(r.kp_min, r.kp_max, 12) + 1e-9) << m << " " << t;
      EXPECT_NEAR(d.kd, c.kd * share, hcan::Lsb(r.kd_min, r.kd_max, 12) + 1e-9) << m << " " << t;
      EXPECT_NEAR(d.tau_ff, mc.direction * a * c.tau_ff * share, hcan::Lsb(r.t_min, r.t_max, 12) + 1e-9) << m << " " << t;
      if (a >= 1.0) {
        EXPECT_NEAR(d.q_des, mc.direction * c.q_des, hcan::Lsb(r.p_min, r.p_max, 16) + 1e-9) << m << " " << t;
      }
    }
  }
}

TEST(CanVcan, CansendMalformedAndErrorFrames) {
  const std::string why = Unavailable(1);
  if (!why.empty()) GTEST_SKIP() << why;
  if (!OnPath("cansend")) GTEST_SKIP() << "cansend (can-utils) not on PATH";
  const std::string iface = Interfaces()[0];
  const hcan::CanBackendConfig cfg = OneBusConfig(iface);
  EmulatorThread emu(cfg.map);
  hcan::MonotonicCanClock clock;
  std::string err;
  auto hal = hcan::CanRobotHal::OpenSocketCan(cfg, &clock, &err);
  ASSERT_NE(hal, nullptr) << err;
  ASSERT_EQ(hal->Activate(), HalStatus::kOk);
  const RobotCommand cmd = Hold(0.0, 10.0, 1.0);
  for (int i = 0; i < 10; ++i) ASSERT_EQ(hal->Write(cmd), HalStatus::kOk);
  ASSERT_EQ(RunProgram({"cansend", iface, "000#0102"}), 0);          // reply id, wrong length
  ASSERT_EQ(RunProgram({"cansend", iface, "000#EE0000000000"}), 0);  // a motor id nobody has
  ASSERT_EQ(RunProgram({"cansend", iface, "051#0102030405"}), 0);    // IMU id, wrong length
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  for (int i = 0; i < 5; ++i) (void)hal->Write(cmd);
  const hcan::CanBusCounters& bc = hal->counters().bus[0];
  EXPECT_GE(bc.rx_wrong_length, 2u);
  EXPECT_GE(bc.rx_unknown_id, 1u);
  EXPECT_EQ(hal->lifecycle(), Lifecycle::kActive);
  // Bus-off error frame (CAN_ERR_FLAG | CAN_ERR_BUSOFF; cansend wants 8 hex digits).
  ASSERT_EQ(RunProgram({"cansend", iface, "20000040#0000000000000000"}), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  (void)hal->Write(cmd);
  EXPECT_EQ(bc.bus_off_events, 1u);
  for (int i = 0; i < 5 && bc.state != hcan::BusState::kOk; ++i) (void)hal->Write(cmd);
  EXPECT_EQ(bc.state, hcan::BusState::kOk);
  EXPECT_EQ(bc.recoveries, 1u);
  EXPECT_EQ(hal->lifecycle(), Lifecycle::kActive);
  std::printf("[vcan-metric] cansend wrong_length=%llu unknown_id=%llu error_frames=%llu\n",
              static_cast<unsigned long long>(bc.rx_wrong_length), static_cast<unsigned long long>(bc.rx_unknown_id),
              static_cast<unsigned long long>(bc.error_frames));
  ASSERT_EQ(hal->Deactivate(), HalStatus::kOk);
}

TEST(CanVcan, EmulatorFaultsStaleDampingRecovery) {
  const std::string why = Unavailable(1);
  if (!why.empty()) GTEST_SKIP() << why;
  hcan::CanBackendConfig cfg = OneBusConfig(Interfaces()[0]);
  cfg.collect_margin_ns = 20'000'000;
  EmulatorThread emu(cfg.map);
  hcan::MonotonicCanClock clock;
  std::string err;
  auto hal = hcan::CanRobotHal::OpenSocketCan(cfg, &clock, &err);
  ASSERT_NE(hal, nullptr) << err;
  ASSERT_EQ(hal->Activate(), HalStatus::kOk);
  const RobotCommand cmd = Hold(0.0, 10.0, 1.0);
  for (int i = 0; i < 10; ++i) ASSERT_EQ(hal->Write(cmd), HalStatus::kOk);
  // Silent for 3 ticks: stale, then fine again.
  emu.silent = true;
  EmulatorThread::Settle();
  (void)hal->Write(cmd);
  EXPECT_EQ(hal->Write(cmd), HalStatus::kStale);
  EXPECT_EQ(hal->Write(cmd), HalStatus::kStale);
  emu.silent = false;
  EmulatorThread::Settle();
  (void)hal->Write(cmd);  // may still collect a late reply
  EXPECT_EQ(hal->Write(cmd), HalStatus::kOk);
  EXPECT_EQ(hal->lifecycle(), Lifecycle::kActive);
  // Delayed beyond the deadline: late, stale.
  emu.delay_ns = 40'000'000;
  EmulatorThread::Settle();
  for (int i = 0; i < 3; ++i) (void)hal->Write(cmd);
  EXPECT_GT(hal->counters().bus[0].rx_late + hal->counters().bus[0].deadline_misses, 0u);
  emu.delay_ns = 0;
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  for (int i = 0; i < 3; ++i) (void)hal->Write(cmd);
  EXPECT_EQ(hal->Write(cmd), HalStatus::kOk);
  // Silent for more than 10 ticks: damping, latched.
  emu.silent = true;
  EmulatorThread::Settle();
  for (int i = 0; i < 12; ++i) (void)hal->Write(cmd);
  EXPECT_EQ(hal->lifecycle(), Lifecycle::kFault);
  emu.silent = false;
  EmulatorThread::Settle();
  EXPECT_EQ(hal->Write(cmd), HalStatus::kFault);
  ASSERT_EQ(hal->ResetFault(), HalStatus::kOk);
  ASSERT_EQ(hal->Activate(), HalStatus::kOk);
  EXPECT_EQ(hal->Write(cmd), HalStatus::kOk);
  // Loss above 10 %: damping.
  emu.drop_permille = 400;
  EmulatorThread::Settle();
  for (int i = 0; i < 300 && hal->lifecycle() == Lifecycle::kActive; ++i) (void)hal->Write(cmd);
  EXPECT_EQ(hal->lifecycle(), Lifecycle::kFault);
  emu.drop_permille = 0;
  ASSERT_EQ(hal->ResetFault(), HalStatus::kOk);
  EmulatorThread::Settle();
  ASSERT_EQ(hal->Activate(), HalStatus::kOk);
  // Bus-off from the emulator's side: stale, fresh handshake, recovered.
  emu.bus_off_request = 0;
  EmulatorThread::Settle();
  (void)hal->Write(cmd);
  EXPECT_EQ(hal->counters().bus[0].bus_off_events, 1u);
  for (int i = 0; i < 8 && hal->counters().bus[0].state != hcan::BusState::kOk; ++i) (void)hal->Write(cmd);
  EXPECT_EQ(hal->counters().bus[0].recoveries, 1u);
  ASSERT_EQ(hal->Deactivate(), HalStatus::kOk);
}

TEST(CanVcan, FullRobotAgainstTheEmulatorProcess) {
  const std::string why = Unavailable(7);
  if (!why.empty()) GTEST_SKIP() << why;
  const char* emu_path = std::getenv("ACLM_MOTOR_EMULATOR");
  const char* cfg_path = std::getenv("ACLM_CAN_CONFIG");
  if (emu_path == nullptr || cfg_path == nullptr) GTEST_SKIP() << "set ACLM_MOTOR_EMULATOR and ACLM_CAN_CONFIG";
  const std::vector<std::string> ifs = Interfaces();
  std::string list;
  for (int b = 0; b < 7; ++b) list += (b ? "," : "") + ifs[static_cast<std::size_t>(b)];
  hcan::CanBackendConfig cfg;
  cfg.map = hcan::DefaultB1Z1BusMap("unused");
  for (int b = 0; b < 7; ++b) cfg.map.buses[static_cast<std::size_t>(b)].interface = ifs[static_cast<std::size_t>(b)];
  cfg.collect_margin_ns = 50'000'000;
  cfg.kp_ramp_ticks = 50;
  cfg.handshake_timeout_ns = 10'000'000'000;
  char tmpl[] = "/tmp/aclm_emulator_XXXXXX";
  const int fd = mkstemp(tmpl);
  ASSERT_GE(fd, 0);
  close(fd);
  const pid_t pid = Spawn({emu_path, "--bus", list, "--robot", cfg_path, "--watchdog-ms", "1000"}, tmpl);
  ASSERT_GT(pid, 0);
  // Wait for its "ready" line.
  bool ready = false;
  for (int i = 0; i < 200 && !ready; ++i) {
    std::ifstream in(tmpl);
    std::string l;
    ready = std::getline(in, l) && l.find("ready") != std::string::npos;
    if (!ready) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_TRUE(ready) << "aclm-motor-emulator did not report ready";
  hcan::MonotonicCanClock clock;
  std::string err;
  auto hal = hcan::CanRobotHal::OpenSocketCan(cfg, &clock, &err);
  ASSERT_NE(hal, nullptr) << err;
  ASSERT_EQ(hal->Activate(), HalStatus::kOk);
  int ok = 0;
  std::vector<double> tick_ns;
  const RobotCommand cmd = Hold(0.2, 30.0, 1.0);
  for (int i = 0; i < 1000; ++i) {
    ok += hal->Write(cmd) == HalStatus::kOk ? 1 : 0;
    tick_ns.push_back(static_cast<double>(hal->counters().last_tick_ns));
  }
  EXPECT_GE(ok, 990);
  RobotState s;
  (void)hal->Read(&s);
  for (int j = 0; j < hal::kJoints; ++j) EXPECT_NEAR(s.joints[static_cast<std::size_t>(j)].q, 0.2, 0.02) << j;
  ASSERT_EQ(hal->Deactivate(), HalStatus::kOk);
  Stop(pid);
  std::remove(tmpl);
  PrintMetric("can_vcan_full_robot_tick", tick_ns);
}

}  // namespace
}  // namespace aclm::testing
