// aclm-motor-emulator: answers on (v)CAN interfaces as the MIT-Cheetah motor drivers and the
// project's CAN IMU of one robot would (docs/can.md "Emulator").
//
//   aclm-motor-emulator --bus vcan0,vcan1,vcan2,vcan3,vcan4,vcan5,vcan6 --robot b1-z1
//                       [--drop 0.05] [--delay-us 300] [--garbage-every 50]
//                       [--bus-off-at-ms 2000 --bus-off-bus 0 --bus-off-ms 100]
//                       [--silent-after-ms 3000 --silent-for-ms 50 --silent-bus 2]
//                       [--silent-after-frames 20000 --silent-for-frames 400 --silent-bus 2]
//                       [--dual-skew 0.05] [--seed 1] [--duration-s 10] [--watchdog-ms 25]
//                       [--q0 a,b,...] [--position-servo] [--stiction 0.5] [--accept-timeout-s 120]
//   --bus unix:NAME,... instead of interfaces: AF_UNIX buses (hal/can/transport.h), for hosts
//   without AF_CAN; every one listens, "ready" is printed, then each waits for aclm to connect.
//
// Prints "aclm-motor-emulator: ready ..." on stdout once every socket is bound, runs until
// SIGTERM/SIGINT or --duration-s, then prints its counters on stderr.
#include <poll.h>
#include <sys/epoll.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "aclm/base/install_dirs.h"
#include "aclm/firmware/config/can_config.h"
#include "aclm/firmware/config/toml_reader.h"
#include "aclm/hal/can/shutdown_signal.h"
#include "aclm/sim_hal/motor_emulator.h"

