#pragma once
// The safety state machine, per robot and for the team (docs/firmware.md "State machine").
//
//   boot ──hal active──► passive ──enable──► damping ──stand──► stand-up ──done──► ready
//                                              ▲                                   │ ▲
//                                              │ stop (any state)          carry   │ │ hold, stale plan,
//                                              │                                   ▼ │ MPC overruns
//   fault ◄── NaN, joint limit, base tilt, CAN fault ladder, HAL fault ───────── carry
//                                                                (hold also: a robot silent
//                                                                 on the ADMM link)
//     └──reset (causes cleared)──► damping
//
// Team rules: `carry` is entered by every robot together and only when every robot is
// ready and the plan is fresh; a stale plan or too many MPC overruns sends the whole team
// to `ready` (hold stance) — never one robot alone, which would tear the grasp; a fault of
// any robot puts every other robot into `damping` (a teammate that collapses must not be
// fought against) while the faulted robot stays latched in `fault` until reset.
// Step() is an RT entry point: no allocation, no locks; transitions go into a fixed ring.
// Every transition carries its reason as text in a fixed buffer (FormatReason): the robot,
// and for a fault what crossed which limit (`joint limit: robot 0 lf_calf q = -2.712 rad,
// limit -2.700`), or the HAL's own account (the CAN fault ladder's rung).

#include <array>
#include <cstdint>

#include "aclm/base/spsc_ring.h"
#include "aclm/firmware/config/safety_config.h"
#include "aclm/hal/types.h"

namespace aclm::firmware {

enum class Mode : std::uint8_t {
  kBoot = 0,
  kPassive = 1,  // motors in motor mode, zero gains: nothing commanded
  kDamping = 2,  // kp = 0, safe kd, τ = 0
  kStandUp = 3,  // interpolating to the standing pose
  kReady = 4,    // holding stance (WBC, stance-only plan)
  kCarry = 5,    // following the MPC plan
  kFault = 6,    // damping, latched until reset
};
const char* ToString(Mode m) noexcept;

enum class Trigger : std::uint8_t {
  kNone = 0,
  kHalActive = 1,
  kOperatorEnable = 2,
  kOperatorStand = 3,
  kStandUpDone = 4,
  kOperatorCarry = 5,
  kOperatorHold = 6,
  kOperatorStop = 7,
  kOperatorReset = 8,
  kStalePlan = 9,
  kMpcOverruns = 10,
  kNaN = 11,
  kJointLimit = 12,
  kBaseTilt = 13,
  kCanFault = 14,
  kHalFault = 15,
  kTeammateFault = 16,
  kLinkSilent = 17,    // a robot not heard over the ADMM link for longer than [link] silence_after
  kLinkDegraded = 18,  // a robot's ADMM messages miss their iteration more often than [link] miss_limit
};
const char* ToString(Trigger t) noexcept;

enum class OperatorRequest : std::uint8_t {
  kNone = 0, kEnable = 1, kStand = 2, kCarry = 3, kHold = 4, kStop = 5, kReset = 6,
  kBlackBox = 7,  // write the black box now (telemetry thread; never reaches the state machine)
};

// Characters of a transition reason, NUL included (the LCM field lcmt_mode_transition.reason).
inline constexpr int kReasonChars = 192;
// Characters of a HAL's account of its fault, NUL included.
inline constexpr int kHalDetailChars = 160;

// The thresholds: SafetyConfig (config/safety_config.h), the scenario's [safety] table.

// What one robot's WBC cycle reports.
struct RobotSafetyInputs {
  bool hal_active = false;        // HAL lifecycle is active
  bool hal_fault = false;         // HAL lifecycle is fault
  bool can_damping = false;       // the CAN fault ladder latched damping
  bool finite = true;             // state, estimate and command are all finite
  bool joint_limit_exceeded = false;
  double roll = 0.0, pitch = 0.0; // rad, base attitude (estimate)
  bool stand_up_done = false;
  // What the fault reason names (filled by the WBC cycle; trivially copyable, no pointers
  // except to static strings).
  int limit_joint = -1;            // joint beyond its limit (hal::kJointNames), −1 none
  double limit_q = 0.0;            // rad, its measured position
  double limit_bound = 0.0;        // rad, the fault threshold it crossed
  // What was not finite ("state", "base state", "command", "estimate"; "" none): characters,
  // not a pointer, since the inputs cross between processes (runtime/team_bus.h).
  std::array<char, 16> nonfinite_what{};
  std::array<char, kHalDetailChars> hal_detail{};  // the HAL's account of its fault, "" none
};

inline void SetNonfinite(RobotSafetyInputs* in, const char* what) noexcept {
  in->nonfinite_what.fill('\0');
  for (std::size_t k = 0; what != nullptr && what[k] != '\0' && k + 1 < in->nonfinite_what.size(); ++k) {
    in->nonfinite_what[k] = what[k];
  }
}

struct TeamSafetyInputs {
  double plan_age = 0.0;          // s since the state the newest plan was computed from
  bool plan_valid = false;        // a plan has been received at all
  int mpc_consecutive_overruns = 0;
  // The ADMM link (plan/network_link.h): the robot silent longer than the limit (−1: none),
  // its silence and the limit (s), for the reason text.
  int link_silent_robot = -1;
  double link_silent_s = 0.0;
  double link_silence_limit = 0.0;
  int link_degraded_robot = -1;  // the robot whose link is degraded (−1: none), its miss share and the limit
  double link_miss_share = 0.0;
  double link_miss_limit = 0.0;
  OperatorRequest request = OperatorRequest::kNone;
};

struct Transition {
  std::int64_t t_ns = 0;
  std::int8_t robot = -1;  // robot index
  Mode from = Mode::kBoot;
  Mode to = Mode::kBoot;
  Trigger why = Trigger::kNone;
  std::array<char, kReasonChars> reason{};  // NUL-terminated, e.g. "base tilt: robot 1 roll = 0.912 rad, limit 0.800"
};

// Writes the reason of a transition of `robot` caused by `why` into `out` (≤ out_chars − 1
// characters and a NUL). `in` is the robot's inputs for faults, `team` the team's for holds,
// `teammate` the robot whose fault put this one into damping. RT-safe: snprintf into the
// caller's buffer, no allocation (tested under the allocation guard).
void FormatReason(Trigger why, int robot, const RobotSafetyInputs& in, const TeamSafetyInputs& team,
                  const SafetyConfig& config, int teammate, char* out, int out_chars) noexcept;

// The first joint of `s` beyond [q_min − margin, q_max + margin] (−1: none); its position
// and the threshold it crossed go to *q and *bound. RT-safe.
int FirstJointBeyondLimits(const hal::RobotState& s, const double* q_min, const double* q_max,
                           double margin, double* q, double* bound) noexcept;

class TeamSafety {
 public:
  TeamSafety(int robots, const SafetyConfig& config) noexcept;

