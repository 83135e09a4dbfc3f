// aclm command goal X Y Z | stop | enable | stand | carry | hold | reset | keygen FILE
// An operator's commands over LCM (docs/reliability.md "Authenticated commands"): everything
// but a stop is signed with the team's key (the scenario's [commands] key_file, or --key)
// and numbered with this sender's own counter (a file, so it grows across runs); a stop is
// sent unsigned, needs no key and is accepted from anyone. Waits for the controller's ack
// on ACLM_COMMAND_ACK and exits 0 when the command was accepted, 1 when refused, 3 when no
// ack came.
#include <pwd.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <string>
#include <vector>

#include <aclmlcm/lcmt_command_ack.hpp>
#include <aclmlcm/lcmt_mode_request.hpp>
#include <aclmlcm/lcmt_signed_command.hpp>

#include "aclm/firmware/core/command_auth.h"
#include "aclm/firmware/cli/command_registry.h"
#include "aclm/firmware/config/config.h"
#include "aclm/firmware/core/lcm_subscription.h"
#include "aclm/firmware/core/safety.h"
#include "aclm/firmware/core/signed_command.h"
#include "aclm/firmware/core/telemetry.h"

namespace {

using namespace aclm::firmware;

struct Options {
  std::string scenario = "two-robots-flat-box";
  std::string config_file;
  std::vector<std::string> config_dirs;
  std::string key;       // --key FILE: instead of the scenario's [commands] key_file
  std::string sender;    // default user@host
  std::string seq_file;  // default $XDG_STATE_HOME/aclm/command-<sender>.seq
  std::int64_t seq_at_least = 1;
  std::string lcm_url;   // default: the scenario's [telemetry] lcm_url
  double wait_s = 2.0;   // how long to wait for the ack (0: do not wait)
  int robot = -1;
  std::vector<double> goal;  // x y z
  double yaw = 0.0;
  double speed = 0.0;
};

const char* RequestName(OperatorRequest r) {
  switch (r) {
    case OperatorRequest::kEnable: return "enable";
    case OperatorRequest::kStand: return "stand";
    case OperatorRequest::kCarry: return "carry";
    case OperatorRequest::kHold: return "hold";
    case OperatorRequest::kStop: return "stop";
    case OperatorRequest::kReset: return "reset";
    case OperatorRequest::kBlackBox: return "blackbox";
    case OperatorRequest::kNone: break;
  }
  return "none";
}

std::int64_t WallMicros() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000 + ts.tv_nsec / 1000;
}

std::string DefaultSender() {
  char host[64] = {};
  if (gethostname(host, sizeof(host) - 1) != 0) std::snprintf(host, sizeof(host), "host");
  const passwd* pw = getpwuid(geteuid());
  std::string name = std::string(pw ? pw->pw_name : "user") + "@" + host;
  std::string clean;
  for (char ch : name) {
    const bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') || ch == '-' ||
                    ch == '_' || ch == '.' || ch == '@';
    clean += ok ? ch : '_';
  }
  return clean.substr(0, kSenderNameBytes - 1);
}

std::string DefaultSeqFile(const std::string& sender) {
  std::string dir;
  if (const char* x = std::getenv("XDG_STATE_HOME"); x && *x) {
    dir = x;
  } else if (const char* h = std::getenv("HOME"); h && *h) {
    dir = std::string(h) + "/.local/state";
  } else {
    dir = ".";
  }
  dir += "/aclm";
  // mkdir -p of the last two levels is enough for the XDG layout.
  (void)::mkdir(dir.substr(0, dir.rfind('/')).c_str(), 0700);
  (void)::mkdir(dir.c_str(), 0700);
  return dir + "/command-" + sender + ".seq";
}

// The scenario is read only for its [commands] key_file and [telemetry] lcm_url.
ScenarioConfig LoadScenario(const Options& o) {
  const ConfigSearchPath search = ConfigSearchPath::ForThisProcess(o.config_dirs);
  const ResolvedScenario s = o.config_file.empty() ? ResolveScenario(search, o.scenario)
                                                   : ResolveScenarioFile(search, o.config_file);
  return s.scenario;
}

struct AckWaiter {
  std::int64_t seq = 0;
  std::int8_t type = 0;
  bool got = false;
  aclmlcm::lcmt_command_ack ack{};
  void OnAck(const aclmlcm::lcmt_command_ack& m) {
    if (m.command_seq == seq && m.command_type == type && !got) {
      ack = m;
      got = true;
    }
  }
};

