#pragma once
// Fault counters of an RT loop (docs/reliability.md "Fault counters"): per kind how often it
// was seen, when last and with which detail, and the loop's last cause as text — MuJoCo's
// warning[i].number / lastinfo. Robot i's wbc loop counts the black box's fault bits
// (runtime/black_box.h) each cycle; the mpc loop counts its failed, rejected and overrun
// solves. The counts travel to the telemetry thread in TelemetrySlots::faults (lcmt_fault_counters).

#include <cstdint>
#include <cstdio>

#include <map>
#include <string>

#include "aclm/firmware/telemetry.h"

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

// The kind's name for a loop (wbc: the black box's fault names; mpc: kMpcFaultNames).
const char* FaultKindName(bool mpc_loop, int kind) noexcept;

// `aclm doctor --listen`'s lines for one loop: every kind seen (count, last time, info) and
// the last cause. Not RT.
void PrintFaultCounters(int loop_id, const FaultTelemetry& c, std::FILE* out);

// `aclm doctor --listen SECONDS`: subscribes to ACLM_FAULTS_<loop id> on `url` for `seconds`
// and keeps each loop's newest counters (by loop id). False with `error` when LCM cannot start.
bool ListenFaultCounters(const std::string& url, double seconds, std::map<int, FaultTelemetry>* latest,
                         std::string* error);

}  // namespace aclm::firmware
