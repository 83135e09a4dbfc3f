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
