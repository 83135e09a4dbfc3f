#include "aclm/firmware/plan/mpc_plan_source.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>

#include "aclm/firmware/plan/network_link.h"
#include "aclm/firmware/plan/udp_link.h"
#include "aclm/planning/cbf.h"

namespace aclm::firmware {
namespace {

using planning::PayloadState;
using planning::RobotDims;
using planning::RobotOcpState;

class MpcPlanSource final : public PlanSource, public RobotSide {
 public:
  MpcPlanSource(PlannerScene scene, const MpcSourceSettings& s, std::unique_ptr<NetworkLink> link,
                std::unique_ptr<planning::TeamPlanner> planner, const control::RobotNominal* robots, int count)
      : scene_(std::move(scene)), s_(s), link_(std::move(link)), planner_(std::move(planner)), robots_(count) {
    for (int i = 0; i < count; ++i) nominal_[static_cast<std::size_t>(i)] = robots[i];
    for (int i = 0; i < count; ++i) {
      if (s_.remote != nullptr && s_.remote->remote(i)) (void)planner_->SetRobotRemote(i);
    }
    base_reference_ = scene_.setup.reference;
    inertia_B_ = scene_.setup.team.payload.inertia_B;
    mass_ = scene_.setup.team.payload.mass;
    ref_now_ = base_reference_;
    speeds_ = scene_.speeds;
    governor_ = planning::ReferenceGovernor(scene_.reference_lag);
  }

  const char* name() const noexcept override { return "distributed-mpc"; }
  int nodes() const noexcept override { return std::min(planner_->nodes(), control::kPlanMaxNodes); }
  double node_dt() const noexcept override { return planner_->dt(); }

