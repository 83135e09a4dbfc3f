// Fault counters of an RT loop (fault_counters.h, docs/reliability.md).
#include "aclm/firmware/fault_counters.h"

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

const char* FaultKindName(bool mpc_loop, int kind) noexcept {
  if (mpc_loop) return kind >= 0 && kind < kMpcFaultKinds ? kMpcFaultNames[kind] : "?";
  return kind >= 0 && kind < kBlackBoxFaultBits ? kBlackBoxFaultNames[kind] : "?";
}

void PrintFaultCounters(int loop_id, const FaultTelemetry& c, std::FILE* out) {
  const bool mpc = loop_id == kMpcLoopIdForFaults;
  std::fprintf(out, "%s%s: at %.3f s", mpc ? "mpc" : "wbc-", mpc ? "" : std::to_string(loop_id).c_str(),
               static_cast<double>(c.t_ns) * 1e-9);
  bool any = false;
  for (int k = 0; k < c.kinds && k < kMaxFaultKinds; ++k) {
    const auto i = static_cast<std::size_t>(k);
    if (c.number[i] == 0) continue;
    any = true;
    std::fprintf(out, "\n  %-20s %10lld  last %.3f s, info %d", FaultKindName(mpc, k),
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
