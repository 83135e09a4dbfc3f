#pragma once
// Robot i's side of consensus ADMM (admm.h): everything robot i's computer holds and does,
// reading only the couplings it receives (admm_link.h). It owns its subproblem — model, node
// contexts, SQP workspace and iterate — and opens every MPC window itself, at the period's
// start on its own clock (team time), without waiting for a message: it shifts its own warm
// start and its latest coupling by the time since its last window, refills its own contexts
// (reference, gait, footholds and their regions, handle poses from that coupling's payload
// poses, or the payload's reference in a first window) from its own measured state, and
// re-zeroes the inputs the new contact modes eliminate; then its warm start goes to the
// coordinator. Per ADMM iteration it applies the coupling, solves and answers. The
// coordinator's side (payload subproblem, duals, consensus) is AdmmTeam; in one process
// AdmmTeam runs R of these on its worker pool, and on a robot's own computer one of them
// answers the coordinator's messages.
//
// Fixed-size, set up once; every member function after set-up is allocation-free.

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

#include "aclm/base/periodic_timer.h"
#include "aclm/planning/admm_link.h"
#include "aclm/planning/reference.h"
#include "aclm/planning/sqp.h"

namespace aclm::planning {

// The time shift of a trajectory of `count` nodes by shift_nodes (paper sec. "Warm-Start for
// Distributed MPC"): node k takes the value at t_k + shift·dt, op(k, i0, i1, frac) with
// a[k] ← (1 − frac)·a[i0] + frac·a[i1], or a copy of a[i0] when i1 < 0 (an integer shift, or
// the end); beyond the end the last node repeats. In place, forward (k ≤ i0).
template <class Op>
void ForEachShiftedNode(int count, double shift_nodes, Op op) {
  if (shift_nodes <= 0.0) return;
  const int last = count - 1;
  const int s = static_cast<int>(std::floor(shift_nodes));
  const double frac = shift_nodes - s;
  for (int k = 0; k <= last; ++k) {
    const int i0 = std::min(k + s, last);
    const int i1 = std::min(k + s + 1, last);
    op(k, i0, (frac == 0.0 || i0 == i1) ? -1 : i1, frac);
  }
}

// That shift on an array of states, inputs or duals; the last `keep_last` entries keep their
// values (they are read, not written: the shift runs forward in place). Allocation-free.
template <class T, std::size_t M>
void ShiftTrajectory(std::array<T, M>* a, double shift_nodes, int keep_last = 0) {
  auto& v = *a;
  const int written = static_cast<int>(M) - keep_last;
  ForEachShiftedNode(static_cast<int>(M), shift_nodes, [&v, written](int k, int i0, int i1, double frac) {
    if (k >= written) return;
    const auto uk = static_cast<std::size_t>(k), u0 = static_cast<std::size_t>(i0);
    if (i1 < 0) {
      v[uk] = v[u0];
    } else {
      v[uk] = (1.0 - frac) * v[u0] + frac * v[static_cast<std::size_t>(i1)];
    }
  });
}

// The same shift on `rows` rows of 6 doubles stored flat (the messages' layouts).
inline void ShiftRows6(double* v, int rows, double shift_nodes) {
  ForEachShiftedNode(rows, shift_nodes, [v](int k, int i0, int i1, double frac) {
    for (int j = 0; j < 6; ++j) v[6 * k + j] = i1 < 0 ? v[6 * i0 + j] : (1.0 - frac) * v[6 * i0 + j] + frac * v[6 * i1 + j];
  });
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

  // The messages: the latest coupling it received (shifted with every window it opens) and
  // the iterate it sends.
  std::array<double, kCouplingValues<N>> coupling_rx{};
  std::array<double, kCouplingValues<N>> coupling_in{};  // where a transport receives into
  std::array<double, kIterateValues<N>> iterate_tx{};
  std::int64_t coupling_solve = 0;  // solve index of coupling_rx (0: none yet)
  std::int64_t window_solve = 0;    // solve index of the window opened last
  bool missed_coupling = false;     // its last iteration's coupling did not arrive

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
  // The shift fills the nodes past the old horizon with copies of its last input. Where a
  // contact mode the copied node did not have enters there (a stance begins at the
  // horizon's end), the copy's foot forces belong to the other mode: those nodes' forces
  // start from their own mode's gravity-sharing forces (the reference input) instead.
  // Before ProjectInputs, which zeroes the forces the modes eliminate.
  void SeedEnteringContactForces(double shift_nodes, ContactMode copied_mode) {
    const int first = std::max(0, static_cast<int>(std::floor(static_cast<double>(N - 1) - shift_nodes + 1e-9)) + 1);
    for (int k = first; k < N; ++k) {
      RobotNodeContext& c = ctx[Uz(k)];
      if (c.mode == copied_mode) continue;
      sqp.u[Uz(k)].template segment<3 * kFeet>(RobotDims::kF) = c.u_ref.template segment<3 * kFeet>(RobotDims::kF);
    }
  }
  // Re-zeroes the inputs the contexts' modes eliminate (DESIGN.md "Conventions").
  void ProjectInputs() {
    const RobotProblem prob = Problem();
    for (int k = 0; k < N; ++k) prob.Project(k, sqp.x[Uz(k)], &sqp.u[Uz(k)]);
  }

  // Opens the window of solve `solve`, starting at gait time t (the period's start, team
  // time): kShift shifts the warm start and the latest coupling by the time since the last
  // window, refills the contexts for [t, t + N·dt) — handle poses from that coupling's
  // payload poses (the payload's reference when it has none yet) — from x_now, and projects
  // the inputs; kRestart refills from the payload's reference and starts from the references;
  // kFixed leaves the contexts and the warm start as the caller set them. Then packs the warm
  // start (the iterate of iteration −1).
  void OpenWindow(double t, WindowMode mode, std::int64_t solve) {
    window_solve = solve;
    if (mode != WindowMode::kFixed) {
      if (measure != nullptr) measure(measure_context, t, &x_now);
      const bool shift = mode == WindowMode::kShift && started_;
      double s = 0.0;
      const ContactMode copied_mode = ctx[Uz(N - 1)].mode;  // the old horizon's last input node
      if (shift) {
        s = ShiftNodes(t - t0_, model.dt);
        ShiftWarmStart(s);
        ShiftRows6(coupling_rx.data(), N + 1, s);
        ShiftRows6(coupling_rx.data() + kCouplingTargetOffset<N>, N, s);
      }
      // The handle geometry reads the payload's pose only.
      for (int k = 0; k <= N; ++k) {
        PayloadState& x0 = px_[Uz(k)];
        if (shift && coupling_solve > 0) {
          x0.setZero();
          x0.template segment<3>(0) = Eigen::Map<const Vec3>(coupling_rx.data() + 6 * k);
          x0.template segment<3>(6) = Eigen::Map<const Vec3>(coupling_rx.data() + 6 * k + 3);
        } else {
          PayloadReferenceAt(*team, reference, *model.terrain, t + k * model.dt, &x0);
        }
      }
      const GaitSchedule gait(model.gait);
      FillRobotContexts(*team, index, gait, *model.terrain, reference, model.constraints.perceptive, t, model.dt, N,
                        px_.data(), ctx.data(), &x_now);
      x_init = x_now;
      if (shift) {
        SeedEnteringContactForces(s, copied_mode);
        ProjectInputs();
      } else {
        InitFromReference();
      }
      started_ = true;
      t0_ = t;
    }
    PackIterate();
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

  // Iteration m's coupling (stamped `s`; `coupling`: what arrived, null when it did not) and
  // the answer: the coupling applied and solved against — a missed one is replaced by the
  // latest received (shifted with the windows since); a robot that has never received one
  // does not solve and answers with its warm start. A coupling of a window this robot has not
  // opened (it is behind) opens it first, from the coupling's window start and mode. A
  // coupling of a window older than the one open (the coordinator is behind) is dropped and
  // not answered: false.
  bool Answer(const IterateStamp& s, const double* coupling, const AdmmSettings& settings) {
    const bool got = coupling != nullptr;
    if (got && s.solve < window_solve) return false;
    const std::int64_t c0 = base::ThreadCpuNowNs();
    missed_coupling = !got;
    if (got) {
      if (window_solve != s.solve) {
        const double* tail = coupling + kCouplingWindowOffset<N>;
        OpenWindow(tail[0], static_cast<WindowMode>(static_cast<std::int32_t>(tail[1])), s.solve);
      }
      if (coupling != coupling_rx.data()) std::copy(coupling, coupling + kCouplingValues<N>, coupling_rx.begin());
      coupling_solve = s.solve;
    }
    if (coupling_solve > 0) {
      ApplyCoupling(settings.rho);
      status = sqp.Solve(Problem(), settings.sqp);
    }
    PackIterate();
    cpu_ns = base::ThreadCpuNowNs() - c0;
    return true;
  }
  // Its window as one job (thread CPU time in cpu_ns).
  void OpenWindowTimed(double t, WindowMode mode, std::int64_t solve) {
    const std::int64_t c0 = base::ThreadCpuNowNs();
    missed_coupling = false;
    OpenWindow(t, mode, solve);
    cpu_ns = base::ThreadCpuNowNs() - c0;
  }

 private:
  static constexpr std::size_t Uz(int k) { return static_cast<std::size_t>(k); }
  std::array<PayloadState, N + 1> px_{};  // the window's payload poses as states (scratch)
  bool started_ = false;                 // has a warm start (a window was opened)
  double t0_ = 0.0;                      // start of the window opened last
};

}  // namespace aclm::planning
