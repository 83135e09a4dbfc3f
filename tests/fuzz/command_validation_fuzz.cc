// libFuzzer harness: the LCM command surface on raw buffers — the bytes are decoded as the
// command thread does (lcmt_goal_command / lcmt_mode_request) and validated by one
// CommandValidator across the whole input (a stream of messages, so the order state is
// exercised). Properties: an accepted goal is finite, inside the workspace box, within the
// speed limit and has 1 ≤ seq ≤ 2^53; accepted goal seqs strictly increase; a team stop
// (robot −1) is always accepted, whatever its seq and utime; a non-stop request names the
// team; every refusal carries a reason.
#include <cmath>
#include <cstdint>
#include <cstring>

#include <aclmlcm/lcmt_goal_command.hpp>
#include <aclmlcm/lcmt_mode_request.hpp>

#include "aclm/firmware/core/command_validation.h"
#include "fuzz_check.h"

namespace fw = aclm::firmware;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fw::CommandLimits limits;
  limits.robots = 4;
  fw::CommandValidator v(limits);
  const std::int64_t wall_utime = 1'800'000'000'000'000;
  double now = 0.0;
  std::int64_t last_goal_seq = 0;
  // Records: [kind byte][length byte][length bytes of LCM payload], repeated.
  std::size_t at = 0;
  while (at + 2 <= size) {
    const std::uint8_t kind = data[at];
    const std::size_t len = data[at + 1];
    at += 2;
    if (at + len > size) break;
    const std::uint8_t* msg = data + at;
    at += len;
    now += 0.2;  // past the rate limit: order and content are what is checked
    if ((kind & 1u) == 0) {
      aclmlcm::lcmt_goal_command g;
      if (g.decode(msg, 0, static_cast<int>(len)) < 0) continue;
      fw::GoalCommand c;
      c.utime = g.utime;
      c.seq = g.seq;
      for (int i = 0; i < 3; ++i) c.position[i] = g.position[i];
      c.yaw = g.yaw;
      c.max_speed = g.max_speed;
      const fw::ValidationResult r = v.ValidateGoal(c, now, wall_utime, 0.0);
      if (!r.ok()) {
        FUZZ_CHECK(r.text[0] != '\0', "a refusal without a reason (code %d)", static_cast<int>(r.refusal));
        continue;
      }
      for (int i = 0; i < 3; ++i) {
        FUZZ_CHECK(std::isfinite(c.position[i]) && c.position[i] >= limits.workspace_min[i] &&
                       c.position[i] <= limits.workspace_max[i],
                   "accepted goal position[%d] = %g", i, c.position[i]);
      }
      FUZZ_CHECK(std::isfinite(c.yaw) && std::fabs(c.yaw) <= limits.max_yaw_change, "accepted yaw %g", c.yaw);
      FUZZ_CHECK(c.max_speed >= 0.0 && c.max_speed <= limits.max_speed, "accepted max_speed %g", c.max_speed);
      FUZZ_CHECK(c.seq >= 1 && c.seq <= fw::kMaxCommandSeq, "accepted seq %lld", static_cast<long long>(c.seq));
      FUZZ_CHECK(c.seq > last_goal_seq, "seq %lld accepted after %lld", static_cast<long long>(c.seq),
                 static_cast<long long>(last_goal_seq));
      FUZZ_CHECK(std::fabs(static_cast<double>(c.utime - wall_utime)) <= limits.max_clock_skew_s * 1e6,
                 "accepted a stale utime %lld", static_cast<long long>(c.utime));
      last_goal_seq = c.seq;
    } else {
      aclmlcm::lcmt_mode_request m;
      if (m.decode(msg, 0, static_cast<int>(len)) < 0) continue;
      const fw::ModeCommand c{m.utime, m.seq, m.robot, m.request};
      const fw::ValidationResult r = v.ValidateMode(c, now, wall_utime);
      if (c.robot == -1 && c.request == static_cast<int>(fw::OperatorRequest::kStop)) {
        FUZZ_CHECK(r.ok(), "a team stop was refused: %s", r.text);
      }
      if (r.ok() && c.request != static_cast<int>(fw::OperatorRequest::kStop)) {
        FUZZ_CHECK(c.robot == -1, "a non-stop request for robot %d accepted", c.robot);
      }
    }
  }
  return 0;
}
