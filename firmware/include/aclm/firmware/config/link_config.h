#pragma once
// [link] of a scenario file: how the ADMM iterates travel between the coordinator and the
// robots (docs/deployment.md "ADMM between computers"). Header-only, no dependencies.
//
//   transport = "in_process"  the iterates are read in place (one process; the default)
//               "lcm"         every iterate is encoded as its LCM message (lcmt_admm_coupling,
//                             lcmt_admm_iterate), carried by a simulated network with the
//                             faults below, decoded and checked (stamp, sequence) on arrival
// With transport "lcm" and no faults the plans are bit-identical to "in_process".

#include <cstdint>

namespace aclm::firmware {

struct LinkConfig {
  bool lcm = false;            // transport = "lcm"
  double loss = 0.0;           // probability that a message is lost, [0, 1]
  double delay_min = 0.0;      // s: every message's delay is uniform in [delay_min, delay_max]
  double delay_max = 0.0;
  // s: the receiver waits this long after the send (an ADMM iteration's exchange); a message
  // later than that misses its iteration (the receiver keeps the sender's previous one) and
  // is refused as stale when it lands.
  double deadline = 0.002;
  double duplicate = 0.0;      // probability that a message arrives twice (the copy late)
  std::uint64_t seed = 1;      // the faults' random stream
  // A partition: robot `partition_robot` unreachable both ways in [partition_from,
  // partition_to) of run time (−1: none).
  int partition_robot = -1;
  double partition_from = 0.0;
  double partition_to = 0.0;
  // s: a robot the coordinator has not heard from (or that has not heard the coordinator)
  // for longer than this holds the team (every robot in ready: stance, payload held). The
  // default is [safety] plan_stale_after's: planning against a robot's iterate older than a
  // plan may be is planning against a stale plan.
  double silence_after = 0.1;
  // A robot whose recent messages (either way) miss their iteration more often than this
  // share holds the team too: a link that still delivers now and then, but too little for
  // consensus. Measured (docs/deployment.md "Loss and delay"): up to 50 % of the messages
  // missed (random loss) still carries the box, 60 % (loss, or late messages) topples the team
  // within 0.3 s. At 0.4 a 20 %-loss link held the team twice in 25 s (a run of misses lifts
  // the average); at 0.5 it does not. The team carries on below half of it. The share is an
  // exponential average over about the last 32 messages of each channel (≈ 0.1–0.15 s).
  double miss_limit = 0.5;
};

}  // namespace aclm::firmware
