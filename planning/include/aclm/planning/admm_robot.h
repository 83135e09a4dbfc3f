#pragma once
// Robot i's side of consensus ADMM (admm.h): everything robot i's computer holds and does,
// reading only the couplings it receives (admm_link.h). It owns its subproblem — model, node
// contexts, SQP workspace and iterate — and opens every window itself: it shifts its own warm
// start, refills its own contexts (reference, gait, footholds and their regions, handle poses
// from the payload poses the coordinator sent) from its own measured state, and re-zeroes the
// inputs the new contact modes eliminate. Per ADMM iteration it applies the coupling, solves
// and packs its iterate. The coordinator's side (payload subproblem, duals, consensus) is
// AdmmTeam; in one process AdmmTeam runs R of these on its worker pool, and on a robot's own
// computer one of them answers the coordinator's messages.
//
// Fixed-size, set up once; every member function after set-up is allocation-free.

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstdint>

#include "aclm/base/periodic_timer.h"
#include "aclm/planning/admm_link.h"
#include "aclm/planning/reference.h"
#include "aclm/planning/sqp.h"

namespace aclm::planning {

// Time-shift warm start of one trajectory (paper sec. "Warm-Start for Distributed MPC"):
// a[k] ← a(t_k + shift·dt), linearly interpolated when shift is not an integer (exact copy
// when it is); beyond the end the last element repeats. Allocation-free (in place, forward).
template <class T, std::size_t M>
void ShiftTrajectory(std::array<T, M>* a, double shift_nodes) {
  if (shift_nodes <= 0.0) return;
  const int last = static_cast<int>(M) - 1;
  const int s = static_cast<int>(std::floor(shift_nodes));
  const double frac = shift_nodes - s;
  for (int k = 0; k <= last; ++k) {
    const int i0 = std::min(k + s, last);
    const int i1 = std::min(k + s + 1, last);
    if (frac == 0.0 || i0 == i1) {
      (*a)[static_cast<std::size_t>(k)] = (*a)[static_cast<std::size_t>(i0)];
    } else {
      (*a)[static_cast<std::size_t>(k)] =
          (1.0 - frac) * (*a)[static_cast<std::size_t>(i0)] + frac * (*a)[static_cast<std::size_t>(i1)];
    }
  }
}

// The same shift on `rows` rows of 6 doubles stored flat (the messages' layouts).
inline void ShiftRows6(double* v, int rows, double shift_nodes) {
  if (shift_nodes <= 0.0) return;
  const int last = rows - 1;
  const int s = static_cast<int>(std::floor(shift_nodes));
  const double frac = shift_nodes - s;
  for (int k = 0; k <= last; ++k) {
    const int i0 = std::min(k + s, last);
    const int i1 = std::min(k + s + 1, last);
    for (int j = 0; j < 6; ++j) {
      v[6 * k + j] = (frac == 0.0 || i0 == i1) ? v[6 * i0 + j] : (1.0 - frac) * v[6 * i0 + j] + frac * v[6 * i1 + j];
    }
  }
}

// Nodes elapsed between two window starts; a period that is a multiple of dt (up to
// rounding) shifts exactly, without blending.
inline double ShiftNodes(double elapsed_s, double dt) {
  double s = elapsed_s / dt;
  if (std::abs(s - std::round(s)) < 1e-9) s = std::round(s);
  return s;
}

template <int N>
class AdmmRobot {
 public:
  using Wrench = Eigen::Matrix<double, 6, 1>;

  // Set-up (before the first window): the team's geometry (shared, read-only during a solve),
  // which robot this is, its model (gait, dt, terrain, constraints, weights), its reference.
  const TeamGeometry* team = nullptr;
  int index = 0;
  RobotOcpModel model;
  WaypointReference reference;
  // Robot i's measured state at the window start (its estimator's, written before the window
  // opens; in one process the team's measurement).
  RobotOcpState x_now = RobotOcpState::Zero();
  // Optional: called as a window opens to write x_now for the window's start t (a robot
  // process's estimator; tests). Null: x_now as written before.
  void (*measure)(void* context, double t, RobotOcpState* x) = nullptr;
  void* measure_context = nullptr;

  // The subproblem.
  std::array<RobotNodeContext, N + 1> ctx;
  RobotOcpState x_init;
  SqpSolver<RobotProblem, N> sqp;
  SqpStatus status = SqpStatus::kMaxIterations;
  std::int64_t cpu_ns = 0;  // thread CPU time of its last job (window or iteration)

  // The messages: the coupling it received (the latest of the current solve once
  // coupling_solve == that solve) and the iterate it sends.
  std::array<double, kCouplingValues<N>> coupling_rx{};
  std::array<double, kIterateValues<N>> iterate_tx{};
  std::int64_t coupling_solve = 0;  // solve index of coupling_rx (0: none yet)
  std::int64_t window_solve = 0;    // solve index of the window opened last
  bool missed_coupling = false;     // its last job's coupling did not arrive

  RobotProblem Problem() const { return RobotProblem(&model, ctx.data(), N, &x_init); }