  // One step at time t for the whole team: updates every robot's mode. RT-safe.
  void Step(std::int64_t t_ns, const TeamSafetyInputs& team,
            const std::array<RobotSafetyInputs, hal::kMaxRobots>& robots) noexcept;

  Mode mode(int robot) const noexcept { return modes_[static_cast<std::size_t>(robot)]; }
  Trigger last_trigger(int robot) const noexcept { return last_[static_cast<std::size_t>(robot)]; }
  // The reason text of the robot's last transition ("" before the first).
  const char* last_reason(int robot) const noexcept { return last_reason_[static_cast<std::size_t>(robot)].data(); }
  int robots() const noexcept { return robots_; }
  // Every robot in `m`.
  bool AllIn(Mode m) const noexcept;

  // Transitions since the last drain, for the log and LCM (consumer: a non-RT thread).
  base::SpscRing<Transition, 256>& transitions() noexcept { return transitions_; }
  std::uint64_t transition_count() const noexcept { return transition_count_; }

 private:
  // `in`/`team`/`teammate`: what the reason text names (FormatReason).
  void Set(std::int64_t t_ns, int robot, Mode to, Trigger why, const RobotSafetyInputs& in,
           const TeamSafetyInputs& team, int teammate = -1) noexcept;
  static Trigger FaultCause(const RobotSafetyInputs& in, const SafetyConfig& cfg) noexcept;

  int robots_;
  SafetyConfig config_;
  std::array<Mode, hal::kMaxRobots> modes_{};
  std::array<Trigger, hal::kMaxRobots> last_{};
  std::array<std::array<char, kReasonChars>, hal::kMaxRobots> last_reason_{};
  base::SpscRing<Transition, 256> transitions_;
  std::uint64_t transition_count_ = 0;
};

// The joint command for a robot in a mode that does not run the WBC (boot, passive,
// damping, fault). Returns false for the modes that need the controller's command.
bool SafetyCommand(Mode m, double damping_kd, hal::RobotCommand* out) noexcept;

}  // namespace aclm::firmware
