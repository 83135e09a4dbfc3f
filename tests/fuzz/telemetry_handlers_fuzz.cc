// libFuzzer harness: the TelemetryService's command handlers themselves on raw buffers — the
// code the command thread runs when a message arrives on ACLM_GOAL, ACLM_MODE_REQUEST or
// ACLM_SIGNED_COMMAND (decode, the --hal can signature policy, validation, the queues to the
// control side, the ack). One service per input, opened on memq:// without its threads
// (TelemetryService::Open, HandleCommandBytes), fed a stream of records:
//   [channel byte: 0 goal, 1 mode request, 2 signed command]
//   [flags byte: bits 0..1 the plan source's goal state (0 ready, 1 not yet, 2 unsupported),
//    bit 2 the queues are full beforehand, bit 3 unsigned movement commands are refused]
//   [length byte][length bytes: the LCM message]
// Properties, per record:
//   - exactly one ack, accepted or refused;
//   - the acks match what was queued: accepted = goals queued + mode requests queued +
//     black-box requests + stops latched while the mode queue was full; a refusal queues nothing;
//   - a queued goal is finite, inside the workspace box and the speed limit, and only queued
//     while the plan source acts on goals, and never unsigned when signatures are required;
//   - a queued mode request names a team member (or −1) and a request 1..6; a black-box
//     request (7) sets its flag and is never queued;
//   - a stop that decodes, on the mode channel, naming −1 or a team member, is accepted and
//     latched — whatever its seq, utime, the signature policy or the queue's state.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>

#include <aclmlcm/lcmt_mode_request.hpp>

#include "aclm/firmware/core/signed_command.h"
#include "aclm/firmware/core/telemetry.h"
#include "fuzz_check.h"

namespace fw = aclm::firmware;

