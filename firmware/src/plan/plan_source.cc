#include "aclm/firmware/plan/plan_source.h"

#include <algorithm>
#include <cmath>

namespace aclm::firmware {

namespace {

class ReferencePlanSource final : public PlanSource {
 public:
  ReferencePlanSource(const ReferenceSourceSettings& s, const control::RobotNominal* robots, int count)
      : settings_(s) {
    reference_.Init(s.reference, robots, count);
  }
  const char* name() const noexcept override { return "reference"; }
  int nodes() const noexcept override { return settings_.reference.nodes; }
  double node_dt() const noexcept override { return settings_.reference.node_dt; }

  PlanSourceStatus Compute(const PlanObservation& obs, control::Plan* plan, PayloadPlan* payload,
                           PlanSolveInfo* info) noexcept override {
    // Feedback: where each robot's CoM and feet are (stance feet stay where they stand, future
    // footholds are corrected), then the nodes from t.
    for (int i = 0; i < obs.robots; ++i) {
      const ObservedRobot& r = obs.robot[static_cast<std::size_t>(i)];
      std::array<Eigen::Vector3d, hal::kFeet> feet;
      for (int f = 0; f < hal::kFeet; ++f) {
        const auto k = static_cast<std::size_t>(f);
        feet[k] = Eigen::Vector3d(r.p_WFoot[k][0], r.p_WFoot[k][1], r.p_WFoot[k][2]);
      }
      reference_.SetMeasured(i, obs.t, Eigen::Vector3d(r.p_WCom[0], r.p_WCom[1], r.p_WCom[2]),
                             Eigen::Vector3d(r.v_WCom[0], r.v_WCom[1], r.v_WCom[2]), feet);
    }
    reference_.Fill(obs.t, obs.stamp_ns, plan);
    const Eigen::Vector3d& dir = settings_.reference.walk_direction;
    payload->nodes = plan->nodes;
    for (int k = 0; k < plan->nodes; ++k) {
      const double d = reference_.Distance(plan->t[static_cast<std::size_t>(k)]);
      std::array<double, 6>& p = payload->pose[static_cast<std::size_t>(k)];
      p[0] = settings_.payload_start[0] + d * dir.x();
      p[1] = settings_.payload_start[1] + d * dir.y();
      p[2] = settings_.payload_start[2] + d * dir.z();
      p[3] = settings_.payload_yaw;
      p[4] = 0.0;  // the reference source keeps the payload level
      p[5] = 0.0;
    }
    *info = PlanSolveInfo{};
    return plan->nodes > 0 ? PlanSourceStatus::kOk : PlanSourceStatus::kFailed;
  }

 private:
  ReferenceSourceSettings settings_;
  control::SimpleReference reference_;
};

}  // namespace

namespace {
template <std::size_t N>
bool Finite(const std::array<double, N>& a) noexcept {
  for (const double v : a) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}
}  // namespace

bool RobotPlanFinite(const control::RobotPlan& r, int nodes) noexcept {
  const int n = std::clamp(nodes, 0, control::kPlanMaxNodes);
  for (int k = 0; k < n; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    if (!r.x[kk].allFinite() || !r.u[kk].allFinite()) return false;
    if (r.hand_task && (!r.p_hand[kk].allFinite() || !r.R_hand[kk].allFinite())) return false;
  }
  return std::isfinite(r.q_gripper);
}

bool PlanFinite(const control::Plan& plan, const PayloadPlan& payload, std::uint32_t skip) noexcept {
  if (!std::isfinite(plan.t0)) return false;
  const int nodes = std::clamp(plan.nodes, 0, control::kPlanMaxNodes);
  const int robots = std::clamp(plan.robots, 0, hal::kMaxRobots);
  for (int k = 0; k < nodes; ++k) {
    if (!std::isfinite(plan.t[static_cast<std::size_t>(k)])) return false;
  }
  for (int i = 0; i < robots; ++i) {
    if ((skip >> i) & 1u) continue;
    if (!RobotPlanFinite(plan.robot[static_cast<std::size_t>(i)], nodes)) return false;
  }
  const int pnodes = std::clamp(payload.nodes, 0, control::kPlanMaxNodes);
  for (int k = 0; k < pnodes; ++k) {
    if (!Finite(payload.pose[static_cast<std::size_t>(k)])) return false;
  }
  return true;
}

bool ObservationFinite(const PlanObservation& obs) noexcept {
  if (!std::isfinite(obs.t)) return false;
  const int robots = std::clamp(obs.robots, 0, hal::kMaxRobots);
  for (int i = 0; i < robots; ++i) {
    const ObservedRobot& r = obs.robot[static_cast<std::size_t>(i)];
    if (!Finite(r.p_WB) || !Finite(r.ypr) || !Finite(r.v_WB) || !Finite(r.p_WCom) || !Finite(r.v_WCom) ||
        !Finite(r.p_WHand) || !Finite(r.R_WHand)) {  // R_WHand: the payload's orientation estimate
      return false;
    }
    for (const auto& f : r.p_WFoot) {
      if (!Finite(f)) return false;
    }
    if (r.wrench_valid && !Finite(r.hand_wrench)) return false;
  }
  return true;
}

std::unique_ptr<PlanSource> MakeReferencePlanSource(const ReferenceSourceSettings& settings,
                                                    const control::RobotNominal* robots, int count) {
  return std::make_unique<ReferencePlanSource>(settings, robots, count);
}

}  // namespace aclm::firmware