  // First window: the references as primal guess (contexts must be filled).
  void InitFromReference() {
    const RobotProblem prob = Problem();
    for (int k = 0; k <= N; ++k) sqp.x[Uz(k)] = ctx[Uz(k)].x_ref;
    for (int k = 0; k < N; ++k) {
      sqp.u[Uz(k)] = ctx[Uz(k)].u_ref;
      prob.Project(k, sqp.x[Uz(k)], &sqp.u[Uz(k)]);
    }
  }
  void ShiftWarmStart(double shift_nodes) {
    ShiftTrajectory(&sqp.x, shift_nodes);
    ShiftTrajectory(&sqp.u, shift_nodes);
  }
  // Re-zeroes the inputs the contexts' modes eliminate (DESIGN.md "Conventions").
  void ProjectInputs() {
    const RobotProblem prob = Problem();
    for (int k = 0; k < N; ++k) prob.Project(k, sqp.x[Uz(k)], &sqp.u[Uz(k)]);
  }

  // Opens the window the coupling `v` announces (its tail: start t, WindowMode): kShift
  // shifts the warm start by the time since the last window, refills the contexts for
  // [t, t + N·dt) from the payload poses in v and x_now, and projects the inputs; kRestart
  // refills and starts from the references; kFixed leaves everything as the caller set it.
  void OpenWindow(const double* v, std::int64_t solve) {
    window_solve = solve;
    const double t = v[kCouplingWindowOffset<N>];
    const auto mode = static_cast<WindowMode>(static_cast<std::int32_t>(v[kCouplingWindowOffset<N> + 1]));
    if (mode == WindowMode::kFixed) return;
    if (measure != nullptr) measure(measure_context, t, &x_now);
    if (mode == WindowMode::kShift && started_) ShiftWarmStart(ShiftNodes(t - t0_, model.dt));
    // The handle geometry reads the payload's pose only.
    for (int k = 0; k <= N; ++k) {
      PayloadState& x0 = px_[Uz(k)];
      x0.setZero();
      x0.template segment<3>(0) = Eigen::Map<const Vec3>(v + 6 * k);
      x0.template segment<3>(6) = Eigen::Map<const Vec3>(v + 6 * k + 3);
    }
    const GaitSchedule gait(model.gait);
    FillRobotContexts(*team, index, gait, *model.terrain, reference, model.constraints.perceptive, t, model.dt, N,
                      px_.data(), ctx.data(), &x_now);
    x_init = x_now;
    if (mode == WindowMode::kShift && started_) {
      ProjectInputs();
    } else {
      InitFromReference();
    }
    started_ = true;
    t0_ = t;
  }

  // Its contexts' coupling data from the coupling it received.
  void ApplyCoupling(double rho) {
    const double* v = coupling_rx.data();
    const double* target = v + kCouplingTargetOffset<N>;
    PayloadState x0 = PayloadState::Zero();  // the pose is all the handle geometry reads
    for (int k = 0; k <= N; ++k) {
      x0.template segment<3>(0) = Eigen::Map<const Vec3>(v + 6 * k);
      x0.template segment<3>(6) = Eigen::Map<const Vec3>(v + 6 * k + 3);
      RobotNodeContext& c = ctx[Uz(k)];
      c.p_handle = HandlePosition(team->payload, x0, index);
      c.R_handle = HandleFrame(team->payload, x0, index);
      c.r0 = x0.template segment<3>(0);
      c.R0 = RotationFromZyx(x0.template segment<3>(6));
      c.al_active = k < N;
      if (k < N) c.al_target = Eigen::Map<const Wrench>(target + 6 * k);
    }
    model.rho = rho;
  }

  // Its iterate as the coordinator needs it.
  void PackIterate() {
    double* v = iterate_tx.data();
    for (int k = 0; k <= N; ++k) {
      const RobotOcpState& x = sqp.x[Uz(k)];
      Eigen::Map<Vec3>(v + 6 * k) = x.template segment<3>(0);
      Eigen::Map<Vec3>(v + 6 * k + 3) = x.template segment<3>(6);
    }
    double* wrench = v + kIterateWrenchOffset<N>;
    for (int k = 0; k < N; ++k) Eigen::Map<Wrench>(wrench + 6 * k) = sqp.u[Uz(k)].template segment<6>(24);
    v[kIterateStatusOffset<N>] = static_cast<double>(static_cast<std::int32_t>(status));
  }

  // One message from the coordinator and the answer to it: `got` says whether the coupling
  // stamped `s` arrived (then it is in coupling_rx). The window (iteration −1) is opened and
  // answered with the warm start; an iteration's coupling is applied and solved against — a
  // missed one is replaced by the latest of this solve, and a robot that has none of this
  // solve does not solve (its iterate goes out unchanged). A first coupling of a solve whose
  // window was missed opens that window first. Returns whether the iterate should be sent
  // (not after a missed window: the robot does not know that a solve started).
  bool Answer(const IterateStamp& s, bool got, const AdmmSettings& settings) {
    const std::int64_t c0 = base::ThreadCpuNowNs();
    missed_coupling = !got;
    if (got) coupling_solve = s.solve;
    const bool current = coupling_solve == s.solve;
    if (current && window_solve != s.solve) OpenWindow(coupling_rx.data(), s.solve);
    if (s.iteration >= 0 && current) {
      ApplyCoupling(settings.rho);
      status = sqp.Solve(Problem(), settings.sqp);
    }
    if (current) PackIterate();
    cpu_ns = base::ThreadCpuNowNs() - c0;
    return current;
  }

 private:
  static constexpr std::size_t Uz(int k) { return static_cast<std::size_t>(k); }
  std::array<PayloadState, N + 1> px_{};  // the window's payload poses as states (scratch)
  bool started_ = false;                 // has a warm start (a window was opened)
  double t0_ = 0.0;                      // start of the window opened last
};

}  // namespace aclm::planning
