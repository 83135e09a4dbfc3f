// aclm bench can: the SocketCAN backend's per-tick cost (docs/can.md "Benchmark").
//
//   aclm bench can [--json FILE] [--ticks N] [--vcan IFACES]
//
// One B1 + Z1 (the default 7-bus map, 20 motors + IMU) against the motor-driver emulator core
// running on a second thread. Rows, unit µs, per tick: can_send (encode + write every
// command), can_collect (epoll until every reply or the bus deadlines), can_tick (drain +
// send + collect). Transport tag: "socketpair" (AF_UNIX seqpacket, always) and "vcan" (real
// SocketCAN, when the kernel has AF_CAN and the interfaces exist).
#include <net/if.h>
#include <poll.h>
#include <sys/epoll.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "aclm/firmware/core/bench_report.h"
#include "aclm/firmware/config/can_config.h"
#include "aclm/firmware/cli/command_registry.h"
#include "aclm/hal/can/can_backend.h"
#include "aclm/sim_hal/motor_emulator.h"

namespace {

namespace hcan = ::aclm::hal::can;
using aclm::firmware::BenchReport;
using aclm::firmware::BenchResult;

struct Options {
  std::string json;
  int ticks = 5000;
  std::string vcan = "vcan0,vcan1,vcan2,vcan3,vcan4,vcan5,vcan6";
};

// The emulator core on its own thread, waiting on its transports with epoll.
class EmulatorThread {
 public:
  EmulatorThread(const hcan::BusMap& map, std::vector<hcan::CanTransport*> far) : far_(std::move(far)) {
    aclm::sim_hal::EmulatorConfig ec;
    ec.map = map;
    emu_ = std::make_unique<aclm::sim_hal::MotorEmulator>(ec, far_.data(), static_cast<int>(far_.size()));
    ep_ = epoll_create1(EPOLL_CLOEXEC);
    for (std::size_t b = 0; b < far_.size(); ++b) {
      epoll_event ev{};
      ev.events = EPOLLIN;
      ev.data.u32 = static_cast<std::uint32_t>(b);
      (void)epoll_ctl(ep_, EPOLL_CTL_ADD, far_[b]->fd(), &ev);
    }
    thread_ = std::thread([this] {
      hcan::MonotonicCanClock clock;
      while (!stop_.load(std::memory_order_relaxed)) {
        (void)emu_->Pump(clock.NowNs());
        epoll_event ev[hcan::kMaxBuses];
        (void)epoll_wait(ep_, ev, hcan::kMaxBuses, 1);
      }
    });
  }
  ~EmulatorThread() {
    stop_ = true;
    thread_.join();
    close(ep_);
  }

