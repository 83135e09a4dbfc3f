#pragma once
// Fault counters of an RT loop (docs/reliability.md "Fault counters"): per kind how often it
// was seen, when last and with which detail, and the loop's last cause as text — MuJoCo's
// warning[i].number / lastinfo. Robot i's wbc loop counts the black box's fault bits
// (runtime/black_box.h) each cycle; the mpc loop counts its failed, rejected and overrun
// solves; with --hal can robot i's wbc loop also counts its CAN backend's events (missing
// replies, bus-off, malformed or conflicting frames, ...) as loop "can-i". The counts travel
// to the telemetry thread in TelemetrySlots::faults (lcmt_fault_counters).

#include <array>
#include <atomic>
#include <cstdint>
#include <cstdio>

#include <map>
#include <string>

#include "aclm/firmware/core/telemetry.h"
#include "aclm/hal/can/can_backend.h"

namespace aclm::firmware {

// The mpc loop's kinds (FaultTelemetry indices).
enum MpcFaultKind : int { kMpcFaultSolveFailed = 0, kMpcFaultRejectedPlan, kMpcFaultRejectedObservation,
                          kMpcFaultOverrun, kMpcFaultKinds };
inline constexpr const char* kMpcFaultNames[kMpcFaultKinds] = {"solve_failed", "rejected_plan",
                                                               "rejected_observation", "overrun"};

// Counts one occurrence of `kind` at run time `t_ns` with `info`; `cause` (may be null) becomes
// the loop's last cause. RT-safe: no allocation (snprintf into the fixed array).
void CountFault(int kind, std::int64_t t_ns, std::int32_t info, const char* cause, FaultTelemetry* c) noexcept;

// What a wbc cycle knows about its faults (the cause text and each kind's info).
struct WbcFaultDetail {
  int limit_joint = -1;                 // joint_limit: the joint, its value and the bound
  double limit_q = 0.0, limit_bound = 0.0;
  std::int32_t wbc_status = 0, est_status = 0, hal_status = 0;
  const char* hal_detail = nullptr;     // hal_fault / can_damping: the HAL's account (the CAN rung)
};

// Counts every fault bit of a wbc cycle (runtime/black_box.h's BlackBoxFault) at `t_ns`; the
// last set bit's text becomes the last cause. RT-safe.
void CountWbcFaults(std::uint32_t faults, const WbcFaultDetail& d, std::int64_t t_ns, FaultTelemetry* c) noexcept;

// The telemetry loop id of the mpc loop (runtime/mpc_loop.h's kMpcLoopId).
inline constexpr int kMpcLoopIdForFaults = 16;
// Robot i's CAN backend counts as loop kCanLoopIdBase + i (fault counters only; it runs in
// robot i's wbc loop, which counts it after each Write).
inline constexpr int kCanLoopIdBase = kMpcLoopIdForFaults + 2;
static_assert(kCanLoopIdBase + hal::kMaxRobots <= kMaxLoops, "telemetry.h kMaxLoops: room for the can-i loops");

// The CAN backend's kinds (CanCounters, docs/can.md "The fault ladder"). Each is a count of
// events the backend saw; `damping` is the ladder latching (the wbc loop's can_damping).
enum CanFaultKind : int {
  kCanFaultMissingReply = 0,  // a motor's reply missing in a tick (Σ CanMotorCounters::missing); info motor
  kCanFaultDamping,           // the ladder latched damping; cause: its rung (CanCounters::fault_detail)
  kCanFaultDualMismatch,      // ticks with a dual-motor joint out of tolerance
  kCanFaultBusOff,            // bus-off error frames; info bus
  kCanFaultDeadlineMiss,      // ticks that ended at a bus's deadline with replies missing; info bus
  kCanFaultRxMalformed,       // wrong DLC, unknown id, not a can_frame; info bus
  kCanFaultRxLate,            // replies after their tick's deadline; info bus
  kCanFaultRxConflicting,     // a second, different reply from one motor in a tick (spoofed); info bus
  kCanFaultTxFailure,         // ENOBUFS and other send failures; info bus
  kCanFaultErrorFrame,        // CAN error frames; info bus
  kCanFaultWatchdogReentry,   // motors sent enter-motor-mode again after a send gap
  kCanFaultImuMissing,        // IMU samples missing
  kCanFaultImuRejected,       // IMU samples rejected: seq mismatch, bad quaternion, frozen, unrequested
  kCanFaultHandshakeTimeout,  // Activate() timed out
  kCanFaultInvalidCommand,    // Write() refused a command (non-finite, negative gains)
  kCanFaultCommandClamped,    // commands clamped to a motor's range; info motor
  kCanFaultKinds
};
static_assert(kCanFaultKinds <= kMaxFaultKinds);
inline constexpr const char* kCanFaultNames[kCanFaultKinds] = {
    "missing_reply", "damping",   "dual_mismatch",    "bus_off",     "deadline_miss",     "rx_malformed",
    "rx_late",       "rx_conflicting", "tx_failure", "error_frame", "watchdog_reentry", "imu_missing",
    "imu_rejected",  "handshake_timeout", "invalid_command", "command_clamped"};

// The running totals of the kinds above in a CanCounters, and which motor or bus added most
// since `previous` (the kind's info). CountCanFaults keeps the previous totals.
struct CanFaultTotals {
  std::array<std::uint64_t, kCanFaultKinds> total{};
};

// Counts what robot `robot`'s backend added to its counters since `previous` at `t_ns` and
// stores the new totals in `previous`; the cause names the kind, the motor or bus and the
// count (the ladder's rung for damping). True when anything was added. RT-safe: no allocation.
bool CountCanFaults(const hal::can::CanCounters& now, std::int64_t t_ns, CanFaultTotals* previous,
                    FaultTelemetry* c) noexcept;

// The loop's name for `aclm doctor` ("wbc-0", "mpc", "can-1") and a kind's name in it.
std::string FaultLoopName(int loop_id);
const char* FaultKindName(int loop_id, int kind) noexcept;

// `aclm doctor --listen`'s lines for one loop: every kind seen (count, last time, info) and
// the last cause. Not RT.
void PrintFaultCounters(int loop_id, const FaultTelemetry& c, std::FILE* out);

// `aclm doctor --listen SECONDS`: subscribes to ACLM_FAULTS_<loop id> on `url` for `seconds`
// and keeps each loop's newest counters (by loop id). False with `error` when LCM cannot start.
bool ListenFaultCounters(const std::string& url, double seconds, std::map<int, FaultTelemetry>* latest,
                         std::string* error);
// The same on one subscription until *stop is set, then `tail_s` longer (what was sent just
// before the stop still arrives): no gap between listening windows in which a message is lost.
bool ListenFaultCountersUntil(const std::string& url, const std::atomic<bool>& stop, double tail_s,
                              std::map<int, FaultTelemetry>* latest, std::string* error);

}  // namespace aclm::firmware
