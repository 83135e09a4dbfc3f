// `aclm doctor --listen`: the fault counters from the telemetry (fault_counters.h).
#include <aclmlcm/lcmt_fault_counters.hpp>
#include <lcm/lcm-cpp.hpp>

#include <algorithm>

#include "aclm/base/periodic_timer.h"
#include "aclm/firmware/core/fault_counters.h"
#include "aclm/firmware/core/lcm_subscription.h"

namespace aclm::firmware {

namespace {

struct FaultReceiver {
  std::map<int, FaultTelemetry>* latest = nullptr;
  void Handle(const aclmlcm::lcmt_fault_counters& m) {
    if (m.kinds < 0 || m.kinds > kMaxFaultKinds) return;
    FaultTelemetry f;
    f.t_ns = m.utime * 1000;
    f.kinds = m.kinds;
    for (int k = 0; k < kMaxFaultKinds; ++k) {
      const auto i = static_cast<std::size_t>(k);
      f.number[i] = m.number[k];
      f.last_t_ns[i] = m.last_utime[k] >= 0 ? m.last_utime[k] * 1000 : -1;
      f.last_info[i] = m.last_info[k];
    }
    f.last_cause_t_ns = m.last_cause_utime >= 0 ? m.last_cause_utime * 1000 : -1;
    for (std::size_t c = 0; c + 1 < f.last_cause.size() && m.last_cause[c] != 0; ++c) {
      f.last_cause[c] = static_cast<char>(m.last_cause[c]);
    }
    (*latest)[m.loop_id] = f;
  }
};

}  // namespace

namespace {
// For `seconds`, or (stop) until *stop and tail_s longer, on one subscription.
bool Listen(const std::string& url, double seconds, const std::atomic<bool>* stop, double tail_s,
            std::map<int, FaultTelemetry>* latest, std::string* error) {
  const auto tail_ns = static_cast<std::int64_t>(tail_s * 1e9);
  std::int64_t tail_end = -1;
  lcm::LCM lcm(url);
  if (!lcm.good()) {
    *error = "LCM provider '" + url + "' did not start";
    return false;
  }
  FaultReceiver rx{latest};
  const LcmSubscription<aclmlcm::lcmt_fault_counters> sub(lcm, std::string(kChannelFaults) + "[0-9]+",
                                                          &FaultReceiver::Handle, &rx);
  const std::int64_t end = base::MonotonicNowNs() + static_cast<std::int64_t>(seconds * 1e9);
  for (std::int64_t now = base::MonotonicNowNs(); now < end; now = base::MonotonicNowNs()) {
    const int ms = static_cast<int>(std::min<std::int64_t>(100, (end - now) / 1'000'000 + 1));
    (void)lcm.handleTimeout(ms);
    if (stop != nullptr && stop->load() && tail_end < 0) tail_end = base::MonotonicNowNs() + tail_ns;
    if (tail_end >= 0 && base::MonotonicNowNs() >= tail_end) break;
  }
  return true;
}

}  // namespace

bool ListenFaultCounters(const std::string& url, double seconds, std::map<int, FaultTelemetry>* latest,
                         std::string* error) {
  return Listen(url, seconds, nullptr, 0.0, latest, error);
}

bool ListenFaultCountersUntil(const std::string& url, const std::atomic<bool>& stop, double tail_s,
                              std::map<int, FaultTelemetry>* latest, std::string* error) {
  return Listen(url, 1e9, &stop, tail_s, latest, error);
}

}  // namespace aclm::firmware