 private:
  std::vector<hcan::CanTransport*> far_;
  std::unique_ptr<aclm::sim_hal::MotorEmulator> emu_;
  int ep_ = -1;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

hcan::CanBackendConfig BenchConfig(const std::string& prefix) {
  hcan::CanBackendConfig c;
  c.map = hcan::DefaultB1Z1BusMap(prefix);
  c.kp_ramp_ticks = 0;
  // The emulator thread shares the machine's cores: a generous margin keeps a late wake-up
  // from turning into the fault ladder, so the rows measure the backend, not damping ticks.
  c.collect_margin_ns = 5'000'000;
  return c;
}

// Runs `ticks` ticks and appends the three rows. False (with a message) if the backend
// could not start.
bool Measure(hcan::CanRobotHal& hal, int ticks, const char* transport, BenchReport* report) {
  if (hal.Activate() != aclm::hal::HalStatus::kOk) {
    std::fprintf(stderr, "aclm bench can (%s): handshake failed\n", transport);
    return false;
  }
  aclm::hal::RobotCommand cmd;
  for (aclm::hal::JointCommand& j : cmd.joints) j = aclm::hal::JointCommand{0.1, 0.0, 20.0, 1.0, 0.5};
  std::vector<double> send, collect, tick;
  send.reserve(static_cast<std::size_t>(ticks));
  collect.reserve(static_cast<std::size_t>(ticks));
  tick.reserve(static_cast<std::size_t>(ticks));
  int ok = 0;
  for (int i = 0; i < ticks; ++i) {
    ok += hal.Write(cmd) == aclm::hal::HalStatus::kOk ? 1 : 0;
    send.push_back(static_cast<double>(hal.counters().last_send_ns) * 1e-3);
    collect.push_back(static_cast<double>(hal.counters().last_collect_ns) * 1e-3);
    tick.push_back(static_cast<double>(hal.counters().last_tick_ns) * 1e-3);
  }
  (void)hal.Deactivate();
  const char* names[3] = {"can_send", "can_collect", "can_tick"};
  std::vector<double>* rows[3] = {&send, &collect, &tick};
  for (int r = 0; r < 3; ++r) {
    BenchResult res;
    res.name = names[r];
    res.unit = "us";
    res.stats = aclm::firmware::Summarize(*rows[r]);
    res.tags["transport"] = transport;
    res.tags["robots"] = "1";
    res.numbers["motors"] = static_cast<double>(hal.motor_count());
    res.numbers["buses"] = static_cast<double>(hal.bus_count());
    res.numbers["ok_ticks_fraction"] = static_cast<double>(ok) / ticks;
    report->Add(std::move(res));
  }
  return true;
}

int RunBenchCan(const Options& o) {
  if (!aclm::firmware::RequireReleaseBuild("can")) return 2;
  aclm::firmware::BenchMeta meta;
  meta.robots = 1;
  meta.threads = 2;
  meta.dt = 0.002;
  meta.clock = "wall";
  meta.extra["ticks"] = std::to_string(o.ticks);
  BenchReport report(meta);
  {
    const hcan::CanBackendConfig cfg = BenchConfig("sp");
    std::vector<std::unique_ptr<hcan::FdCanTransport>> near, far;
    std::vector<hcan::CanTransport*> n, f;
    for (std::size_t b = 0; b < cfg.map.buses.size(); ++b) {
      std::unique_ptr<hcan::FdCanTransport> a, c;
      std::string err;
      if (!hcan::MakeSeqpacketPair(&a, &c, &err)) {
        std::fprintf(stderr, "aclm bench can: %s\n", err.c_str());
        return 1;
      }
      n.push_back(a.get());
      f.push_back(c.get());
      near.push_back(std::move(a));
      far.push_back(std::move(c));
    }
    EmulatorThread emu(cfg.map, f);
    hcan::MonotonicCanClock clock;
    hcan::CanRobotHal hal(cfg, n.data(), static_cast<int>(n.size()), &clock);
    if (!Measure(hal, o.ticks, "socketpair", &report)) return 1;
  }
  std::string why;
  std::vector<std::string> ifs;
  try {
    ifs = aclm::firmware::SplitInterfaceList(o.vcan);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "aclm bench can: %s\n", e.what());
    return 1;
  }
  bool have_vcan = hcan::SocketCanAvailable(&why) && ifs.size() == 7;
  for (const std::string& i : ifs) have_vcan = have_vcan && if_nametoindex(i.c_str()) != 0;
  if (have_vcan) {
    hcan::CanBackendConfig cfg = BenchConfig("vcan");
    for (std::size_t b = 0; b < 7; ++b) cfg.map.buses[b].interface = ifs[b];
    std::vector<std::unique_ptr<hcan::FdCanTransport>> owned;
    std::vector<hcan::CanTransport*> f;
    for (std::size_t b = 0; b < cfg.map.buses.size(); ++b) {
      std::vector<std::uint32_t> ids;
      for (const hcan::MotorConfig& m : cfg.map.motors) {
        if (m.bus == static_cast<int>(b)) ids.push_back(m.can_id);
      }
      if (cfg.map.imu.bus == static_cast<int>(b)) ids.push_back(cfg.map.imu.request_id);
      std::string err;
      auto t = hcan::OpenSocketCan(cfg.map.buses[b].interface, ids.data(), static_cast<int>(ids.size()), 0, &err);
      if (t == nullptr) {
        std::fprintf(stderr, "aclm bench can: %s\n", err.c_str());
        return 1;
      }
      f.push_back(t.get());
      owned.push_back(std::move(t));
    }
    EmulatorThread emu(cfg.map, f);
    hcan::MonotonicCanClock clock;
    std::string err;
    auto hal = hcan::CanRobotHal::OpenSocketCan(cfg, &clock, &err);
    if (hal == nullptr) {
      std::fprintf(stderr, "aclm bench can: %s\n", err.c_str());
      return 1;
    }
    if (!Measure(*hal, o.ticks, "vcan", &report)) return 1;
  } else {
    std::printf("aclm bench can: vcan rows skipped (%s)\n",
                why.empty() ? "the interfaces given with --vcan do not exist" : why.c_str());
  }
  report.PrintTable();
  if (!o.json.empty()) report.WriteJson(o.json);
  return 0;
}

aclm::firmware::RunFn SetupBenchCan(CLI::App& cmd) {
  auto opts = std::make_shared<Options>();
  cmd.add_option("--json", opts->json, "write results to FILE");
  cmd.add_option("--ticks", opts->ticks, "ticks per transport")->capture_default_str()->check(CLI::Range(10, 10000000));
  cmd.add_option("--vcan", opts->vcan, "the 7 interfaces of the vcan rows, comma separated")->capture_default_str();
  return [opts] { return RunBenchCan(*opts); };
}

ACLM_REGISTER_COMMAND("bench", "can", "Per-tick cost of the SocketCAN backend (socketpair and vcan)", SetupBenchCan);

}  // namespace
