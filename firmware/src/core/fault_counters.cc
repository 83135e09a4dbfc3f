// Fault counters of an RT loop (fault_counters.h, docs/reliability.md).
#include "aclm/firmware/core/fault_counters.h"

#include <array>
#include <cstdio>
#include <string>

#include "aclm/firmware/runtime/black_box.h"

namespace aclm::firmware {

void CountFault(int kind, std::int64_t t_ns, std::int32_t info, const char* cause, FaultTelemetry* c) noexcept {
  if (kind < 0 || kind >= kMaxFaultKinds) return;
  const auto k = static_cast<std::size_t>(kind);
  ++c->number[k];
  c->last_t_ns[k] = t_ns;
  c->last_info[k] = info;
  c->t_ns = t_ns;
  if (cause != nullptr) {
    c->last_cause_t_ns = t_ns;
    std::snprintf(c->last_cause.data(), c->last_cause.size(), "%s", cause);
  }
}

void CountWbcFaults(std::uint32_t faults, const WbcFaultDetail& d, std::int64_t t_ns, FaultTelemetry* c) noexcept {
  c->kinds = static_cast<std::int8_t>(kBlackBoxFaultBits);
  c->t_ns = t_ns;
  for (int b = 0; b < kBlackBoxFaultBits; ++b) {
    if ((faults & (1u << b)) == 0) continue;
    std::array<char, kFaultCauseChars> cause{};
    std::int32_t info = -1;
    switch (1u << b) {
      case kBbJointLimit:
        info = d.limit_joint;
        std::snprintf(cause.data(), cause.size(), "joint_limit: joint %d at %.3f rad, limit %.3f rad", d.limit_joint,
                      d.limit_q, d.limit_bound);
        break;
      case kBbWbcFallback:
        info = d.wbc_status;
        std::snprintf(cause.data(), cause.size(), "wbc_fallback: WBC status %d", d.wbc_status);
        break;
      case kBbEstimatorFault:
        info = d.est_status;
        std::snprintf(cause.data(), cause.size(), "estimator_fault: estimator status %d", d.est_status);
        break;
      case kBbHalError:
        info = d.hal_status;
        std::snprintf(cause.data(), cause.size(), "hal_error: HAL status %d", d.hal_status);
        break;
      case kBbHalFault:
      case kBbCanDamping:
        std::snprintf(cause.data(), cause.size(), "%s: %s", kBlackBoxFaultNames[b],
                      d.hal_detail != nullptr && d.hal_detail[0] != '\0' ? d.hal_detail : "-");
        break;
      case kBbStateNonFinite:
        std::snprintf(cause.data(), cause.size(), "state_nonfinite: the HAL's reading held a NaN/Inf");
        break;
      case kBbBaseNonFinite:
        std::snprintf(cause.data(), cause.size(), "base_nonfinite: the base state held a NaN/Inf (no WBC step)");
        break;
      case kBbCommandNonFinite:
        std::snprintf(cause.data(), cause.size(), "command_nonfinite: the command held a NaN/Inf; damping was sent");
        break;
      case kBbEstimateNonFinite:
        std::snprintf(cause.data(), cause.size(), "estimate_nonfinite: the estimated position held a NaN/Inf");
        break;
      default:
        std::snprintf(cause.data(), cause.size(), "%s", kBlackBoxFaultNames[b]);
        break;
    }
    CountFault(b, t_ns, info, cause.data(), c);
  }
}

namespace {

// Each kind's running total in `c` and the motor or bus that holds the largest share of it
// (the kind's info: which one is in trouble; -1 for the robot-wide kinds).
struct CanKindNow {
  std::uint64_t total = 0;
  std::int32_t worst = -1;
  std::uint64_t worst_value = 0;
  void Add(std::uint64_t v, int who) noexcept {
    total += v;
    if (v > worst_value) {
      worst_value = v;
      worst = who;
    }
  }
};

}  // namespace

bool CountCanFaults(const hal::can::CanCounters& now, std::int64_t t_ns, CanFaultTotals* previous,
                    FaultTelemetry* c) noexcept {
  std::array<CanKindNow, kCanFaultKinds> k{};
  for (int m = 0; m < hal::can::kMaxMotors; ++m) {
    const hal::can::CanMotorCounters& mc = now.motor[static_cast<std::size_t>(m)];
    k[kCanFaultMissingReply].Add(mc.missing, m);
    k[kCanFaultCommandClamped].Add(mc.clamped, m);
  }
  for (int b = 0; b < hal::can::kMaxBuses; ++b) {
    const hal::can::CanBusCounters& bc = now.bus[static_cast<std::size_t>(b)];
    k[kCanFaultBusOff].Add(bc.bus_off_events, b);
    k[kCanFaultDeadlineMiss].Add(bc.deadline_misses, b);
    k[kCanFaultRxMalformed].Add(bc.rx_wrong_length + bc.rx_unknown_id + bc.rx_bad_frame, b);
    k[kCanFaultRxLate].Add(bc.rx_late, b);
    k[kCanFaultRxConflicting].Add(bc.rx_conflicting, b);
    k[kCanFaultTxFailure].Add(bc.tx_enobufs + bc.tx_errors, b);
    k[kCanFaultErrorFrame].Add(bc.error_frames, b);
  }
  k[kCanFaultDamping].Add(now.damping_entries, now.fault_motor);
  k[kCanFaultDualMismatch].Add(now.dual_mismatches, -1);
  k[kCanFaultWatchdogReentry].Add(now.watchdog_reentries, -1);
  k[kCanFaultImuMissing].Add(now.imu_missing, -1);
  k[kCanFaultImuRejected].Add(now.imu_seq_mismatch + now.imu_bad_quaternion + now.imu_frozen + now.imu_unrequested,
                             -1);
  k[kCanFaultHandshakeTimeout].Add(now.handshake_timeouts, -1);
  k[kCanFaultInvalidCommand].Add(now.invalid_commands, -1);

  c->kinds = static_cast<std::int8_t>(kCanFaultKinds);
  c->t_ns = t_ns;
  bool any = false;
  for (int i = 0; i < kCanFaultKinds; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const std::uint64_t was = previous->total[u];
    const std::uint64_t is = k[u].total;
    previous->total[u] = is;
    // A counter that went down was reset (the ladder's counters restart on activation):
    // the new total is all new.
    const std::uint64_t added = is >= was ? is - was : is;
    if (added == 0) continue;
    any = true;
    c->number[u] += static_cast<std::int64_t>(added);
    c->last_t_ns[u] = t_ns;
    c->last_info[u] = k[u].worst;
    c->last_cause_t_ns = t_ns;
    if (i == kCanFaultDamping && now.fault_detail[0] != '\0') {
      std::snprintf(c->last_cause.data(), c->last_cause.size(), "damping: %s", now.fault_detail.data());
    } else {
      std::snprintf(c->last_cause.data(), c->last_cause.size(), "%s: +%llu (total %llu), info %d", kCanFaultNames[i],
                    static_cast<unsigned long long>(added), static_cast<unsigned long long>(is), k[u].worst);
    }
  }
  return any;
}

std::string FaultLoopName(int loop_id) {
  if (loop_id == kMpcLoopIdForFaults) return "mpc";
  if (loop_id >= kCanLoopIdBase && loop_id < kCanLoopIdBase + hal::kMaxRobots) {
    return "can-" + std::to_string(loop_id - kCanLoopIdBase);
  }
  return "wbc-" + std::to_string(loop_id);
}

const char* FaultKindName(int loop_id, int kind) noexcept {
  if (loop_id == kMpcLoopIdForFaults) return kind >= 0 && kind < kMpcFaultKinds ? kMpcFaultNames[kind] : "?";
  if (loop_id >= kCanLoopIdBase && loop_id < kCanLoopIdBase + hal::kMaxRobots) {
    return kind >= 0 && kind < kCanFaultKinds ? kCanFaultNames[kind] : "?";
  }
  return kind >= 0 && kind < kBlackBoxFaultBits ? kBlackBoxFaultNames[kind] : "?";
}

void PrintFaultCounters(int loop_id, const FaultTelemetry& c, std::FILE* out) {
  std::fprintf(out, "%s: at %.3f s", FaultLoopName(loop_id).c_str(), static_cast<double>(c.t_ns) * 1e-9);
  bool any = false;
  for (int k = 0; k < c.kinds && k < kMaxFaultKinds; ++k) {
    const auto i = static_cast<std::size_t>(k);
    if (c.number[i] == 0) continue;
    any = true;
    std::fprintf(out, "\n  %-20s %10lld  last %.3f s, info %d", FaultKindName(loop_id, k),
                 static_cast<long long>(c.number[i]), static_cast<double>(c.last_t_ns[i]) * 1e-9, c.last_info[i]);
  }
  if (!any) std::fprintf(out, ", no faults");
  if (c.last_cause_t_ns >= 0) {
    std::fprintf(out, "\n  last cause at %.3f s: %s", static_cast<double>(c.last_cause_t_ns) * 1e-9,
                 c.last_cause.data());
  }
  std::fprintf(out, "\n");
}

}  // namespace aclm::firmware