namespace {

namespace hcan = ::aclm::hal::can;

struct Options {
  std::string buses;
  std::string robot = "b1-z1";
  double drop = 0.0;
  double delay_us = 0.0;
  int garbage_every = 0;
  double bus_off_at_ms = -1.0;
  int bus_off_bus = 0;
  double bus_off_ms = 100.0;
  double silent_after_ms = -1.0;
  double silent_for_ms = -1.0;  // < 0: for ever
  int silent_bus = -1;
  // The same silence counted in frames received (every bus, IMU requests too), not wall time: a
  // fault that comes at the same point of the controller's run however slowly it runs (a
  // lockstep run in an emulated VM; tests/vcan/scripts/run_can_reset.sh).
  long long silent_after_frames = -1;
  long long silent_for_frames = -1;  // < 0: for ever
  double dual_skew = 0.0;
  std::uint64_t seed = 1;
  double duration_s = 0.0;
  double accept_timeout_s = 120.0;  // unix buses: how long each waits for aclm to connect
  double watchdog_ms = 25.0;
  std::string q0;               // 19 initial joint angles, rad, in hal::kJointNames order
  bool position_servo = false;  // ideal position servo (EmulatorConfig::position_servo)
  double stiction = 0.0;        // N·m per joint (EmulatedJoint::stiction)
};

// "a,b,c" → 19 finite numbers (hal::kJoints), or a ConfigError naming the item.
std::array<double, aclm::hal::kJoints> ParseQ0(const std::string& list) {
  std::array<double, aclm::hal::kJoints> q{};
  std::size_t pos = 0;
  for (int j = 0; j < aclm::hal::kJoints; ++j) {
    const std::size_t comma = list.find(',', pos);
    const std::string item = list.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    if (item.empty() || end == nullptr || *end != '\0' || !std::isfinite(v)) {
      throw aclm::firmware::ConfigError("--q0: item " + std::to_string(j + 1) + " ('" + item +
                                        "') is not a finite number (expected " +
                                        std::to_string(aclm::hal::kJoints) + " joint angles in rad)");
    }
    q[static_cast<std::size_t>(j)] = v;
    if (comma == std::string::npos) {
      if (j + 1 != aclm::hal::kJoints) {
        throw aclm::firmware::ConfigError("--q0: " + std::to_string(j + 1) + " values, expected " +
                                          std::to_string(aclm::hal::kJoints));
      }
      return q;
    }
    pos = comma + 1;
  }
  throw aclm::firmware::ConfigError("--q0: more than " + std::to_string(aclm::hal::kJoints) + " values");
}

// A path, or a name looked up as can/<name>.toml on aclm's configuration search path (next
// to the binary, the site's directory, the shipped tree: aclm/base/install_dirs.h).
std::string ResolveRobot(const std::string& robot) {
  namespace fs = std::filesystem;
  if (fs::exists(robot)) return robot;
  const aclm::base::InstallDirs dirs = aclm::base::InstallDirsForThisProcess();
  const std::string found = aclm::base::FindDataFile(dirs, "config", "can/" + robot + ".toml");
  if (!found.empty()) return found;
  std::string searched;
  for (const std::string& d : aclm::base::DataDirs(dirs, "config")) searched += " " + d + "/can";
  throw aclm::firmware::ConfigError("--robot '" + robot + "': no such file, and no " + robot +
                                    ".toml in" + searched);
}

std::int64_t MonoNs() {
  hcan::MonotonicCanClock c;
  return c.NowNs();
}

int Run(const Options& o) {
  hcan::CanBackendConfig cfg = aclm::firmware::LoadCanConfig(ResolveRobot(o.robot));
  aclm::firmware::OverrideCanInterfaces(&cfg.map, aclm::firmware::SplitInterfaceList(o.buses));
  if (o.bus_off_bus < 0 || o.bus_off_bus >= static_cast<int>(cfg.map.buses.size())) {
    throw aclm::firmware::ConfigError("--bus-off-bus: allowed 0.." + std::to_string(cfg.map.buses.size() - 1));
  }
  std::vector<std::unique_ptr<hcan::FdCanTransport>> owned;
  std::vector<hcan::CanTransport*> raw;
  // Unix buses (hal/can/transport.h): all of them listen first, then "ready", then each
  // waits for aclm to connect (it opens its buses in order, at its start-up).
  bool unix_buses = false;
  for (const hcan::BusConfig& bc : cfg.map.buses) unix_buses = unix_buses || hcan::IsUnixCanName(bc.interface);
  if (unix_buses) {
    std::vector<std::unique_ptr<hcan::UnixCanListener>> listeners;
    for (const hcan::BusConfig& bc : cfg.map.buses) {
      std::string err;
      if (!hcan::IsUnixCanName(bc.interface)) {
        std::fprintf(stderr, "aclm-motor-emulator: --bus: '%s' beside unix buses (all or none)\n", bc.interface.c_str());
        return 1;
      }
      auto l = hcan::UnixCanListener::Listen(bc.interface, &err);
      if (l == nullptr) {
        std::fprintf(stderr, "aclm-motor-emulator: %s\n", err.c_str());
        return 1;
      }
      listeners.push_back(std::move(l));
    }
    std::printf("aclm-motor-emulator: ready on %s: listening, waiting for aclm to connect\n", o.buses.c_str());
    std::fflush(stdout);
    for (auto& l : listeners) {
      std::string err;
      auto t = l->Accept(o.accept_timeout_s, &err);
      if (t == nullptr) {
        std::fprintf(stderr, "aclm-motor-emulator: %s\n", err.c_str());
        return 1;
      }
      raw.push_back(t.get());
      owned.push_back(std::move(t));
    }
  }
  for (std::size_t b = 0; b < cfg.map.buses.size() && !unix_buses; ++b) {
    std::vector<std::uint32_t> ids;
    for (const hcan::MotorConfig& m : cfg.map.motors) {
      if (m.bus == static_cast<int>(b)) ids.push_back(m.can_id);
    }
    if (cfg.map.imu.enabled && cfg.map.imu.bus == static_cast<int>(b)) ids.push_back(cfg.map.imu.request_id);
    std::string err;
    auto t = hcan::OpenSocketCan(cfg.map.buses[b].interface, ids.data(), static_cast<int>(ids.size()), 0, &err);
    if (t == nullptr) {
      std::fprintf(stderr, "aclm-motor-emulator: %s\n", err.c_str());
      return 1;
    }
    raw.push_back(t.get());
    owned.push_back(std::move(t));
  }
  aclm::sim_hal::EmulatorConfig ecfg;
  ecfg.map = cfg.map;
  ecfg.watchdog_ns = static_cast<std::int64_t>(o.watchdog_ms * 1e6);
  ecfg.faults.drop_fraction = o.drop;
  ecfg.faults.delay_ns = static_cast<std::int64_t>(o.delay_us * 1e3);
  ecfg.faults.garbage_every = o.garbage_every;
  ecfg.faults.dual_skew_rad = o.dual_skew;
  ecfg.faults.seed = o.seed;
  ecfg.faults.silent_bus = o.silent_bus;
  ecfg.position_servo = o.position_servo;
  for (aclm::sim_hal::EmulatedJoint& j : ecfg.joints) j.stiction = o.stiction;
  if (!o.q0.empty()) {
    const std::array<double, aclm::hal::kJoints> q0 = ParseQ0(o.q0);
    for (int j = 0; j < aclm::hal::kJoints; ++j) ecfg.joints[static_cast<std::size_t>(j)].q0 = q0[static_cast<std::size_t>(j)];
  }
  aclm::sim_hal::MotorEmulator emu(ecfg, raw.data(), static_cast<int>(raw.size()));

  const int ep = epoll_create1(EPOLL_CLOEXEC);
  for (std::size_t b = 0; b < raw.size(); ++b) {
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.u32 = static_cast<std::uint32_t>(b);
    if (epoll_ctl(ep, EPOLL_CTL_ADD, raw[b]->fd(), &ev) != 0) {
      std::perror("epoll_ctl");
      return 1;
    }
  }
  hcan::InstallShutdownSignalHandlers();
  std::printf("aclm-motor-emulator: ready on %s (%zu motors, %zu buses%s)\n", o.buses.c_str(),
              cfg.map.motors.size(), cfg.map.buses.size(), cfg.map.imu.enabled ? ", IMU" : "");
  std::fflush(stdout);

  const std::int64_t t0 = MonoNs();
  const std::int64_t end = o.duration_s > 0 ? t0 + static_cast<std::int64_t>(o.duration_s * 1e9)
                                            : std::numeric_limits<std::int64_t>::max();
  const std::int64_t bus_off_at = o.bus_off_at_ms >= 0 ? t0 + static_cast<std::int64_t>(o.bus_off_at_ms * 1e6) : -1;
  const std::int64_t silent_at = o.silent_after_ms >= 0 ? t0 + static_cast<std::int64_t>(o.silent_after_ms * 1e6) : -1;
  const std::int64_t silent_end = (silent_at >= 0 && o.silent_for_ms >= 0)
                                      ? silent_at + static_cast<std::int64_t>(o.silent_for_ms * 1e6)
                                      : std::numeric_limits<std::int64_t>::max();
  bool bus_off_done = false;
  // Unix buses: aclm closing its end is the end of the run (a closed socket stays readable,
  // so the loop would spin on it).
  std::vector<pollfd> peers;
  if (unix_buses) {
    for (hcan::CanTransport* t : raw) peers.push_back(pollfd{t->fd(), POLLIN, 0});
  }
  bool peer_closed = false;
  while (!hcan::ShutdownRequested()) {
    const std::int64_t now = MonoNs();
    if (now >= end) break;
    if (!peers.empty() && poll(peers.data(), static_cast<nfds_t>(peers.size()), 0) > 0) {
      for (const pollfd& p : peers) peer_closed = peer_closed || (p.revents & (POLLHUP | POLLERR)) != 0;
      if (peer_closed) {
        (void)emu.Pump(now);  // what it sent last (the exit frames) is still queued: answered first
        std::fprintf(stderr, "aclm-motor-emulator: aclm closed its end of a unix bus: the run is over\n");
        break;
      }
    }
    if (bus_off_at >= 0 && !bus_off_done && now >= bus_off_at) {
      emu.InjectBusOff(o.bus_off_bus, now, static_cast<std::int64_t>(o.bus_off_ms * 1e6));
      bus_off_done = true;
    }
    bool silent = silent_at >= 0 && now >= silent_at && now < silent_end;
    if (o.silent_after_frames >= 0) {
      const auto frames = static_cast<long long>(emu.counters().rx_frames);
      silent = silent || (frames >= o.silent_after_frames &&
                          (o.silent_for_frames < 0 || frames < o.silent_after_frames + o.silent_for_frames));
    }
    emu.faults().silent = silent;
    const std::int64_t next = emu.Pump(now);
    std::int64_t wait = 1'000'000;  // 1 ms: physics and the fault schedule stay fresh
    if (next - now < wait) wait = next - now > 0 ? next - now : 0;
    pollfd p{ep, POLLIN, 0};
    const timespec ts{0, static_cast<long>(wait)};
    (void)ppoll(&p, 1, &ts, nullptr);
  }
  close(ep);
  std::uint64_t replies = 0, dropped = 0, rx = 0;
  for (int m = 0; m < emu.motor_count(); ++m) {
    replies += emu.motor(m).replies;
    dropped += emu.motor(m).dropped;
    rx += emu.motor(m).rx_frames;
  }
  std::uint64_t commands = 0, enters = 0, exits = 0, zeros = 0, trips = 0, wrong = 0;
  int in_motor_mode = 0;
  for (int m = 0; m < emu.motor_count(); ++m) {
    const aclm::sim_hal::EmulatedMotor& mo = emu.motor(m);
    commands += mo.commands;
    enters += mo.enters;
    exits += mo.exits;
    zeros += mo.zeros;
    trips += mo.watchdog_trips;
    wrong += mo.wrong_length;
    in_motor_mode += mo.motor_mode ? 1 : 0;
  }
  // One line with stable keys (key=value) for scripts: tests/vcan/scripts/run_can_sim.sh.
  std::fprintf(stderr,
               "aclm-motor-emulator: summary motors=%d in_motor_mode=%d commands=%llu enters=%llu exits=%llu "
               "zeros=%llu watchdog_trips=%llu wrong_length=%llu unknown_id=%llu imu_requests=%llu\n",
               emu.motor_count(), in_motor_mode, static_cast<unsigned long long>(commands),
               static_cast<unsigned long long>(enters), static_cast<unsigned long long>(exits),
               static_cast<unsigned long long>(zeros), static_cast<unsigned long long>(trips),
               static_cast<unsigned long long>(wrong),
               static_cast<unsigned long long>(emu.counters().unknown_id),
               static_cast<unsigned long long>(emu.counters().imu_requests));
  std::fprintf(stderr, "aclm-motor-emulator: joint q at the end (rad, joint order):");
  for (int j = 0; j < aclm::hal::kJoints; ++j) std::fprintf(stderr, " %.3f", emu.joint_q(j));
  std::fprintf(stderr, "\n");
  const aclm::sim_hal::EmulatorCounters& c = emu.counters();
  std::fprintf(stderr,
               "aclm-motor-emulator: motor frames %llu, replies %llu, dropped %llu, imu requests %llu, "
               "garbage %llu, error frames %llu, unknown %llu, tx failures %llu\n",
               static_cast<unsigned long long>(rx), static_cast<unsigned long long>(replies),
               static_cast<unsigned long long>(dropped), static_cast<unsigned long long>(c.imu_requests),
               static_cast<unsigned long long>(c.garbage_sent), static_cast<unsigned long long>(c.error_frames_sent),
               static_cast<unsigned long long>(c.unknown_id), static_cast<unsigned long long>(c.tx_failures));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  CLI::App app{"Emulates the MIT-Cheetah motor drivers and the CAN IMU of one robot on (v)CAN"};
  app.add_option("--bus", o.buses, "interfaces in bus-map order, comma separated (vcan0,vcan1,...)")->required();
  app.add_option("--robot", o.robot, "CAN config: a path, or a name under config/can/ next to the binary")
      ->capture_default_str();
  app.add_option("--drop", o.drop, "fraction of replies dropped")->check(CLI::Range(0.0, 1.0));
  app.add_option("--delay-us", o.delay_us, "delay of every reply, µs")->check(CLI::Range(0.0, 1e6));
  app.add_option("--garbage-every", o.garbage_every, "one garbage frame after every N replies per bus (0: off)")
      ->check(CLI::Range(0, 1000000));
  app.add_option("--bus-off-at-ms", o.bus_off_at_ms, "inject a bus-off error frame this long after start");
  app.add_option("--bus-off-bus", o.bus_off_bus, "bus index for --bus-off-at-ms")->capture_default_str();
  app.add_option("--bus-off-ms", o.bus_off_ms, "silence after the bus-off (the restart-ms)")->capture_default_str()
      ->check(CLI::Range(0.0, 60000.0));
  app.add_option("--silent-after-ms", o.silent_after_ms, "stop answering this long after start");
  app.add_option("--silent-for-ms", o.silent_for_ms, "answer again after this long (default: never)");
  app.add_option("--silent-after-frames", o.silent_after_frames,
                 "stop answering once this many frames have arrived (every bus)")
      ->check(CLI::Range(0LL, 1LL << 50));
  app.add_option("--silent-for-frames", o.silent_for_frames,
                 "answer again after this many more frames (default: never)")
      ->check(CLI::Range(1LL, 1LL << 50));
  app.add_option("--silent-bus", o.silent_bus, "only this bus goes silent (default: all)");
  app.add_option("--dual-skew", o.dual_skew, "rad added to the second motor of a dual-motor joint");
  app.add_option("--seed", o.seed, "seed of the drop PRNG")->capture_default_str();
  app.add_option("--duration-s", o.duration_s, "stop after this long (0: until SIGTERM)");
  app.add_option("--accept-timeout-s", o.accept_timeout_s,
                 "unix buses (--bus unix:NAME,...): how long each waits for aclm to connect")
      ->check(CLI::Range(0.001, 3600.0));
  app.add_option("--watchdog-ms", o.watchdog_ms, "driver watchdog: rest mode after this long without a frame")
      ->capture_default_str()->check(CLI::Range(1.0, 60000.0));
  app.add_option("--q0", o.q0, "initial joint angles, rad, 19 values in joint order (default: all 0)");
  app.add_option("--stiction", o.stiction, "N*m of Coulomb friction per joint (default 0)")
      ->check(CLI::Range(0.0, 100.0));
  app.add_flag("--position-servo", o.position_servo,
               "ideal position servo: a joint in motor mode with kp > 0 sits at the commanded q_des");
  CLI11_PARSE(app, argc, argv);
  try {
    return Run(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "aclm-motor-emulator: %s\n", e.what());
    return 1;
  }
}
