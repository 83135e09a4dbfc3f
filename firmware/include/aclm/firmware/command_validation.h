#pragma once
// Validation of commands arriving over LCM (goal waypoints, mode requests): finite values,
// ranges, known robot ids, a rate limit. Every refusal has a code and a one-line reason
// that the command thread publishes on ACLM_COMMAND_ACK. No allocation (the command thread
// is non-RT, but validation runs on every message and must not be a way to stall it).

#include <cstdint>

#include "aclm/firmware/safety.h"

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
};
const char* ToString(CommandRefusal r) noexcept;

struct CommandLimits {
  double workspace_min[3] = {-50.0, -50.0, 0.2};  // m, payload goal box (world)
  double workspace_max[3] = {50.0, 50.0, 2.0};
  double max_yaw_change = 6.2831853;   // rad, |goal yaw − current yaw|
  double max_speed = 1.0;              // m/s
  double min_interval = 0.1;           // s between accepted commands of one kind
  int robots = 2;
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
  // `now_s`: receive time on the run's clock; `current_yaw`: the payload's yaw now.
  ValidationResult ValidateGoal(const GoalCommand& g, double now_s, double current_yaw) noexcept;
  ValidationResult ValidateMode(const ModeCommand& m, double now_s) noexcept;

 private:
  struct KindState {
    bool any = false;
    double last_time = 0.0;
    std::int64_t last_seq = 0;
  };
  ValidationResult RateAndOrder(KindState* k, std::int64_t seq, double now_s) noexcept;

  CommandLimits limits_;
  KindState goal_;
  KindState mode_;
};

}  // namespace aclm::firmware
