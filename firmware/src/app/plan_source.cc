#include "aclm/firmware/plan_source.h"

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
      std::array<double, 4>& p = payload->pose[static_cast<std::size_t>(k)];
      p[0] = settings_.payload_start[0] + d * dir.x();
      p[1] = settings_.payload_start[1] + d * dir.y();
      p[2] = settings_.payload_start[2] + d * dir.z();
      p[3] = settings_.payload_yaw;
    }
    *info = PlanSolveInfo{};
    return plan->nodes > 0 ? PlanSourceStatus::kOk : PlanSourceStatus::kFailed;
  }

 private:
  ReferenceSourceSettings settings_;
  control::SimpleReference reference_;
};

}  // namespace

std::unique_ptr<PlanSource> MakeReferencePlanSource(const ReferenceSourceSettings& settings,
                                                    const control::RobotNominal* robots, int count) {
  return std::make_unique<ReferencePlanSource>(settings, robots, count);
}

}  // namespace aclm::firmware