  PlanSourceStatus Compute(const PlanObservation& obs, control::Plan* plan, PayloadPlan* payload,
                           PlanSolveInfo* info) noexcept override {
    const planning::TeamGeometry& team = scene_.setup.team;
    if (!started_) {
      // The reference leaves the start pose trot_in_place_s after the first solve, on the
      // runtime's gait clock.
      ShiftReference(obs.t + s_.trot_in_place_s - scene_.walk_start);
      started_ = true;
    }
    planning::TeamMeasurement& m = m_;
    m.t = obs.t;
    for (int i = 0; i < robots_; ++i) {
      const ObservedRobot& r = obs.robot[static_cast<std::size_t>(i)];
      RobotOcpState& x = m.robot[static_cast<std::size_t>(i)];
      x.setZero();
      for (int a = 0; a < 3; ++a) {
        x(RobotDims::kR + a) = r.p_WCom[static_cast<std::size_t>(a)];
        x(RobotDims::kV + a) = r.v_WCom[static_cast<std::size_t>(a)];
        x(RobotDims::kTheta + a) = r.ypr[static_cast<std::size_t>(a)];
        for (int f = 0; f < hal::kFeet; ++f)
          x(RobotDims::kP + 3 * f + a) = r.p_WFoot[static_cast<std::size_t>(f)][static_cast<std::size_t>(a)];
      }
      for (int f = 0; f < hal::kFeet; ++f) x(RobotDims::kP + 3 * f + 2) -= s_.foot_radius;
      // The measured yaw on the reference's branch (the estimate's yaw starts in (−π, π]; a
      // robot facing −y whose reference yaw is 3π/2 would otherwise be asked to turn a full
      // circle — the annular platform's first plans).
      {
        RobotOcpState xr;
        planning::RobotReferenceAt(team, i, ref_now_, *scene_.setup.terrain, obs.t, &xr);
        const double yr = xr(RobotDims::kTheta);
        x(RobotDims::kTheta) = yr + std::remainder(x(RobotDims::kTheta) - yr, 2.0 * M_PI);
      }
      if (!x.allFinite()) return Fail(info);
    }
    EstimatePayload(obs, team, &m.payload);
    if (!m.payload.allFinite()) return Fail(info);
    GovernReference(obs.t, m.payload.segment<3>(0));
    if (link_) link_->SetNow(obs.stamp_ns);
    // The robots in their own processes open the window as the ones here do (on the
    // planner's workers, from the same measured state, reference and payload model).
    const std::int64_t solve = planner_->stats().solves + 1;
    if (s_.remote != nullptr) {
      RobotWindow& w = window_;
      w.solve = solve;
      w.stamp_ns = obs.stamp_ns;
      w.t = obs.t;
      w.mode = static_cast<std::int32_t>(planner_->stats().solves == 0 ? planning::WindowMode::kRestart
                                                                       : planning::WindowMode::kShift);
      w.reference = ref_now_;
      w.payload_mass = mass_;  // the planner's (identified, with --identify-payload)
      w.payload_inertia_B = inertia_B_;
      w.R0_start = R0_start_;
      for (int i = 0; i < robots_; ++i) {
        if (!s_.remote->remote(i)) continue;
        w.x_now = m.robot[static_cast<std::size_t>(i)];
        s_.remote->OpenWindow(i, w);
      }
    }
    const planning::AdmmStatus st = planner_->Solve(m);
    const planning::TeamPlanStats& ps = planner_->stats();
    info->couplings_missed = ps.admm.couplings_missed;
    info->iterates_missed = ps.admm.iterates_missed;
    if (s_.remote != nullptr) info->link_silent_robot = s_.remote->SilentRobot(obs.stamp_ns, &info->link_silent_s);
    if (link_) {
      info->link_delay_ns = link_->TakeSolveDelayNs();
      info->link_silent_robot = link_->SilentRobot(&info->link_silent_s);
      info->link_degraded_robot = link_->DegradedRobot(&info->link_miss_share);
    } else if (s_.link != nullptr) {
      info->link_degraded_robot = s_.link->DegradedRobot(&info->link_miss_share);
    }
    info->payload_ns = ps.admm.payload_ns;
    info->robots_ns = ps.admm.robots_ns;
    info->consensus_ns = ps.admm.consensus_ns;
    info->admm_iterations = ps.admm.iterations;
    info->sqp_iterations = ps.admm.iterations * scene_.setup.admm.sqp.max_iterations;
    info->residual = ps.admm.residual;
    info->status = static_cast<std::int32_t>(st);
    if (st == planning::AdmmStatus::kSubproblemFailed) return PlanSourceStatus::kFailed;
    // The plan.
    const int n = nodes();
    plan->stamp_ns = obs.stamp_ns;
    plan->t0 = obs.t;
    plan->nodes = n;
    plan->robots = robots_;
    const double dt = planner_->dt();
    for (int k = 0; k < n; ++k) plan->t[static_cast<std::size_t>(k)] = obs.t + k * dt;
    info->own_slices = 0;
    info->slice_solve = solve;
    info->slice_iteration = ps.admm.iterations - 1;
    for (int i = 0; i < robots_; ++i) {
      control::RobotPlan& rp = plan->robot[static_cast<std::size_t>(i)];
      if (s_.remote != nullptr && s_.remote->remote(i)) {
        // Its slice of the last iteration stays in its process (its solution is there): the
        // receipt says it has it, finite, and its CBF minimum.
        RobotSliceReceipt& r = receipt_[static_cast<std::size_t>(i)];
        if (!s_.remote->TakeReceipt(i, solve, ps.admm.iterations - 1, &r)) return Fail(info);
        info->own_slices |= 1u << i;
      } else if (!FillSlice(i, [&](int k) -> const PayloadState& { return planner_->PayloadX(k); }, R0_start_, &rp)) {
        return Fail(info);
      }
    }
    payload->nodes = n;
    for (int k = 0; k < n; ++k) {
      const PayloadState& x0 = planner_->PayloadX(k);
      payload->pose[static_cast<std::size_t>(k)] = {x0(0), x0(1), x0(2), x0(6), x0(7), x0(8)};
    }
    CalcCbfMinimum(*plan, info);
    return PlanSourceStatus::kOk;
  }

  const NetworkLink* link() const noexcept override { return link_.get(); }
  RobotSide* robot_side() noexcept override { return this; }

