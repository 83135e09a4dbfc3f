// The payload identification loop of the runtime (runtime/payload_id_loop.h).
#include "aclm/firmware/runtime/payload_id_loop.h"

#include <algorithm>

#include "aclm/base/periodic_timer.h"
#include "aclm/firmware/runtime/lockstep.h"

namespace aclm::firmware {

namespace est = control::estimation;

namespace {
void Process(PayloadIdLoop* L, const PayloadIdSampleMsg& m) noexcept {
  est::PayloadIdSample s;
  s.t = m.t;
  s.robots = m.robots;
  s.valid = m.valid;
  s.p_W0 = Eigen::Vector3d(m.p_W0[0], m.p_W0[1], m.p_W0[2]);
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) s.R_W0(a, b) = m.R_W0[static_cast<std::size_t>(3 * a + b)];
  }
  for (int i = 0; i < std::clamp(m.robots, 0, hal::kMaxRobots); ++i) {
    const auto ii = static_cast<std::size_t>(i);
    s.p_WHand[ii] = Eigen::Vector3d(m.p_WHand[ii][0], m.p_WHand[ii][1], m.p_WHand[ii][2]);
    for (int a = 0; a < 6; ++a) s.wrench_on_robot_W[ii](a) = m.wrench_on_robot_W[ii][static_cast<std::size_t>(a)];
  }
  est::PayloadIdEstimate e;
  const std::int64_t c0 = base::ThreadCpuNowNs();
  const est::PayloadIdStatus st = L->identifier->Update(s, &e);
  L->ns_max = std::max(L->ns_max, base::ThreadCpuNowNs() - c0);
  ++L->processed;
  if (st == est::PayloadIdStatus::kOk) {
    ++L->used;
    if (L->first_held_t < 0.0) L->first_held_t = s.t;
    if (L->identified_t < 0.0 && e.mass_identified) L->identified_t = s.t;
    if (!L->have_report && s.t >= L->first_held_t + L->config.report_after_s) {
      L->at_report = e;
      L->have_report = true;
    }
  } else if (st == est::PayloadIdStatus::kInvalid) {
    ++L->invalid;
  } else if (st == est::PayloadIdStatus::kNonFinite) {
    ++L->refused;
  }
  L->estimate_out.Write(e);
}
}  // namespace

void RunPayloadId(PayloadIdLoop* L) noexcept {
  std::uint32_t seen = L->wake.generation();
  for (;;) {
    PayloadIdSampleMsg s;
    while (L->samples.Pop(&s) == base::RtStatus::kOk) {
      Process(L, s);
      if (L->config.lockstep) L->done.Arrive();
    }
    if (L->stop.load(std::memory_order_acquire)) break;
    const timespec dl = LockstepDeadline(0.1);
    (void)L->wake.WaitForChange(seen, &dl);
    seen = L->wake.generation();
  }
}

}  // namespace aclm::firmware