namespace {

constexpr std::int64_t kMarkerSeq = -777;  // the entries that fill a queue beforehand
constexpr int kRobots = 3;

fw::TelemetryServiceOptions Options(bool require_signed) {
  fw::TelemetryServiceOptions o;
  o.telemetry.lcm_url = "memq://";
  o.robots = kRobots;
  o.require_signed = require_signed;
  // No rate limit and no clock check: the content, the order state and the queues are what
  // the fuzzer explores (a fuzz input cannot know the wall clock).
  o.limits.min_interval = 0.0;
  o.limits.max_clock_skew_s = 0.0;
  return o;
}

struct Drained {
  int goals = 0, modes = 0;
};

Drained DrainAndCheck(fw::TelemetrySlots* slots, const fw::CommandLimits& limits, int goal_state,
                      bool require_signed, int channel) {
  Drained d;
  fw::GoalCommand g;
  while (slots->goals.Pop(&g) == aclm::base::RtStatus::kOk) {
    if (g.seq == kMarkerSeq) continue;
    ++d.goals;
    FUZZ_CHECK(goal_state == fw::TelemetrySlots::kGoalsReady, "a goal was queued in goal state %d", goal_state);
    FUZZ_CHECK(!(require_signed && channel == 0), "an unsigned goal was queued although signatures are required");
    for (int i = 0; i < 3; ++i) {
      FUZZ_CHECK(std::isfinite(g.position[i]) && g.position[i] >= limits.workspace_min[i] &&
                     g.position[i] <= limits.workspace_max[i],
                 "queued goal position[%d] = %g", i, g.position[i]);
    }
    FUZZ_CHECK(std::isfinite(g.yaw), "queued goal yaw %g", g.yaw);
    FUZZ_CHECK(g.max_speed >= 0.0 && g.max_speed <= limits.max_speed, "queued max_speed %g", g.max_speed);
  }
  fw::ModeCommand m;
  while (slots->mode_requests.Pop(&m) == aclm::base::RtStatus::kOk) {
    if (m.seq == kMarkerSeq) continue;
    ++d.modes;
    FUZZ_CHECK(m.robot >= -1 && m.robot < kRobots, "queued mode request for robot %d", m.robot);
    FUZZ_CHECK(m.request >= 1 && m.request <= 6, "queued mode request %d", m.request);
    FUZZ_CHECK(!(require_signed && channel == 1 && m.request != static_cast<int>(fw::OperatorRequest::kStop)),
               "unsigned request %d was queued although signatures are required", m.request);
  }
  return d;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const char* const kChannels[3] = {fw::kChannelGoal, fw::kChannelModeRequest, fw::kChannelSignedCommand};
  // The policy is fixed per input (the first flags byte), as it is per run.
  const bool require_signed = size >= 2 && (data[1] & 8u) != 0;
  auto slots = std::make_unique<fw::TelemetrySlots>();
  fw::TelemetryServiceOptions options = Options(require_signed);
  fw::TelemetryService service(options, slots.get());
  std::string error;
  FUZZ_CHECK(service.Open(&error), "Open on memq:// failed: %s", error.c_str());
  fw::CommandLimits limits = options.limits;
  limits.robots = kRobots;

  std::size_t at = 0;
  while (at + 3 <= size) {
    const int channel = data[at] % 3;
    const std::uint8_t flags = data[at + 1];
    const std::size_t len = data[at + 2];
    at += 3;
    if (at + len > size) break;
    const std::uint8_t* msg = data + at;
    at += len;

    const int goal_state = (flags & 3u) == 0   ? fw::TelemetrySlots::kGoalsReady
                           : (flags & 3u) == 1 ? fw::TelemetrySlots::kGoalsNotYet
                                               : fw::TelemetrySlots::kGoalsUnsupported;
    slots->goal_state.store(goal_state);
    const bool full = (flags & 4u) != 0;
    if (full) {
      fw::GoalCommand g;
      g.seq = kMarkerSeq;
      while (slots->goals.Push(g) == aclm::base::RtStatus::kOk) {
      }
      fw::ModeCommand m{0, kMarkerSeq, -1, 1};
      while (slots->mode_requests.Push(m) == aclm::base::RtStatus::kOk) {
      }
    }
    const std::uint64_t accepted0 = service.counters().acks_accepted.load();
    const std::uint64_t refused0 = service.counters().acks_refused.load();

    FUZZ_CHECK(service.HandleCommandBytes(kChannels[channel], msg, static_cast<std::uint32_t>(len)),
               "channel %s not handled", kChannels[channel]);

    const std::uint64_t accepted = service.counters().acks_accepted.load() - accepted0;
    const std::uint64_t refused = service.counters().acks_refused.load() - refused0;
    FUZZ_CHECK(accepted + refused == 1, "%llu accepted + %llu refused acks for one message",
               static_cast<unsigned long long>(accepted), static_cast<unsigned long long>(refused));
    const Drained d = DrainAndCheck(slots.get(), limits, goal_state, require_signed, channel);
    const bool stop_latched = slots->stop_requested.exchange(false);
    const bool black_box = slots->black_box_requested.exchange(false);
    const int latched_only = stop_latched && d.modes == 0 ? 1 : 0;  // a stop beside a full queue
    FUZZ_CHECK(static_cast<int>(accepted) == d.goals + d.modes + (black_box ? 1 : 0) + latched_only,
               "acks accepted %llu, queued: %d goal(s), %d mode request(s), black box %d, stop latched %d",
               static_cast<unsigned long long>(accepted), d.goals, d.modes, black_box ? 1 : 0,
               stop_latched ? 1 : 0);
    FUZZ_CHECK(!(full && d.goals + d.modes > 0), "something was queued into a full queue");

    if (channel == 1) {
      aclmlcm::lcmt_mode_request m;
      if (m.decode(msg, 0, static_cast<int>(len)) >= 0 && m.request == static_cast<int>(fw::OperatorRequest::kStop) &&
          m.robot >= -1 && m.robot < kRobots) {
        FUZZ_CHECK(accepted == 1 && stop_latched, "a stop for robot %d (seq %lld) was refused or not latched",
                   m.robot, static_cast<long long>(m.seq));
      }
    }
  }
  return 0;
}