  // ---- robot i's side, in its own process (remote_robots.h) ----
  void OpenWindow(int i, const RobotWindow& w) noexcept override {
    if (i < 0 || i >= robots_) return;
    if (w.payload_mass != mass_ || w.payload_inertia_B != inertia_B_) (void)SetPayloadModel(w.payload_mass, w.payload_inertia_B);
    planner_->SetReference(w.reference);
    R0_start_ = w.R0_start;
    (void)planner_->OpenRobotWindow(i, w.t, static_cast<planning::WindowMode>(w.mode), w.solve, w.x_now);
  }
  bool Answer(int i, const planning::IterateStamp& st, const double* coupling) noexcept override {
    return planner_->AnswerRobot(i, st, coupling);
  }
  double* CouplingIn(int i) noexcept override { return planner_->RobotCouplingIn(i); }
  const double* Iterate(int i) const noexcept override { return planner_->RobotIterate(i); }
  int coupling_values() const noexcept override {
    return AdmmWire::Values(planning::LinkDirection::kToRobot, planner_->nodes());
  }
  int iterate_values() const noexcept override {
    return AdmmWire::Values(planning::LinkDirection::kToCoordinator, planner_->nodes());
  }
  int message_nodes() const noexcept override { return planner_->nodes(); }
  double SliceCbfMinimum(int i, const control::RobotPlan& slice) const noexcept override {
    return RobotCbfMinimum(i, slice, nodes());
  }
  bool Slice(int i, control::RobotPlan* out) noexcept override {
    const double* c = planner_->RobotCoupling(i);
    if (c == nullptr) return false;
    // The payload's poses of the coupling it answered: what its contexts' handles came from.
    return FillSlice(i,
                     [&](int k) -> const PayloadState& {
                       PayloadState& x0 = slice_x0_;
                       x0.setZero();
                       x0.segment<3>(0) = Eigen::Map<const planning::Vec3>(c + 6 * k);
                       x0.segment<3>(6) = Eigen::Map<const planning::Vec3>(c + 6 * k + 3);
                       return x0;
                     },
                     R0_start_, out);
  }
  int WorkerGrants(base::ThreadGrant* out, int capacity) const noexcept override {
    return planner_->WorkerGrants(out, capacity);
  }

  bool SetPayloadModel(double mass, const Eigen::Matrix3d& inertia_B) noexcept override {
    if (!planner_->SetPayloadModel(mass, inertia_B)) return false;
    inertia_B_ = inertia_B;  // the momentum estimate below, the robots' windows
    mass_ = mass;
    return true;
  }

  bool PayloadPose(Eigen::Vector3d* p_W0, Eigen::Matrix3d* R_W0) const noexcept override {
    if (!have_prev_) return false;
    *p_W0 = r_prev_;
    *R_W0 = R_prev_;
    return true;
  }

  bool SetGoal(const std::array<double, 3>& position, double yaw, double max_speed, double t_now) noexcept override {
    if (!have_prev_) return false;  // no payload pose yet
    planning::PayloadPose wp[2];
    wp[0].position = r_prev_;
    wp[0].yaw = yaw_prev_;
    wp[1].position = planning::Vec3(position[0], position[1], position[2]);
    wp[1].yaw = yaw_prev_ + std::remainder(yaw - yaw_prev_, 2.0 * M_PI);
    planning::ReferenceParams rp = speeds_;
    if (max_speed > 0.0) rp.linear_speed = std::min(rp.linear_speed, max_speed);
    planning::WaypointReference ref;
    if (!ref.Set(wp, 2, t_now, rp)) return false;
    planner_->SetReference(ref);
    ref_now_ = ref;
    started_ = true;  // the new reference is already on the run's clock
    return true;
  }

 private:
  // PlanSolveInfo::cbf_min_*: the CBF barrier arguments of the solved trajectories (the
  // planner's own radii and α), every node of the horizon; the robots' from the plan's slices
  // (a robot in its own process has its solution there only).
  void CalcCbfMinimum(const control::Plan& plan, PlanSolveInfo* info) const noexcept {
    info->cbf_min_robot = info->cbf_min_payload = std::numeric_limits<double>::infinity();
    info->cbf_min_each_robot.fill(std::numeric_limits<double>::infinity());
    const planning::Terrain* terrain = scene_.setup.terrain;
    if (terrain == nullptr) return;
    const planning::TeamGeometry& team = scene_.setup.team;
    const double alpha = scene_.setup.constraints.cbf_alpha;
    for (int i = 0; i < robots_; ++i) {
      // A robot whose slice is in its own process computed its minimum there (the receipt).
      info->cbf_min_each_robot[static_cast<std::size_t>(i)] =
          (info->own_slices >> i) & 1u ? receipt_[static_cast<std::size_t>(i)].cbf_min
                                       : RobotCbfMinimum(i, plan.robot[static_cast<std::size_t>(i)], plan.nodes);
    }
    for (int o = 0; o < terrain->obstacle_count(); ++o) {
      const planning::Obstacle& ob = terrain->obstacle(o);
      for (int k = 0; k < plan.nodes; ++k) {
        const PayloadState& x0 = planner_->PayloadX(k);
        for (int s = 0; s < team.payload.collision_spheres; ++s) {
          const planning::CbfRow cb =
              planning::CalcCbf(ob, x0.segment<3>(0), x0.segment<3>(3), x0(6),
                                team.payload.collision_offset_B[static_cast<std::size_t>(s)],
                                team.payload.collision_radius, alpha);
          info->cbf_min_payload = std::min(info->cbf_min_payload, cb.b);
        }
      }
    }
    for (int i = 0; i < robots_; ++i) {
      info->cbf_min_robot = std::min(info->cbf_min_robot, info->cbf_min_each_robot[static_cast<std::size_t>(i)]);
    }
  }

