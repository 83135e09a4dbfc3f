#pragma once
// Multiple-shooting SQP for one subsystem (DESIGN.md "Core math"): linearize the dynamics,
// quadratize cost, barriers and AL term (Gauss–Newton), solve the LQ subproblem by Riccati,
// then a filter line search on (merit = cost + barriers + AL, defect = ‖defects‖₁) as in
// OCS2. A rejected step keeps the previous iterate and is counted.
//
// `Problem` supplies (all allocation-free, const):
//   kNx, kNu (free-input capacity), State, Input (full input)
//   double LinearizeStage(int k, const State& x_k, const Input& u_k, const State& x_k1,
//                         LqStage<kNx,kNu>* lq, double* defect_l1) const   -> stage merit
//   double LinearizeTerminal(const State& x_N, LqStage<kNx,kNu>* lq) const  -> terminal merit
//   double EvalStage(int k, x_k, u_k, x_k1, double* defect_l1) const
//   double EvalTerminal(const State& x_N) const
//   void ApplyStep(int k, const State& x_k_new, const Eigen::Matrix<double,kNu,1>& du,
//                  double alpha, Input* u_k) const   // u_k += α T_u du, then the elimination
//   const State& InitialState() const
// and optionally one structure tag that picks the Riccati kernel: kRobotStructure
// (riccati_robot.h), kCentralStructure with kRobots (the stacked team: riccati_central.h) or
// kScaledIdentityInputs (S = 0, R = c·I: riccati_payload.h; with kPayloadTransition also
// the payload's block pattern of A, HasPayloadTransitionPattern); without a
// tag the dense recursion of riccati.h runs. All give the same step up to rounding.
// The workspace (one per subproblem) is created once at start-up on the heap: never as a
// stack temporary (it holds megabytes at N = 100).

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <type_traits>

#include "aclm/base/periodic_timer.h"
#include "aclm/planning/params.h"
#include "aclm/planning/riccati.h"
#include "aclm/planning/riccati_central.h"
#include "aclm/planning/riccati_payload.h"
#include "aclm/planning/riccati_robot.h"

namespace aclm::planning {

enum class [[nodiscard]] SqpStatus : std::int32_t {
  kConverged = 0,          // ‖step‖∞ < tolerance with the step accepted
  kMaxIterations = 1,      // iteration cap reached (the normal outcome of a 1-iteration MPC)
  kLineSearchFailed = 2,   // the last step was rejected; the iterate is the previous one
  kNanDetected = 3,        // NaN in a linearization or step; the iterate is the previous one
  kFactorizationFailed = 4,
};
constexpr const char* ToString(SqpStatus s) {
  switch (s) {
    case SqpStatus::kConverged: return "converged";
    case SqpStatus::kMaxIterations: return "max iterations";
    case SqpStatus::kLineSearchFailed: return "line-search failure";
    case SqpStatus::kNanDetected: return "NaN detected";
    case SqpStatus::kFactorizationFailed: return "factorization failed";
  }
  return "unknown";
}
// True when the iterate is usable (converged, or capped with the last step accepted).
constexpr bool SqpUsable(SqpStatus s) { return s == SqpStatus::kConverged || s == SqpStatus::kMaxIterations; }

struct SqpStats {
  int iterations = 0;
  int rejected_steps = 0;  // cumulative over the workspace's life
  double alpha = 0.0;
  double merit = 0.0;
  double defect = 0.0;
  double step_inf = 0.0;
  // CPU time of the phases of the last iteration (CLOCK_THREAD_CPUTIME_ID) [ns].
  std::int64_t linearize_ns = 0, riccati_ns = 0, line_search_ns = 0;
};

template <class Problem, int N>
class SqpSolver {
 public:
  static constexpr int kNx = Problem::kNx;
  static constexpr int kNu = Problem::kNu;
  static constexpr int kNodes = N;
  using State = typename Problem::State;
  using Input = typename Problem::Input;
  using FreeInput = Eigen::Matrix<double, kNu, 1>;
  static constexpr bool kScaledIdentity = requires { Problem::kScaledIdentityInputs; };
  // Per-node Riccati storage of the kernel in use.
  using Stage = std::conditional_t<kScaledIdentity, PayloadRiccatiStage<kNx, kNu>, RiccatiStage<kNx, kNu>>;

  // The iterate (warm start: write it before Solve).
  std::array<State, N + 1> x;
  std::array<Input, N> u;

  SqpStats stats;

