// aclm bench link: what the ADMM iterates cost on a real network stack (docs/deployment.md
// "Between processes: UDP multicast").
//
//   aclm bench link [--json FILE] [--robots 2,4,8] [--exchanges N] [--nodes N]
//
// A coordinator (this process) and R robot processes (forked), each with its own UdpLink on
// a loopback multicast group (ttl 0). Per exchange the coordinator sends every robot a
// coupling and waits for every robot's iterate; the robots answer at once (no solve), so the
// rows are the transport alone: link_exchange (µs, first send to last answer: what one ADMM
// iteration pays for the network), link_send (µs, encode + sendto of one message). Numbers:
// bytes per message, answers that missed the 2 ms default deadline (the exchange waits up to
// 1 s, so a slow one is measured, not lost), the share of exchanges over 2 ms.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "aclm/base/periodic_timer.h"
#include "aclm/firmware/cli/command_registry.h"
#include "aclm/firmware/core/bench_report.h"
#include "aclm/firmware/plan/udp_link.h"

namespace {

using aclm::firmware::BenchReport;
using aclm::firmware::BenchResult;
using aclm::firmware::UdpLink;
using aclm::firmware::UdpLinkConfig;
using aclm::firmware::UdpLinkRole;
using aclm::planning::IterateStamp;
using aclm::planning::LinkDirection;

struct Options {
  std::string json;
  std::vector<int> robots{2, 4, 8};
  int exchanges = 2000;
  int nodes = 100;
};

using aclm::firmware::AdmmWire;

// Robot i: answers every coupling with an iterate of the same stamp until none comes for 2 s.
[[noreturn]] void Robot(const UdpLinkConfig& c, int i, int robots, int nodes, int ready_fd) {
  std::string error;
  auto link = UdpLink::Open(c, UdpLinkRole::kRobot, i, robots, nodes, &error);
  const char byte = link ? 'y' : 'n';
  (void)!::write(ready_fd, &byte, 1);
  if (!link) ::_exit(2);
  std::vector<double> down(static_cast<std::size_t>(AdmmWire::Values(LinkDirection::kToRobot, nodes)));
  std::vector<double> up(static_cast<std::size_t>(AdmmWire::Values(LinkDirection::kToCoordinator, nodes)), 0.5);
  IterateStamp s;
  while (link->WaitCoupling(2.0, &s, down.data(), static_cast<int>(down.size()))) {
    link->Send(LinkDirection::kToCoordinator, s, up.data(), static_cast<int>(up.size()));
  }
  ::_exit(0);
}

bool Measure(int robots, const Options& o, BenchReport* report) {
  UdpLinkConfig c;
  c.net.group = "239.255.76.73";
  c.net.port = 7900 + static_cast<int>(::getpid() % 50);
  c.channel_prefix = "ACLM_ADMM_BENCH_" + std::to_string(::getpid());
  c.deadline = 1.0;
  std::vector<pid_t> children;
  auto reap = [&children] {
    for (pid_t p : children) {
      ::kill(p, SIGTERM);
      int st = 0;
      (void)::waitpid(p, &st, 0);
    }
  };
  for (int i = 0; i < robots; ++i) {
    int fds[2];
    if (::pipe(fds) != 0) return false;
    const pid_t p = ::fork();
    if (p < 0) return false;
    if (p == 0) {
      ::close(fds[0]);
      Robot(c, i, robots, o.nodes, fds[1]);
    }
    ::close(fds[1]);
    children.push_back(p);
    char byte = 0;
    const bool ok = ::read(fds[0], &byte, 1) == 1 && byte == 'y';
    ::close(fds[0]);
    if (!ok) {
      std::fprintf(stderr, "aclm bench link: robot %d's link did not open\n", i);
      reap();
      return false;
    }
  }
  std::string error;
  auto link = UdpLink::Open(c, UdpLinkRole::kCoordinator, 0, robots, o.nodes, &error);
  if (!link) {
    std::fprintf(stderr, "aclm bench link: %s\n", error.c_str());
    reap();
    return false;
  }
  std::vector<double> down(static_cast<std::size_t>(AdmmWire::Values(LinkDirection::kToRobot, o.nodes)), 0.25);
  std::vector<double> up(static_cast<std::size_t>(AdmmWire::Values(LinkDirection::kToCoordinator, o.nodes)));
  down.back() = 1.0;  // window mode: shift
  std::vector<double> exchange, send;
  exchange.reserve(static_cast<std::size_t>(o.exchanges));
  send.reserve(static_cast<std::size_t>(o.exchanges) * static_cast<std::size_t>(robots));
  int missed = 0, over = 0;
  for (int e = 0; e < o.exchanges; ++e) {
    const std::int64_t t0 = aclm::base::MonotonicNowNs();
    for (int i = 0; i < robots; ++i) {
      const std::int64_t s0 = aclm::base::MonotonicNowNs();
      link->Send(LinkDirection::kToRobot, IterateStamp{1 + e / 3, e % 3 - 1, i}, down.data(), static_cast<int>(down.size()));
      send.push_back(static_cast<double>(aclm::base::MonotonicNowNs() - s0) * 1e-3);
    }
    for (int i = 0; i < robots; ++i) {
      if (!link->Receive(LinkDirection::kToCoordinator, IterateStamp{1 + e / 3, e % 3 - 1, i}, up.data(), static_cast<int>(up.size()))) ++missed;
    }
    const double us = static_cast<double>(aclm::base::MonotonicNowNs() - t0) * 1e-3;
    exchange.push_back(us);
    if (us > 2000.0) ++over;
  }
  reap();
  const double bytes_down = AdmmWire::EncodedBytes(LinkDirection::kToRobot);
  const double bytes_up = AdmmWire::EncodedBytes(LinkDirection::kToCoordinator);
  for (int r = 0; r < 2; ++r) {
    BenchResult res;
    res.name = r == 0 ? "link_exchange" : "link_send";
    res.unit = "us";
    res.stats = aclm::firmware::Summarize(r == 0 ? exchange : send);
    res.tags["robots"] = std::to_string(robots);
    res.tags["transport"] = "udp-multicast-loopback";
    res.numbers["nodes"] = o.nodes;
    res.numbers["coupling_bytes"] = bytes_down;
    res.numbers["iterate_bytes"] = bytes_up;
    if (r == 0) {
      res.numbers["answers_missed"] = missed;
      res.numbers["over_2ms_fraction"] = static_cast<double>(over) / o.exchanges;
    }
    report->Add(std::move(res));
  }
  return missed == 0;
}

int RunBenchLink(const Options& o) {
  if (!aclm::firmware::RequireReleaseBuild("link")) return 2;
  aclm::firmware::BenchMeta meta;
  meta.horizon_nodes = o.nodes;
  meta.threads = 1;
  meta.clock = "wall";
  meta.extra["exchanges"] = std::to_string(o.exchanges);
  BenchReport report(meta);
  bool ok = true;
  for (int r : o.robots) ok = Measure(r, o, &report) && ok;
  report.PrintTable();
  if (!o.json.empty()) report.WriteJson(o.json);
  if (!ok) std::fprintf(stderr, "aclm bench link: some answers did not arrive within 1 s\n");
  return ok ? 0 : 1;
}

aclm::firmware::RunFn SetupBenchLink(CLI::App& cmd) {
  auto opts = std::make_shared<Options>();
  cmd.add_option("--json", opts->json, "write results to FILE");
  cmd.add_option("--robots", opts->robots, "team sizes, comma separated")
      ->delimiter(',')
      ->capture_default_str()
      ->check(CLI::Range(1, aclm::kMaxRobots));
  cmd.add_option("--exchanges", opts->exchanges, "exchanges per team size")->capture_default_str()->check(CLI::Range(10, 1000000));
  cmd.add_option("--nodes", opts->nodes, "horizon N of the messages")->capture_default_str()->check(CLI::Range(1, 100));
  return [opts] { return RunBenchLink(*opts); };
}

ACLM_REGISTER_COMMAND("bench", "link", "Round trip of the ADMM iterates over UDP multicast between processes (loopback)",
                      SetupBenchLink);

}  // namespace
