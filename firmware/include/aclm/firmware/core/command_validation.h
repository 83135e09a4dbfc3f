#pragma once
// Validation of commands arriving over LCM (goal waypoints, mode requests): finite values,
// ranges, known robot ids, a rate limit. Every refusal has a code and a one-line reason
// that the command thread publishes on ACLM_COMMAND_ACK. No allocation (the command thread
// is non-RT, but validation runs on every message and must not be a way to stall it).

#include <cstdint>

#include "aclm/firmware/core/safety.h"

namespace aclm::firmware {

enum class CommandRefusal : std::int8_t {
  kAccepted = 0,
  kNonFinite = 1,         // a NaN or Inf anywhere
  kOutOfWorkspace = 2,    // goal outside the allowed box / height band
  kSpeedOutOfRange = 3,
  kUnknownRobot = 4,
  kUnknownRequest = 5,
  kRateLimited = 6,       // arrived sooner than min_interval after the last accepted one
  kDuplicate = 7,         // seq not newer than the last accepted one
  kWrongMode = 8,         // not allowed in the team's current mode
  kBadSequence = 9,       // seq outside [1, kMaxCommandSeq] or too far ahead of the last one
  kStale = 10,            // utime too far from the controller's wall clock (a replay, a bad clock)
  kQueueFull = 11,        // valid, but the control side's queue was full: dropped, not acted on
  kDecodeFailed = 12,     // the bytes do not decode as the channel's LCM type
  kIgnored = 13,          // valid, but the plan source cannot act on it (no goal support, no plan yet)
  kBadMac = 14,           // signed, but the MAC does not verify with the team's key (command_auth.h)
  kUnauthenticated = 15,  // a movement command without a MAC where one is required (--hal can)
  kBadSender = 16,        // signed with a sender name that is not valid, or too many senders
  kNotPersisted = 17,     // signed and valid, but its seq could not be stored: not acted on
};
const char* ToString(CommandRefusal r) noexcept;

// Sequence rule (docs/firmware.md "Command sequence numbers"): a sender numbers its commands
// 1, 2, 3, … (one counter per channel). A movement or mode command is accepted only with
//   1 ≤ seq ≤ kMaxCommandSeq, seq > the last accepted seq of its kind, and
//   seq ≤ last + max_seq_jump (a far jump would poison the order: every later command refused);
// and with |utime − the controller's CLOCK_REALTIME| ≤ max_clock_skew_s, so a message
// recorded before a restart cannot be replayed to a fresh controller (which remembers no
// seq). A stop is accepted from anyone with any seq and utime, and never moves the order.
inline constexpr std::int64_t kMaxCommandSeq = std::int64_t{1} << 53;

struct CommandLimits {
  double workspace_min[3] = {-50.0, -50.0, 0.2};  // m, payload goal box (world)
  double workspace_max[3] = {50.0, 50.0, 2.0};
  double max_yaw_change = 6.2831853;   // rad, |goal yaw − current yaw|
  double max_speed = 1.0;              // m/s
  double min_interval = 0.1;           // s between accepted commands of one kind
  int robots = 2;                      // team size (TelemetryService sets it from its config)
  std::int64_t max_seq_jump = 1'000'000;  // largest accepted step over the last seq
  double max_clock_skew_s = 5.0;       // |utime − wall clock| allowed; ≤ 0: not checked
};

struct GoalCommand {
  std::int64_t utime = 0;
  std::int64_t seq = 0;
  double position[3] = {0, 0, 0};
  double yaw = 0.0;
  double max_speed = 0.0;  // 0: the scenario's default
};

struct ModeCommand {
  std::int64_t utime = 0;
  std::int64_t seq = 0;
  int robot = -1;   // -1 team
  int request = 0;  // OperatorRequest value
};

struct ValidationResult {
  CommandRefusal refusal = CommandRefusal::kAccepted;
  char text[120] = {};  // NUL-terminated reason, "" when accepted
  bool ok() const noexcept { return refusal == CommandRefusal::kAccepted; }
};

// Keeps the rate-limit and duplicate state of one command kind.
class CommandValidator {
 public:
  explicit CommandValidator(const CommandLimits& limits) noexcept : limits_(limits) {}
  // `now_s`: receive time on the run's clock (rate limit); `wall_utime`: the controller's
  // CLOCK_REALTIME in µs (freshness of utime); `current_yaw`: the payload's yaw now.
  // `authenticated`: the command arrived signed and CommandAuthenticator has checked its seq
  // per sender, so the order rule here (one order per kind, whoever sent it) is skipped; the
  // value checks, the rate limit and utime still apply.
  ValidationResult ValidateGoal(const GoalCommand& g, double now_s, std::int64_t wall_utime,
                                double current_yaw, bool authenticated = false) noexcept;
  ValidationResult ValidateMode(const ModeCommand& m, double now_s, std::int64_t wall_utime,
                                bool authenticated = false) noexcept;
  // Stops the order state from advancing for a command validated but then not acted on
  // (queue full): the next command may reuse its seq.
  void Unaccept(bool goal) noexcept;

 private:
  struct KindState {
    bool any = false;
    double last_time = 0.0;
    std::int64_t last_seq = 0;
  };
  ValidationResult RateAndOrder(KindState* k, std::int64_t seq, double now_s, bool check_order) noexcept;
  ValidationResult Fresh(std::int64_t utime, std::int64_t wall_utime) const noexcept;

  CommandLimits limits_;
  KindState goal_;
  KindState mode_;
  KindState goal_before_, mode_before_;  // for Unaccept
};

}  // namespace aclm::firmware