  // One SQP iteration's phases, exposed for the benchmark.
  RiccatiStatus Linearize(const Problem& prob) {
    merit_ = 0.0;
    defect_ = 0.0;
    for (int k = 0; k < N; ++k) {
      double d = 0.0;
      merit_ += prob.LinearizeStage(k, x[Uz(k)], u[Uz(k)], x[Uz(k + 1)], &lq_[Uz(k)], &d);
      defect_ += d;
    }
    merit_ += prob.LinearizeTerminal(x[N], &lq_[N]);
    defect_ += (prob.InitialState() - x[0]).template lpNorm<1>();
    if (!std::isfinite(merit_) || !std::isfinite(defect_)) return RiccatiStatus::kNan;
    return RiccatiStatus::kOk;
  }

  RiccatiStatus SolveLq(const Problem& prob, const SqpSettings& st) {
    const State dx0 = prob.InitialState() - x[0];
    const double reg = st.hessian_regularization;
    if constexpr (kScaledIdentity) {
      constexpr bool kTransition = requires { Problem::kPayloadTransition; };
      const RiccatiStatus s = RiccatiBackwardPayload<kNx, kNu, kTransition>(lq_.data(), rs_.data(), N, reg);
      if (s != RiccatiStatus::kOk) return s;
      return RiccatiForwardPayload<kNx, kNu>(lq_.data(), rs_.data(), N, dx0, dx_.data(), du_.data());
    } else {
      RiccatiStatus s;
      if constexpr (requires { Problem::kRobotStructure; }) {
        s = RiccatiBackwardRobot(lq_.data(), rs_.data(), N, reg);
        if (s != RiccatiStatus::kOk) return s;
        return RiccatiForwardRobot(lq_.data(), rs_.data(), N, dx0, dx_.data(), du_.data());
      } else if constexpr (requires { Problem::kCentralStructure; }) {
        s = RiccatiBackwardCentral<Problem::kRobots>(lq_.data(), rs_.data(), N, reg);
      } else {
        s = RiccatiBackward<kNx, kNu>(lq_.data(), rs_.data(), N, reg);
      }
      if (s != RiccatiStatus::kOk) return s;
      return RiccatiForward<kNx, kNu>(lq_.data(), rs_.data(), N, dx0, dx_.data(), du_.data());
    }
  }

  // Returns true when a step was accepted (the iterate moved).
  bool LineSearch(const Problem& prob, const SqpSettings& st) {
    // Directional derivative of the merit's quadratic model along the step.
    double slope = 0.0;
    for (int k = 0; k < N; ++k) slope += lq_[Uz(k)].q.dot(dx_[Uz(k)]) + lq_[Uz(k)].r.dot(du_[Uz(k)]);
    slope += lq_[N].q.dot(dx_[N]);
    // A full step already below the tolerance: the iterate is a solution (the merit can no
    // longer decrease beyond rounding), accept it.
    double full_step = 0.0;
    for (int k = 0; k <= N; ++k) full_step = std::max(full_step, dx_[Uz(k)].template lpNorm<Eigen::Infinity>());
    for (int k = 0; k < N; ++k) full_step = std::max(full_step, du_[Uz(k)].template lpNorm<Eigen::Infinity>());
    const bool tiny = full_step < st.step_tolerance;
    double alpha = 1.0;
    while (alpha >= st.alpha_min) {
      for (int k = 0; k <= N; ++k) xt_[Uz(k)] = x[Uz(k)] + alpha * dx_[Uz(k)];
      for (int k = 0; k < N; ++k) {
        ut_[Uz(k)] = u[Uz(k)];
        prob.ApplyStep(k, xt_[Uz(k)], du_[Uz(k)], alpha, &ut_[Uz(k)]);
      }
      double merit = 0.0, defect = 0.0;
      for (int k = 0; k < N; ++k) {
        double d = 0.0;
        merit += prob.EvalStage(k, xt_[Uz(k)], ut_[Uz(k)], xt_[Uz(k + 1)], &d);
        defect += d;
      }
      merit += prob.EvalTerminal(xt_[N]);
      defect += (prob.InitialState() - xt_[0]).template lpNorm<1>();
      bool accept = tiny && std::isfinite(merit) && std::isfinite(defect);
      if (!accept && std::isfinite(merit) && std::isfinite(defect) && defect <= st.defect_max) {
        if (defect_ < st.defect_min && defect < st.defect_min) {
          // Armijo, with the merit's rounding level as slack (the iterate is feasible here).
          accept = merit < merit_ + st.armijo * alpha * std::min(slope, 0.0) ||
                   merit <= merit_ + 1e-10 * (1.0 + std::abs(merit_));
        } else {
          accept = merit < merit_ - st.gamma_c * defect || defect < (1.0 - st.gamma_c) * defect_;
        }
      }
      if (accept) {
        double step = 0.0;
        for (int k = 0; k <= N; ++k) step = std::max(step, alpha * dx_[Uz(k)].template lpNorm<Eigen::Infinity>());
        for (int k = 0; k < N; ++k) step = std::max(step, alpha * du_[Uz(k)].template lpNorm<Eigen::Infinity>());
        x = xt_;
        u = ut_;
        stats.alpha = alpha;
        stats.merit = merit;
        stats.defect = defect;
        stats.step_inf = step;
        return true;
      }
      alpha *= st.alpha_decay;
    }
    ++stats.rejected_steps;
    stats.alpha = 0.0;
    stats.merit = merit_;
    stats.defect = defect_;
    stats.step_inf = 0.0;
    return false;
  }