  // The smallest CBF argument of robot i's collision spheres along `slice`, every node and
  // obstacle (+inf without obstacles). The same multiply-adds wherever it runs (here, or in
  // robot i's process for its own slice), so the minimum is the same number.
  double RobotCbfMinimum(int i, const control::RobotPlan& slice, int nodes) const noexcept {
    (void)i;
    double m = std::numeric_limits<double>::infinity();
    const planning::Terrain* terrain = scene_.setup.terrain;
    if (terrain == nullptr) return m;
    const planning::TeamGeometry& team = scene_.setup.team;
    const double alpha = scene_.setup.constraints.cbf_alpha;
    for (int o = 0; o < terrain->obstacle_count(); ++o) {
      const planning::Obstacle& ob = terrain->obstacle(o);
      for (int k = 0; k < nodes; ++k) {
        const RobotOcpState& x = slice.x[static_cast<std::size_t>(k)];
        for (int s = 0; s < team.robot.collision_spheres; ++s) {
          const planning::CbfRow cb = planning::CalcCbf(
              ob, x.segment<3>(RobotDims::kR), x.segment<3>(RobotDims::kV), x(RobotDims::kTheta),
              team.robot.collision_offset_B[static_cast<std::size_t>(s)], team.robot.collision_radius, alpha);
          m = std::min(m, cb.b);
        }
      }
    }
    return m;
  }

  // Robot i's plan slice from its solution (the planner's robot i: here, or in its own
  // process) and the payload's pose per node. False when a number is not finite.
  template <class PoseAt>
  bool FillSlice(int i, PoseAt payload_x, const planning::Mat3& R0_start, control::RobotPlan* rp) const noexcept {
    const planning::TeamGeometry& team = scene_.setup.team;
    const auto ii = static_cast<std::size_t>(i);
    const int n = nodes();
    rp->hand_task = true;
    rp->q_gripper = nominal_[ii].q_gripper;
    for (int k = 0; k < n; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      rp->x[kk] = planner_->RobotX(i, k);
      for (int f = 0; f < hal::kFeet; ++f) rp->x[kk](RobotDims::kP + 3 * f + 2) += s_.foot_radius;
      rp->u[kk] = planner_->RobotU(i, k);
      const planning::ContactMode mode = planner_->RobotMode(i, std::min(k, planner_->nodes() - 1));
      for (int f = 0; f < hal::kFeet; ++f) rp->contact[kk][static_cast<std::size_t>(f)] = planning::InStance(mode, f);
      const PayloadState& x0 = payload_x(k);
      rp->p_hand[kk] = planning::HandlePosition(team.payload, x0, i);
      // The hand keeps its grasp orientation relative to the payload (the payload's full
      // planned orientation, not its yaw alone: on a slope the payload tilts).
      rp->R_hand[kk] = planning::RotationFromZyx(x0.segment<3>(6)) * R0_start.transpose() * nominal_[ii].R_hand;
      if (!rp->x[kk].allFinite() || !rp->u[kk].allFinite() || !rp->p_hand[kk].allFinite()) return false;
    }
    return true;
  }

  PlanSourceStatus Fail(PlanSolveInfo* info) noexcept {
    info->status = static_cast<std::int32_t>(planning::AdmmStatus::kSubproblemFailed);
    return PlanSourceStatus::kFailed;
  }

