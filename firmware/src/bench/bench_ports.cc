// aclm bench ports: what the port mirrors cost (docs/deployment.md "Port mirrors").
//
//   aclm bench ports [--json FILE] [--robots 2] [--seconds 3] [--solve-hz 100] [--control-hz 500]
//                    [--iterations 2] [--copies 2]
//
// First the sizes: per mirrored port, its value, its datagram (LCM framing + header + value,
// the UDP payload), the IP fragments at MTU 1500 and the bytes on an Ethernet wire, and at the
// real rates (a window, a plan header per solve; a receipt per ADMM iteration; an observation
// and the safety inputs per control period; the state-like ports per re-send period) the
// bytes per second per robot. Then the same traffic for real: a coordinator end and R robot
// ends in this process, each with its own heap team bus and mirror threads on a loopback
// multicast group, driven at those rates for --seconds. Rows: ports_window_latency (µs, the
// coordinator's publish to robot i's subproblem thread woken by the mirrored window event),
// ports_receipt_latency (µs, robot i's publish to a coordinator thread woken by the receipt
// event), each with the measured bytes per second per robot in both directions. Never fails on
// time: the datagrams not received and the receipts coalesced are printed.
#include <pthread.h>
#include <unistd.h>

#include <time.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "aclm/base/periodic_timer.h"
#include "aclm/firmware/cli/command_registry.h"
#include "aclm/firmware/core/bench_report.h"
#include "aclm/firmware/runtime/port_mirror.h"
#include "aclm/firmware/runtime/team_bus.h"