// Publishes with `publish` and waits for the matching ack; the exit code.
template <typename Publish>
int SendAndWait(const Options& o, const std::string& url, std::int64_t seq, std::int8_t type, const char* what,
                Publish publish) {
  lcm::LCM lcm(url);
  if (!lcm.good()) {
    std::fprintf(stderr, "aclm command: cannot open LCM provider '%s'\n", url.c_str());
    return 1;
  }
  AckWaiter waiter;
  waiter.seq = seq;
  waiter.type = type;
  const LcmSubscription<aclmlcm::lcmt_command_ack> acks(lcm, kChannelAck, &AckWaiter::OnAck, &waiter);
  if (publish(lcm) != 0) {
    std::fprintf(stderr, "aclm command: publishing the %s failed\n", what);
    return 1;
  }
  std::printf("aclm command: sent %s (seq %lld) on %s\n", what, static_cast<long long>(seq), url.c_str());
  if (o.wait_s <= 0.0) return 0;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(o.wait_s);
  while (!waiter.got && std::chrono::steady_clock::now() < end) lcm.handleTimeout(50);
  if (!waiter.got) {
    std::fprintf(stderr, "aclm command: no ack within %.1f s (is aclm run listening on %s?)\n", o.wait_s, url.c_str());
    return 3;
  }
  const std::string text(reinterpret_cast<const char*>(waiter.ack.text),
                         strnlen(reinterpret_cast<const char*>(waiter.ack.text), sizeof(waiter.ack.text)));
  if (waiter.ack.accepted) {
    std::printf("aclm command: accepted\n");
    return 0;
  }
  std::fprintf(stderr, "aclm command: refused (%s): %s\n",
               ToString(static_cast<CommandRefusal>(waiter.ack.reason)), text.c_str());
  return 1;
}

// Goal and every mode request but stop: signed.
int SendSigned(const Options& o, bool goal, OperatorRequest request) {
  const ScenarioConfig sc = LoadScenario(o);
  const std::string url = o.lcm_url.empty() ? sc.telemetry.lcm_url : o.lcm_url;
  const std::string key_file = o.key.empty() ? sc.commands.key_file : o.key;
  if (key_file.empty()) {
    std::fprintf(stderr, "aclm command: no key: give --key FILE or set [commands] key_file in the scenario "
                         "(aclm command keygen FILE makes one)\n");
    return 2;
  }
  std::string error;
  CommandKey key;
  if (!LoadCommandKey(key_file, &key, &error)) {
    std::fprintf(stderr, "aclm command: %s\n", error.c_str());
    return 1;
  }
  const std::string sender = o.sender.empty() ? DefaultSender() : o.sender;
  SignedCommand probe;
  if (!SetSender(sender, &probe)) {
    std::fprintf(stderr, "aclm command: --sender '%s' must be 1..31 of letters, digits, - _ . @\n", sender.c_str());
    return 2;
  }
  const std::string seq_file = o.seq_file.empty() ? DefaultSeqFile(sender) : o.seq_file;
  const std::int64_t seq = NextSenderSeq(seq_file, o.seq_at_least, &error);
  if (seq <= 0) {
    std::fprintf(stderr, "aclm command: %s\n", error.c_str());
    return 1;
  }
  SignedCommand c;
  bool made = false;
  if (goal) {
    GoalCommand g;
    g.utime = WallMicros();
    g.seq = seq;
    for (int i = 0; i < 3; ++i) g.position[i] = o.goal[static_cast<std::size_t>(i)];
    g.yaw = o.yaw;
    g.max_speed = o.speed;
    made = MakeSignedGoal(key, sender.c_str(), g, &c);
  } else {
    ModeCommand m;
    m.utime = WallMicros();
    m.seq = seq;
    m.robot = -1;
    m.request = static_cast<int>(request);
    made = MakeSignedMode(key, sender.c_str(), m, &c);
  }
  if (!made) {
    std::fprintf(stderr, "aclm command: the command does not fit lcmt_signed_command\n");
    return 1;
  }
  aclmlcm::lcmt_signed_command msg{};
  ToLcm(c, &msg);
  const std::string what = std::string(goal ? "goal" : RequestName(request)) + ", signed by '" + sender + "'";
  return SendAndWait(o, url, seq, c.kind, what.c_str(),
                     [&](lcm::LCM& l) { return l.publish(kChannelSignedCommand, &msg); });
}

// A stop: unsigned on ACLM_MODE_REQUEST, no key (accepted from anyone, any seq).
int SendStop(const Options& o) {
  std::string url = o.lcm_url;
  if (url.empty()) url = LoadScenario(o).telemetry.lcm_url;
  aclmlcm::lcmt_mode_request m{};
  m.utime = WallMicros();
  m.seq = m.utime;  // any seq is accepted for a stop; this one is unique per send
  m.robot = static_cast<std::int8_t>(o.robot);
  m.request = static_cast<std::int8_t>(OperatorRequest::kStop);
  return SendAndWait(o, url, m.seq, 2, o.robot < 0 ? "stop (team)" : "stop",
                     [&](lcm::LCM& l) { return l.publish(kChannelModeRequest, &m); });
}