  // The reference waits for a held-up team (PlannerScene::reference_lag, planning::
  // ReferenceGovernor): a time-indexed reference that runs on while obstacles hold the team
  // up pulls the payload toward its far-away point through them, and the tracking cost
  // outgrows the relaxed barriers (docs/results/obstacles.md).
  void GovernReference(double t, const planning::Vec3& r_payload) noexcept {
    if (governor_.Update(t, r_payload, &ref_now_) > 0.0) planner_->SetReference(ref_now_);
  }

  // Every waypoint time moved by `dt` (the reference is rebuilt, allocation-free).
  void ShiftReference(double dt) noexcept {
    planning::WaypointReference ref = base_reference_;
    ref.ShiftTime(dt);
    planner_->SetReference(ref);
    ref_now_ = ref;
  }

  // The payload through the rigid grasp. Orientation: every hand turns with the payload, so
  // hand i gives R0 = R_hand,i · R_hand,i(start)ᵀ · R0(start); the hands' estimates are
  // averaged (chordal mean, projected onto SO(3)). At the first call the payload is taken
  // level with the yaw of the hands' x-y Procrustes fit. Position: the mean of
  // p_hand,i − R0 o_i. Velocity and angular velocity by filtered differences. No allocation.
  void EstimatePayload(const PlanObservation& obs, const planning::TeamGeometry& team, PayloadState* x0) noexcept {
    using planning::Mat3;
    using planning::Vec3;
    auto hand_p = [&](int i) {
      const auto& p = obs.robot[static_cast<std::size_t>(i)].p_WHand;
      return Vec3(p[0], p[1], p[2]);
    };
    auto hand_R = [&](int i) {
      const auto& r = obs.robot[static_cast<std::size_t>(i)].R_WHand;
      Mat3 R;
      R << r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8];
      return R;
    };
    if (!have_prev_) {
      Vec3 ph_mean = Vec3::Zero(), o_mean = Vec3::Zero();
      for (int i = 0; i < robots_; ++i) {
        ph_mean += hand_p(i);
        o_mean += team.payload.handle_B[static_cast<std::size_t>(i)];
      }
      ph_mean /= robots_;
      o_mean /= robots_;
      double sxy = 0.0, sxx = 0.0;  // Procrustes in x-y
      for (int i = 0; i < robots_; ++i) {
        const Vec3 p = hand_p(i) - ph_mean;
        const Vec3 o = team.payload.handle_B[static_cast<std::size_t>(i)] - o_mean;
        sxy += o.x() * p.y() - o.y() * p.x();
        sxx += o.x() * p.x() + o.y() * p.y();
      }
      // One robot: no yaw from positions; 0, then put on the reference's branch below.
      const double yaw = robots_ > 1 ? std::atan2(sxy, sxx) : 0.0;
      R0_start_ = planning::RotZ(yaw);
      for (int i = 0; i < robots_; ++i) hand_R0_[static_cast<std::size_t>(i)] = hand_R(i);
    }
    Mat3 sum = Mat3::Zero();
    for (int i = 0; i < robots_; ++i) sum += hand_R(i) * hand_R0_[static_cast<std::size_t>(i)].transpose() * R0_start_;
    const Eigen::JacobiSVD<Mat3> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Mat3 R0 = svd.matrixU() * svd.matrixV().transpose();
    if (R0.determinant() < 0.0) {
      Mat3 d = Mat3::Identity();
      d(2, 2) = -1.0;
      R0 = svd.matrixU() * d * svd.matrixV().transpose();
    }
    // ZYX angles [yaw, pitch, roll], yaw unwrapped against the previous estimate.
    const double pitch = std::asin(std::clamp(-R0(2, 0), -1.0, 1.0));
    const double roll = std::atan2(R0(2, 1), R0(2, 2));
    double yaw = std::atan2(R0(1, 0), R0(0, 0));
    if (have_prev_) {
      yaw = yaw_prev_ + std::remainder(yaw - yaw_prev_, 2.0 * M_PI);
    } else {
      // The first estimate on the reference's branch (see the robots' yaw above).
      planning::PayloadState xr;
      planning::PayloadReferenceAt(team, ref_now_, *scene_.setup.terrain, obs.t, &xr);
      yaw = xr(6) + std::remainder(yaw - xr(6), 2.0 * M_PI);
    }
    Vec3 r0 = Vec3::Zero();
    for (int i = 0; i < robots_; ++i) r0 += hand_p(i) - R0 * team.payload.handle_B[static_cast<std::size_t>(i)];
    r0 /= robots_;
    x0->setZero();
    x0->segment<3>(0) = r0;
    x0->segment<3>(6) = Vec3(yaw, pitch, roll);
    if (have_prev_ && obs.t > t_prev_ + 1e-6) {
      const double h = obs.t - t_prev_;
      const double a = 0.3;  // first-order filter on the differences
      v_ = (1.0 - a) * v_ + a * (r0 - r_prev_) / h;
      const Mat3 dR = R0 * R_prev_.transpose();
      const Eigen::AngleAxisd aa(dR);
      w_ = (1.0 - a) * w_ + a * (aa.angle() / h) * aa.axis();
    }
    x0->segment<3>(3) = v_;
    // Angular momentum about the CoM, world: R I_B Rᵀ ω.
    x0->segment<3>(9) = R0 * inertia_B_ * R0.transpose() * w_;
    if (!x0->allFinite()) return;  // the caller refuses the solve; the filters keep their state
    r_prev_ = r0;
    R_prev_ = R0;
    yaw_prev_ = yaw;
    t_prev_ = obs.t;
    have_prev_ = true;
  }