namespace {

using aclm::firmware::MirrorChannelCounts;
using aclm::firmware::MirrorEnd;
using aclm::firmware::MirrorPort;
using aclm::firmware::PortMirror;
using aclm::firmware::PortMirrorConfig;
using aclm::firmware::TeamBus;

struct Options {
  std::string json;
  int robots = 2;
  double seconds = 3.0;
  double solve_hz = 100.0;
  double control_hz = 500.0;
  int iterations = 2;  // ADMM iterations per solve: a receipt after each answer
  int copies = 2;      // each window and receipt sent this many times (aclm launch --mirror-ports: 2)
};

constexpr int kMtu = 1500;
constexpr int kIpHeader = 20, kUdpHeader = 8, kEthernetFrame = 38;  // preamble, header, FCS, gap

// IP fragments of one datagram of `payload` UDP bytes, and its bytes on an Ethernet wire.
int Fragments(int payload) { return (payload + kUdpHeader + (kMtu - kIpHeader) - 1) / (kMtu - kIpHeader); }
int WireBytes(int payload) { return payload + kUdpHeader + Fragments(payload) * (kIpHeader + kEthernetFrame); }

struct PortRate {
  MirrorPort port;
  double hz;  // datagrams per second per robot at the real rates (nominal: no re-sent request or trigger)
};

std::vector<PortRate> Rates(const Options& o, double resend_hz) {
  return {{MirrorPort::kWindow, o.solve_hz * o.copies},
          {MirrorPort::kPlan, o.solve_hz},
          {MirrorPort::kMode, resend_hz},
          {MirrorPort::kHalReset, 0.0},
          {MirrorPort::kBlackBox, 0.0},
          {MirrorPort::kReceipt, o.solve_hz * o.iterations * o.copies},
          {MirrorPort::kObserved, o.control_hz},
          {MirrorPort::kSafety, o.control_hz},
          {MirrorPort::kProgress, resend_hz},
          {MirrorPort::kRun, resend_hz},
          {MirrorPort::kStart, resend_hz},
          {MirrorPort::kInitial, 0.0}};
}

// One datagram's UDP payload on robot 0's channel of port p under the default channel prefix
// (what aclm launch --mirror-ports sends; this bench's own channels have a longer prefix).
int DefaultDatagramBytes(MirrorPort p, int value_bytes) {
  const std::string name = PortMirrorConfig{}.channel_prefix + "_" + aclm::firmware::ToString(p) + "_0";
  return 8 + static_cast<int>(name.size()) + 1 + aclm::firmware::kPortHeaderBytes + value_bytes;
}

void PrintSizes(const Options& o, double resend_hz) {
  std::printf("port mirror sizes (layout %016llx), per robot at solve %.0f Hz, control %.0f Hz, %d ADMM iterations,\n"
              "re-send %.0f Hz, %d copies of each window and receipt; UDP payload = LCM framing + %d-byte header + "
              "value; wire = Ethernet, MTU %d:\n",
              static_cast<unsigned long long>(PortMirror::LayoutHash()), o.solve_hz, o.control_hz, o.iterations,
              resend_hz, o.copies, aclm::firmware::kPortHeaderBytes, kMtu);
  std::printf("  %-10s %-12s %8s %9s %5s %9s %8s %12s\n", "port", "direction", "value B", "UDP B", "frag", "wire B",
              "per s", "wire B/s");
  double to_robot = 0.0, to_coordinator = 0.0, udp_to_robot = 0.0, udp_to_coordinator = 0.0;
  for (const PortRate& r : Rates(o, resend_hz)) {
    const int value = PortMirror::ValueBytes(r.port);
    const int udp = DefaultDatagramBytes(r.port, value);
    const double bps = r.hz * WireBytes(udp);
    (aclm::firmware::MirrorPortToRobot(r.port) ? to_robot : to_coordinator) += bps;
    (aclm::firmware::MirrorPortToRobot(r.port) ? udp_to_robot : udp_to_coordinator) += r.hz * udp;
    std::printf("  %-10s %-12s %8d %9d %5d %9d %8.0f %12.0f\n", aclm::firmware::ToString(r.port),
                aclm::firmware::MirrorPortToRobot(r.port) ? "to robot" : "to coord.", value, udp, Fragments(udp),
                WireBytes(udp), r.hz, bps);
  }
  const int full = DefaultDatagramBytes(MirrorPort::kPlan, static_cast<int>(sizeof(aclm::firmware::RobotPlanMsg)));
  std::printf("  (a plan with its slice, --planner reference: %d B UDP, %d fragments, %d B on the wire)\n", full,
              Fragments(full), WireBytes(full));
  std::printf("  per robot: to the robot %.1f kB/s (%.2f Mbit/s), to the coordinator %.1f kB/s (%.2f Mbit/s); "
              "the coordinator: %d x both\n",
              to_robot / 1e3, to_robot * 8 / 1e6, to_coordinator / 1e3, to_coordinator * 8 / 1e6, o.robots);
  std::printf("  UDP payload per robot: to the robot %.1f kB/s, to the coordinator %.1f kB/s (the run below counts the same "
              "with its longer channel names)\n",
              udp_to_robot / 1e3, udp_to_coordinator / 1e3);
}

int RunBenchPorts(const Options& o) {
  if (!aclm::firmware::RequireReleaseBuild("ports")) return 2;
  PortMirrorConfig c;
  c.net.group = "239.255.76.93";
  c.net.port = 8700 + static_cast<int>(::getpid() % 100);
  c.channel_prefix = "ACLM_PORT_BENCH_" + std::to_string(::getpid());
  c.robots = o.robots;
  c.copies = o.copies;
  const double resend_hz = 1.0 / c.resend_period;
  // The buses: 21 MB each, the coordinator's and one per robot (as on separate computers).
  std::vector<std::unique_ptr<TeamBus>> bus;
  for (int k = 0; k <= o.robots; ++k) bus.push_back(std::make_unique<TeamBus>());
  std::vector<std::unique_ptr<PortMirror>> mirror;
  std::string error;
  for (int k = 0; k <= o.robots; ++k) {
    auto m = PortMirror::Open(c, bus[static_cast<std::size_t>(k)].get(), k == 0 ? MirrorEnd::kCoordinator : MirrorEnd::kRobot,
                              k - 1, &error);
    if (!m) {
      std::fprintf(stderr, "aclm bench ports: %s\n", error.c_str());
      return 1;
    }
    mirror.push_back(std::move(m));
  }
  // Every end listens before any sends (a mode sent before robot i's end is open is lost).
  for (auto& m : mirror) {
    if (!m->Start(&error)) {
      std::fprintf(stderr, "aclm bench ports: %s\n", error.c_str());
      return 1;
    }
  }
  PrintSizes(o, resend_hz);

  std::atomic<bool> stop{false};
  std::vector<std::vector<double>> window_us(static_cast<std::size_t>(o.robots));
  const auto solves = static_cast<std::size_t>(o.seconds * o.solve_hz) + 8;
  for (auto& v : window_us) v.reserve(solves);
  // Robot i (its subproblem thread and its wbc loop in one): the observation and the safety
  // inputs every control period; on each window, `iterations` receipts. The receipt's
  // cbf_min carries its publish time (ns) for the coordinator's latency, in this bench only.
  std::vector<std::thread> robots;
  for (int i = 0; i < o.robots; ++i) {
    robots.emplace_back([&, i] {
      TeamBus& b = *bus[static_cast<std::size_t>(i + 1)];
      PortMirror& m = *mirror[static_cast<std::size_t>(i + 1)];
      auto& sp = b.subproblem[static_cast<std::size_t>(i)];
      auto& rp = b.robot[static_cast<std::size_t>(i)];
      const auto period = static_cast<std::int64_t>(1e9 / o.control_hz);
      std::int64_t next = aclm::base::MonotonicNowNs() + period;
      std::uint32_t seen = sp.window_event.generation();
      while (!stop.load(std::memory_order_acquire)) {
        const timespec until = aclm::base::FromNanos(next);
        if (sp.window_event.WaitForChange(seen, &until) == aclm::base::RtStatus::kOk) {
          seen = sp.window_event.generation();
          if (sp.window.Update()) {
            const aclm::firmware::RobotWindow& w = sp.window.Read();
            window_us[static_cast<std::size_t>(i)].push_back(
                static_cast<double>(aclm::base::MonotonicNowNs() - w.stamp_ns) * 1e-3);
            for (int it = 0; it < o.iterations; ++it) {
              if (it > 0) {  // the next ADMM iteration's answer comes later (about 1 ms of solving)
                const timespec solve_time{0, 1'000'000};
                (void)clock_nanosleep(CLOCK_MONOTONIC, 0, &solve_time, nullptr);
              }
              sp.receipt.Write(aclm::firmware::RobotSliceReceipt{
                  w.solve, it, true, static_cast<double>(aclm::base::MonotonicNowNs())});
              m.Notify();
            }
          }
          continue;
        }
        next += period;
        aclm::firmware::ObservedRobot& ob = rp.observed_out.WriteSlot();
        ob.stamp_ns = aclm::base::MonotonicNowNs();
        rp.observed_out.Publish();
        rp.safety_out.WriteSlot().roll = 0.01;
        rp.safety_out.Publish();
        rp.progress_x.store(static_cast<double>(next) * 1e-9, std::memory_order_relaxed);
        m.Notify();
      }
    });
  }
  // The coordinator's side of each robot's receipts: a thread per robot that waits on the
  // mirrored receipt event (as TakeReceipt does).
  TeamBus& cb = *bus[0];
  std::vector<std::vector<double>> receipt_of(static_cast<std::size_t>(o.robots));
  for (auto& v : receipt_of) v.reserve(solves * static_cast<std::size_t>(o.iterations));
  std::vector<std::thread> waiters;
  for (int i = 0; i < o.robots; ++i) {
    waiters.emplace_back([&, i] {
      auto& sp = cb.subproblem[static_cast<std::size_t>(i)];
      std::uint32_t seen = sp.receipt_event.generation();
      while (!stop.load(std::memory_order_acquire)) {
        const timespec until = aclm::base::FromNanos(aclm::base::MonotonicNowNs() + 50'000'000);
        if (sp.receipt_event.WaitForChange(seen, &until) != aclm::base::RtStatus::kOk) continue;
        seen = sp.receipt_event.generation();
        if (sp.receipt.Update()) {
          receipt_of[static_cast<std::size_t>(i)].push_back(
              (static_cast<double>(aclm::base::MonotonicNowNs()) - sp.receipt.Read().cbf_min) * 1e-3);
        }
      }
    });
  }
  // The coordinator: a window and a plan header per robot per solve.
  PortMirror& cm = *mirror[0];
  aclm::base::PeriodicTimer timer(static_cast<std::int64_t>(1e9 / o.solve_hz));
  timer.Start();
  const auto n_solves = static_cast<std::int64_t>(o.seconds * o.solve_hz);
  const std::int64_t t0 = aclm::base::MonotonicNowNs();
  for (std::int64_t solve = 1; solve <= n_solves; ++solve) {
    (void)timer.WaitNext();
    for (int i = 0; i < o.robots; ++i) {
      auto& sp = cb.subproblem[static_cast<std::size_t>(i)];
      aclm::firmware::RobotWindow& w = sp.window.WriteSlot();
      w.solve = solve;
      w.t = static_cast<double>(solve) / o.solve_hz;
      w.stamp_ns = aclm::base::MonotonicNowNs();
      sp.window.Publish();
      aclm::firmware::RobotPlanMsg& p = cb.robot[static_cast<std::size_t>(i)].plan_in.WriteSlot();
      p.solve_index = solve;
      p.own_slice = true;
      cb.robot[static_cast<std::size_t>(i)].plan_in.Publish();
      cb.robot[static_cast<std::size_t>(i)].mode.store(static_cast<std::uint8_t>(aclm::firmware::Mode::kCarry));
    }
    cm.Notify();
  }
  const double elapsed = static_cast<double>(aclm::base::MonotonicNowNs() - t0) * 1e-9;
  stop.store(true, std::memory_order_release);
  for (auto& t : robots) t.join();
  for (auto& t : waiters) t.join();
  std::vector<double> receipt_us;
  for (const auto& v : receipt_of) receipt_us.insert(receipt_us.end(), v.begin(), v.end());
  // The robots' ends first: the coordinator hears their last values. What the coordinator's
  // end sends meanwhile (a mode's re-send) may find robot i's end closed: "not received".
  for (std::size_t k = mirror.size(); k-- > 0;) mirror[k]->Stop();

  const MirrorChannelCounts down = mirror[0]->total();
  std::int64_t up_bytes = 0, up_sent = 0, got_up = 0, got_down = 0;
  for (int i = 1; i <= o.robots; ++i) {
    up_bytes += mirror[static_cast<std::size_t>(i)]->total().bytes_sent;
    up_sent += mirror[static_cast<std::size_t>(i)]->total().sent;
    got_down += mirror[static_cast<std::size_t>(i)]->total().accepted + mirror[static_cast<std::size_t>(i)]->total().repeats;
  }
  got_up = mirror[0]->total().accepted + mirror[0]->total().repeats;
  const double per_robot_down = static_cast<double>(down.bytes_sent) / elapsed / o.robots;
  const double per_robot_up = static_cast<double>(up_bytes) / elapsed / o.robots;
  std::printf("measured over %.2f s, %d robots, loopback: UDP payload per robot %.1f kB/s to the robot (%.0f datagrams/s), "
              "%.1f kB/s to the coordinator (%.0f datagrams/s); not received: %lld of %lld down, %lld of %lld up; "
              "receipts received %zu of %lld\n"
              "(not received: sent while the ends stopped, or lost; fewer datagrams than values: the writer "
              "published twice before its mirror looked, latest value wins)\n",
              elapsed, o.robots, per_robot_down / 1e3, static_cast<double>(down.sent) / elapsed / o.robots, per_robot_up / 1e3,
              static_cast<double>(up_sent) / elapsed / o.robots,
              static_cast<long long>(down.sent - std::min<std::int64_t>(down.sent, got_down)), static_cast<long long>(down.sent),
              static_cast<long long>(up_sent - std::min<std::int64_t>(up_sent, got_up)), static_cast<long long>(up_sent),
              receipt_us.size(), static_cast<long long>(n_solves * o.robots * o.iterations));

  aclm::firmware::BenchMeta meta;
  meta.robots = o.robots;
  meta.threads = 2 * (o.robots + 1) + o.robots + 1;
  meta.clock = "wall";
  meta.extra["seconds"] = std::to_string(o.seconds);
  meta.extra["solve_hz"] = std::to_string(o.solve_hz);
  meta.extra["control_hz"] = std::to_string(o.control_hz);
  meta.extra["copies"] = std::to_string(o.copies);
  aclm::firmware::BenchReport report(meta);
  std::vector<double> all_window;
  for (const auto& v : window_us) all_window.insert(all_window.end(), v.begin(), v.end());
  for (int r = 0; r < 2; ++r) {
    aclm::firmware::BenchResult res;
    res.name = r == 0 ? "ports_window_latency" : "ports_receipt_latency";
    res.unit = "us";
    res.stats = aclm::firmware::Summarize(r == 0 ? all_window : receipt_us);
    res.tags["robots"] = std::to_string(o.robots);
    res.tags["transport"] = "udp-multicast-loopback";
    res.numbers["bytes_per_s_to_robot"] = per_robot_down;
    res.numbers["bytes_per_s_to_coordinator"] = per_robot_up;
    res.numbers["plan_header_bytes"] = PortMirror::PlanHeaderBytes();
    res.numbers["receipts_received"] = static_cast<double>(receipt_us.size());
    res.numbers["receipts_written"] = static_cast<double>(n_solves * o.robots * o.iterations);
    report.Add(std::move(res));
  }
  report.PrintTable();
  if (!o.json.empty()) report.WriteJson(o.json);
  return 0;  // a bench reports, it does not judge the machine's load
}

aclm::firmware::RunFn SetupBenchPorts(CLI::App& cmd) {
  auto opts = std::make_shared<Options>();
  cmd.add_option("--json", opts->json, "write results to FILE");
  cmd.add_option("--robots", opts->robots, "team size")->capture_default_str()->check(CLI::Range(1, aclm::kMaxRobots));
  cmd.add_option("--seconds", opts->seconds, "how long the traffic runs")->capture_default_str()->check(CLI::Range(0.1, 600.0));
  cmd.add_option("--solve-hz", opts->solve_hz, "MPC solves per second")->capture_default_str()->check(CLI::Range(1.0, 1000.0));
  cmd.add_option("--control-hz", opts->control_hz, "control periods per second")->capture_default_str()->check(CLI::Range(1.0, 5000.0));
  cmd.add_option("--iterations", opts->iterations, "ADMM iterations per solve (a receipt each)")
      ->capture_default_str()
      ->check(CLI::Range(1, 20));
  cmd.add_option("--copies", opts->copies, "copies of each window and receipt (aclm launch --mirror-ports sends 2)")
      ->capture_default_str()
      ->check(CLI::Range(1, 4));
  return [opts] { return RunBenchPorts(*opts); };
}

ACLM_REGISTER_COMMAND("bench", "ports", "Sizes and traffic of the team bus's port mirrors over UDP multicast (loopback)",
                      SetupBenchPorts);

}  // namespace