void CommonOptions(CLI::App& cmd, Options* o, bool signed_command) {
  cmd.add_option("--scenario", o->scenario, "scenario whose [commands] key_file and lcm_url are used")
      ->capture_default_str();
  cmd.add_option("--config", o->config_file, "scenario file instead of --scenario");
  cmd.add_option("--config-dir", o->config_dirs, "extra configuration directory (searched first)");
  cmd.add_option("--lcm-url", o->lcm_url, "LCM provider (default: the scenario's [telemetry] lcm_url)");
  cmd.add_option("--wait", o->wait_s, "seconds to wait for the controller's ack (0: do not wait)")
      ->check(CLI::Range(0.0, 60.0))
      ->capture_default_str();
  if (signed_command) {
    cmd.add_option("--key", o->key, "the team's key file (64 hex digits, mode 0600) instead of the scenario's");
    cmd.add_option("--sender", o->sender, "this sender's name (default user@host)");
    cmd.add_option("--seq-file", o->seq_file,
                   "this sender's counter (default $XDG_STATE_HOME/aclm/command-<sender>.seq)");
    cmd.add_option("--seq", o->seq_at_least, "send at least this seq (after losing the counter file)")
        ->check(CLI::Range(std::int64_t{1}, kMaxCommandSeq));
  }
}

RunFn SetupGoal(CLI::App& cmd) {
  auto o = std::make_shared<Options>();
  cmd.add_option("position", o->goal, "payload goal x y z (m, world)")->expected(3)->required();
  cmd.add_option("--yaw", o->yaw, "goal yaw (rad)");
  cmd.add_option("--speed", o->speed, "m/s (0: the scenario's)")->check(CLI::NonNegativeNumber);
  CommonOptions(cmd, o.get(), true);
  return [o] { return SendSigned(*o, true, OperatorRequest::kNone); };
}

template <OperatorRequest R>
RunFn SetupMode(CLI::App& cmd) {
  auto o = std::make_shared<Options>();
  CommonOptions(cmd, o.get(), true);
  return [o] { return SendSigned(*o, false, R); };
}

RunFn SetupStop(CLI::App& cmd) {
  auto o = std::make_shared<Options>();
  cmd.add_option("--robot", o->robot, "robot index (-1: the team; a stop stops every robot)")
      ->check(CLI::Range(-1, 7))
      ->capture_default_str();
  CommonOptions(cmd, o.get(), false);
  return [o] { return SendStop(*o); };
}

RunFn SetupKeygen(CLI::App& cmd) {
  auto path = std::make_shared<std::string>();
  cmd.add_option("file", *path, "new key file (mode 0600; an existing file is never overwritten)")->required();
  return [path] {
    std::string error;
    if (!CreateCommandKey(*path, &error)) {
      std::fprintf(stderr, "aclm command keygen: %s\n", error.c_str());
      return 1;
    }
    std::printf("aclm command keygen: wrote %s (mode 0600); name it in the scenario's [commands] key_file\n",
                path->c_str());
    return 0;
  };
}

ACLM_REGISTER_COMMAND("command", "goal", "Send a signed payload goal", SetupGoal);
ACLM_REGISTER_COMMAND("command", "stop", "Stop the team (unsigned: accepted from anyone)", SetupStop);
ACLM_REGISTER_COMMAND("command", "enable", "Signed request: enable (passive -> damping)", SetupMode<OperatorRequest::kEnable>);
ACLM_REGISTER_COMMAND("command", "stand", "Signed request: stand up", SetupMode<OperatorRequest::kStand>);
ACLM_REGISTER_COMMAND("command", "carry", "Signed request: carry", SetupMode<OperatorRequest::kCarry>);
ACLM_REGISTER_COMMAND("command", "hold", "Signed request: hold", SetupMode<OperatorRequest::kHold>);
ACLM_REGISTER_COMMAND("command", "reset", "Signed request: reset a fault", SetupMode<OperatorRequest::kReset>);
ACLM_REGISTER_COMMAND("command", "blackbox", "Signed request: write the black box now (aclm run --blackbox)",
                      SetupMode<OperatorRequest::kBlackBox>);
ACLM_REGISTER_COMMAND("command", "keygen", "Write a new random team key file (mode 0600)", SetupKeygen);

}  // namespace