  PlannerScene scene_;
  std::array<RobotSliceReceipt, hal::kMaxRobots> receipt_{};  // the last solve's, of the robots in their own processes
  MpcSourceSettings s_;
  std::unique_ptr<NetworkLink> link_;  // before planner_: the planner holds a pointer to it
  std::unique_ptr<planning::TeamPlanner> planner_;
  int robots_;
  std::array<control::RobotNominal, hal::kMaxRobots> nominal_{};
  planning::WaypointReference base_reference_;
  planning::WaypointReference ref_now_;  // what the planner was last given
  planning::ReferenceParams speeds_;
  planning::TeamMeasurement m_;
  RobotWindow window_;     // the window the robots in other processes are told (coordinator)
  PayloadState slice_x0_ = PayloadState::Zero();  // scratch of Slice (robot side)
  bool started_ = false;
  bool have_prev_ = false;
  planning::ReferenceGovernor governor_;
  double t_prev_ = 0.0, yaw_prev_ = 0.0;
  planning::Vec3 r_prev_ = planning::Vec3::Zero(), v_ = planning::Vec3::Zero(), w_ = planning::Vec3::Zero();
  planning::Mat3 R_prev_ = planning::Mat3::Identity(), R0_start_ = planning::Mat3::Identity();
  planning::Mat3 inertia_B_ = planning::Mat3::Identity();  // the planner's payload inertia (SetPayloadModel)
  double mass_ = 0.0;                                       // and mass
  std::array<planning::Mat3, hal::kMaxRobots> hand_R0_{};
};

}  // namespace

std::unique_ptr<PlanSource> MakeMpcPlanSource(PlannerScene scene, const MpcSourceSettings& settings,
                                              const control::RobotNominal* robots, int count, std::string* error) {
  if (count != scene.setup.team.robots) {
    *error = "the team has " + std::to_string(count) + " robots, the planner " + std::to_string(scene.setup.team.robots);
    return nullptr;
  }
  std::unique_ptr<NetworkLink> link;
  if (settings.link != nullptr) {
    if (scene.link.lcm) {
      *error = "[link] transport = \"lcm\" (the simulated network) and robots in their own processes cannot be combined";
      return nullptr;
    }
    if (scene.setup.solver != planning::SolverKind::kDistributed) {
      *error = "robots in their own processes need the distributed solver";
      return nullptr;
    }
    scene.setup.link = settings.link;
  } else if (scene.link.lcm) {
    if (scene.setup.solver != planning::SolverKind::kDistributed) {
      *error = "[link] transport = \"lcm\" needs the distributed solver";
      return nullptr;
    }
    link = std::make_unique<NetworkLink>(scene.link, count, scene.setup.nodes);
    scene.setup.link = link.get();
  }
  auto planner = planning::MakeTeamPlanner(scene.setup, error);
  if (!planner) return nullptr;
  return std::make_unique<MpcPlanSource>(std::move(scene), settings, std::move(link), std::move(planner), robots, count);
}

}  // namespace aclm::firmware
