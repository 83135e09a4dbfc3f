#pragma once
// The robot subproblem of the paper's distributed update (eq. primal-b-i): cost, every
// independent and inter-system constraint as a relaxed barrier, the AL consensus term, and
// the SQP problem interface (see sqp.h). Node contexts hold everything that is constant
// within an SQP iteration: references, contact mode, swing profile samples, the payload's
// latest trajectory (handle positions and frames), the selected foothold regions and the
// consensus target. Allocation-free.

#include <Eigen/Core>
#include <array>

#include "aclm/planning/riccati.h"
#include "aclm/planning/robot_model.h"
#include "aclm/planning/sparse_row.h"
#include "aclm/planning/terrain.h"

namespace aclm::planning {

struct RobotOcpModel {
  RobotParams robot{};
  RobotWeights weights{};
  ConstraintParams constraints{};
  GaitParams gait{};
  double dt = 0.01;
  double rho = 1.0;           // ADMM penalty
  Vec3 arm_nominal_B = Vec3(0.9, 0.0, 0.66);  // nominal handle position in the robot body frame
  Vec3 formation_offset_P = Vec3(1.5, 0.0, 0.0);  // nominal CoM offset in the payload frame
  const Terrain* terrain = nullptr;               // obstacles, foothold regions
};

struct RobotNodeContext {
  double t = 0.0;
  ContactMode mode = kAllStance;
  InputMap map{};
  SwingRef swing{};
  RobotOcpState x_ref = RobotOcpState::Zero();
  RobotOcpInput u_ref = RobotOcpInput::Zero();
  Vec3 p_handle = Vec3::Zero();         // handle position (payload's latest trajectory)
  Mat3 R_handle = Mat3::Identity();     // handle frame → world
  Vec3 r0 = Vec3::Zero();               // payload CoM (formation)
  Mat3 R0 = Mat3::Identity();           // payload frame → world
  std::array<Vec3, kFeet> foot_normal{Vec3::UnitZ(), Vec3::UnitZ(), Vec3::UnitZ(), Vec3::UnitZ()};
  std::array<int, kFeet> region{-1, -1, -1, -1};  // selected foothold region (perceptive)
  Eigen::Matrix<double, 6, 1> al_target = Eigen::Matrix<double, 6, 1>::Zero();  // −(ū + w)
  bool al_active = false;  // false: no consensus term (the robot alone, tests)
};

// Barrier terms of one node at (x, u) into `sink` (values; gradients when the sink wants
// them). Indices address [x (24); u_full (30)].
template <class Sink>
void RobotBarrierTerms(const RobotOcpModel& m, const RobotNodeContext& c, const RobotOcpState& x, const RobotOcpInput& u,
                       Sink& sink);

class RobotProblem {
 public:
  static constexpr int kNx = RobotDims::kNx;
  static constexpr int kNu = RobotDims::kNu;
  static constexpr bool kRobotStructure = true;  // SqpSolver uses RiccatiBackwardRobot
  using State = RobotOcpState;
  using Input = RobotOcpInput;
  using Lq = LqStage<kNx, kNu>;

  // `ctx` has n + 1 entries (node N's context is used for the terminal cost and for the
  // handle position at x_N).
  RobotProblem(const RobotOcpModel* model, const RobotNodeContext* ctx, int n, const State* x_init)
      : m_(model), c_(ctx), n_(n), x_init_(x_init) {}

  double LinearizeStage(int k, const State& x_k, const Input& u_k, const State& x_k1, Lq* lq, double* defect) const;
  double LinearizeTerminal(const State& x_n, Lq* lq) const;
  double EvalStage(int k, const State& x_k, const Input& u_k, const State& x_k1, double* defect) const;
  double EvalTerminal(const State& x_n) const;
  void ApplyStep(int k, const State& x_k_new, const Eigen::Matrix<double, kNu, 1>& du, double alpha,
                 Input* u_k) const;
  const State& InitialState() const { return *x_init_; }

  // Stage cost (tracking + regularization + AL) without barriers, for tests and reports.
  double StageCost(int k, const State& x_k, const Input& u_k) const;
  double BarrierSum(int k, const State& x_k, const Input& u_k) const;
  // Makes u consistent with the node's mode (selection and elimination).
  void Project(int k, const State& x_k, Input* u_k) const;

  const RobotOcpModel& model() const { return *m_; }
  const RobotNodeContext& context(int k) const { return c_[k]; }
  int nodes() const { return n_; }

 private:
  const RobotOcpModel* m_;
  const RobotNodeContext* c_;
  int n_;
  const State* x_init_;
};

}  // namespace aclm::planning