  // One SQP iteration.
  SqpStatus Iterate(const Problem& prob, const SqpSettings& st) {
    const std::int64_t t0 = base::ThreadCpuNowNs();
    if (Linearize(prob) != RiccatiStatus::kOk) return SqpStatus::kNanDetected;
    const std::int64_t t1 = base::ThreadCpuNowNs();
    const RiccatiStatus rs = SolveLq(prob, st);
    const std::int64_t t2 = base::ThreadCpuNowNs();
    stats.linearize_ns = t1 - t0;
    stats.riccati_ns = t2 - t1;
    if (rs == RiccatiStatus::kNan) return SqpStatus::kNanDetected;
    if (rs != RiccatiStatus::kOk) return SqpStatus::kFactorizationFailed;
    const bool accepted = LineSearch(prob, st);
    stats.line_search_ns = base::ThreadCpuNowNs() - t2;
    ++stats.iterations;
    if (!accepted) return SqpStatus::kLineSearchFailed;
    if (stats.step_inf < st.step_tolerance) return SqpStatus::kConverged;
    return SqpStatus::kMaxIterations;
  }

  // Up to st.max_iterations iterations from the current iterate.
  SqpStatus Solve(const Problem& prob, const SqpSettings& st) {
    SqpStatus s = SqpStatus::kMaxIterations;
    for (int it = 0; it < st.max_iterations; ++it) {
      s = Iterate(prob, st);
      if (s != SqpStatus::kMaxIterations) return s;
    }
    return s;
  }

  double merit() const { return merit_; }
  // The last Riccati step (tests, diagnostics).
  const std::array<State, N + 1>& step_x() const { return dx_; }
  const std::array<FreeInput, N>& step_u() const { return du_; }
  // Flops of the last backward sweep for the algorithm used, at each stage's effective nu.
  double RiccatiFlops() const {
    double f = 0.0;
    for (int k = 0; k < N; ++k) {
      const auto& s = lq_[Uz(k)];
      if constexpr (kScaledIdentity) {
        f += PayloadRiccatiStageFlops(kNx, s.nu);
      } else if constexpr (requires { Problem::kRobotStructure; }) {
        int sparse = 0, top = 0;
        for (int c = 0; c < kNu; ++c) {
          for (int r = 12; r < kNx; ++r) sparse += s.B(r, c) != 0.0 ? 1 : 0;
          for (int r = 0; r < 6; ++r) top += s.B(r, c) != 0.0 ? 1 : 0;
        }
        f += RobotRiccatiStageFlops(s.nu, sparse, top);
      } else if constexpr (requires { Problem::kCentralStructure; }) {
        f += CentralRiccatiStageFlops(Problem::kRobots, s.nu, CentralSparseFeetEntries<Problem::kRobots>(s));
      } else {
        f += RiccatiStageFlops(kNx, s.nu);
      }
    }
    return f;
  }
  const std::array<LqStage<kNx, kNu>, N + 1>& lq() const { return lq_; }

 private:
  static constexpr std::size_t Uz(int k) { return static_cast<std::size_t>(k); }
  std::array<LqStage<kNx, kNu>, N + 1> lq_;
  std::array<Stage, N + 1> rs_;
  std::array<State, N + 1> dx_;
  std::array<FreeInput, N> du_;
  std::array<State, N + 1> xt_;
  std::array<Input, N> ut_;
  double merit_ = 0.0;
  double defect_ = 0.0;
};

}  // namespace aclm::planning
