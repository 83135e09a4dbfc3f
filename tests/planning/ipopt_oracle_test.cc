// Independent check of the SQP (issue 3): the same discretized, barrier-relaxed OCP solved
// by Ipopt, whose derivatives come from central finite differences of the problem's values
// (objective: stage cost + barriers; constraints: x_0 = x_init and the backward-Euler
// defects; the Lagrangian's Hessian by second differences, node block by node block).
// Only values are shared with the SQP's code.
#include <gtest/gtest.h>

#include <coin/IpIpoptApplication.hpp>
#include <coin/IpTNLP.hpp>
#include <algorithm>
#include <functional>
#include <vector>

#include "aclm/planning/standard_problems.h"

namespace aclm::planning {
namespace {

using Vec = std::vector<double>;

// A generic multiple-shooting OCP in variables [x_0..x_N, v_0..v_{N-1}] (v_k the free inputs).
struct OcpSpec {
  int nx = 0;
  int n = 0;
  std::vector<int> nv;  // free inputs per node
  // Stage objective φ_k(x_k, v_k), terminal φ_N(x_N), defect d_k(x_k, v_k, x_{k+1}).
  std::function<double(int, const double*, const double*)> stage;
  std::function<double(const double*)> terminal;
  std::function<void(int, const double*, const double*, const double*, double*)> defect;
  Vec x_init;
  Vec start;  // initial guess (same layout as the variables)
};

class Oracle : public Ipopt::TNLP {
 public:
  explicit Oracle(const OcpSpec& s) : s_(s) {
    int off = (s.n + 1) * s.nx;
    for (int k = 0; k < s.n; ++k) {
      voff_.push_back(off);
      off += s.nv[static_cast<std::size_t>(k)];
    }
    nvar_ = off;
    nnz_ = s.nx;  // x_0 = x_init
    // Hessian of the Lagrangian: lower triangle of each node's block on (x_k, x_k+1, v_k).
    hmap_.assign(static_cast<std::size_t>(nvar_) * static_cast<std::size_t>(nvar_), -1);
    for (int k = 0; k < s.n; ++k) {
      const std::vector<int> v = Cols(k);
      for (int a : v)
        for (int b : v)
          if (a >= b && hmap_[Hi(a, b)] < 0) {
            hmap_[Hi(a, b)] = static_cast<int>(hrow_.size());
            hrow_.push_back(a);
            hcol_.push_back(b);
          }
    }
    for (int k = 0; k < s.n; ++k) nnz_ += s.nx * (2 * s.nx + s.nv[static_cast<std::size_t>(k)]);
  }
  Vec solution;
  double objective = 0.0;
  Ipopt::SolverReturn status = Ipopt::INTERNAL_ERROR;

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac, Ipopt::Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = nvar_;
    m = (s_.n + 1) * s_.nx;
    nnz_jac = nnz_;
    nnz_h = static_cast<Ipopt::Index>(hrow_.size());
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* xl, Ipopt::Number* xu, Ipopt::Index m, Ipopt::Number* gl,
                       Ipopt::Number* gu) override {
    for (int i = 0; i < n; ++i) {
      xl[i] = -1e19;
      xu[i] = 1e19;
    }
    for (int i = 0; i < m; ++i) gl[i] = gu[i] = 0.0;
    return true;
  }
  bool get_starting_point(Ipopt::Index n, bool, Ipopt::Number* x, bool, Ipopt::Number*, Ipopt::Number*,
                          Ipopt::Index, bool, Ipopt::Number*) override {
    for (int i = 0; i < n; ++i) x[i] = s_.start[static_cast<std::size_t>(i)];
    return true;
  }
  double F(const double* x) const {
    double f = s_.terminal(x + s_.n * s_.nx);
    for (int k = 0; k < s_.n; ++k) f += s_.stage(k, x + k * s_.nx, x + voff_[static_cast<std::size_t>(k)]);
    return f;
  }
  bool eval_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number& f) override {
    f = F(x);
    return true;
  }
  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number* g) override {
    Vec w(x, x + n);
    const double e = 1e-6;
    for (int k = 0; k <= s_.n; ++k) {
      // Separable: perturb node k's own variables, evaluate its own term only.
      auto term = [&]() {
        return k == s_.n ? s_.terminal(w.data() + k * s_.nx)
                         : s_.stage(k, w.data() + k * s_.nx, w.data() + voff_[static_cast<std::size_t>(k)]);
      };
      std::vector<int> idx;
      for (int i = 0; i < s_.nx; ++i) idx.push_back(k * s_.nx + i);
      if (k < s_.n)
        for (int i = 0; i < s_.nv[static_cast<std::size_t>(k)]; ++i) idx.push_back(voff_[static_cast<std::size_t>(k)] + i);
      for (int id : idx) {
        const double v = w[static_cast<std::size_t>(id)];
        w[static_cast<std::size_t>(id)] = v + e;
        const double fp = term();
        w[static_cast<std::size_t>(id)] = v - e;
        const double fm = term();
        w[static_cast<std::size_t>(id)] = v;
        g[id] = (fp - fm) / (2 * e);
      }
    }
    return true;
  }
  void G(const double* x, double* g) const {
    for (int i = 0; i < s_.nx; ++i) g[i] = x[i] - s_.x_init[static_cast<std::size_t>(i)];
    for (int k = 0; k < s_.n; ++k)
      s_.defect(k, x + k * s_.nx, x + voff_[static_cast<std::size_t>(k)], x + (k + 1) * s_.nx, g + (k + 1) * s_.nx);
  }
  bool eval_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Number* g) override {
    G(x, g);
    return true;
  }
  bool eval_jac_g(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Index, Ipopt::Index* irow,
                  Ipopt::Index* jcol, Ipopt::Number* values) override {
    int z = 0;
    if (values == nullptr) {
      for (int i = 0; i < s_.nx; ++i, ++z) {
        irow[z] = i;
        jcol[z] = i;
      }
      for (int k = 0; k < s_.n; ++k) {
        for (int c : Cols(k)) {
          for (int r = 0; r < s_.nx; ++r, ++z) {
            irow[z] = (k + 1) * s_.nx + r;
            jcol[z] = c;
          }
        }
      }
      return true;
    }
    Vec w(x, x + n);
    Vec dp(static_cast<std::size_t>(s_.nx)), dm(static_cast<std::size_t>(s_.nx));
    for (int i = 0; i < s_.nx; ++i, ++z) values[z] = 1.0;
    const double e = 1e-7;
    for (int k = 0; k < s_.n; ++k) {
      for (int c : Cols(k)) {
        const double v = w[static_cast<std::size_t>(c)];
        w[static_cast<std::size_t>(c)] = v + e;
        s_.defect(k, w.data() + k * s_.nx, w.data() + voff_[static_cast<std::size_t>(k)], w.data() + (k + 1) * s_.nx,
                  dp.data());
        w[static_cast<std::size_t>(c)] = v - e;
        s_.defect(k, w.data() + k * s_.nx, w.data() + voff_[static_cast<std::size_t>(k)], w.data() + (k + 1) * s_.nx,
                  dm.data());
        w[static_cast<std::size_t>(c)] = v;
        for (int r = 0; r < s_.nx; ++r, ++z) values[z] = (dp[static_cast<std::size_t>(r)] - dm[static_cast<std::size_t>(r)]) / (2 * e);
      }
    }
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn st, Ipopt::Index n, const Ipopt::Number* x, const Ipopt::Number*,
                         const Ipopt::Number*, Ipopt::Index, const Ipopt::Number*, const Ipopt::Number*,
                         Ipopt::Number obj, const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    status = st;
    solution.assign(x, x + n);
    objective = obj;
  }
  int VOffset(int k) const { return voff_[static_cast<std::size_t>(k)]; }

  // Exact-Hessian option: second central differences of the Lagrangian's per-node terms
  // (node k's objective term and λ_k·d_k), on values only.
  bool eval_h(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number obj_factor, Ipopt::Index,
              const Ipopt::Number* lambda, bool, Ipopt::Index, Ipopt::Index* irow, Ipopt::Index* jcol,
              Ipopt::Number* values) override {
    if (values == nullptr) {
      for (std::size_t z = 0; z < hrow_.size(); ++z) {
        irow[z] = hrow_[z];
        jcol[z] = hcol_[z];
      }
      return true;
    }
    std::fill(values, values + hrow_.size(), 0.0);
    Vec w(x, x + n);
    Vec d(static_cast<std::size_t>(s_.nx));
    for (int k = 0; k < s_.n; ++k) {
      const double* lam = lambda + (k + 1) * s_.nx;
      auto term = [&]() {
        double f = obj_factor * s_.stage(k, w.data() + k * s_.nx, w.data() + voff_[static_cast<std::size_t>(k)]);
        if (k == s_.n - 1) f += obj_factor * s_.terminal(w.data() + (k + 1) * s_.nx);
        s_.defect(k, w.data() + k * s_.nx, w.data() + voff_[static_cast<std::size_t>(k)], w.data() + (k + 1) * s_.nx,
                  d.data());
        for (int r = 0; r < s_.nx; ++r) f += lam[r] * d[static_cast<std::size_t>(r)];
        return f;
      };
      const std::vector<int> v = Cols(k);
      const double e = 1e-4;
      const double f0 = term();
      for (std::size_t ia = 0; ia < v.size(); ++ia) {
        const auto a = static_cast<std::size_t>(v[ia]);
        for (std::size_t ib = 0; ib <= ia; ++ib) {
          const auto b = static_cast<std::size_t>(v[ib]);
          const int slot = hmap_[Hi(std::max(v[ia], v[ib]), std::min(v[ia], v[ib]))];
          if (slot < 0) continue;
          const double wa = w[a], wb = w[b];
          double h;
          if (a == b) {
            w[a] = wa + e;
            const double fp = term();
            w[a] = wa - e;
            const double fm = term();
            w[a] = wa;
            h = (fp - 2 * f0 + fm) / (e * e);
          } else {
            w[a] = wa + e; w[b] = wb + e; const double fpp = term();
            w[b] = wb - e; const double fpm = term();
            w[a] = wa - e; const double fmm = term();
            w[b] = wb + e; const double fmp = term();
            w[a] = wa; w[b] = wb;
            h = (fpp - fpm - fmp + fmm) / (4 * e * e);
          }
          values[slot] += h;
        }
      }
    }
    return true;
  }

 private:
  std::vector<int> Cols(int k) const {
    std::vector<int> c;
    for (int i = 0; i < s_.nx; ++i) c.push_back(k * s_.nx + i);
    for (int i = 0; i < s_.nx; ++i) c.push_back((k + 1) * s_.nx + i);
    for (int i = 0; i < s_.nv[static_cast<std::size_t>(k)]; ++i) c.push_back(voff_[static_cast<std::size_t>(k)] + i);
    return c;
  }
  std::size_t Hi(int a, int b) const {
    return static_cast<std::size_t>(a) * static_cast<std::size_t>(nvar_) + static_cast<std::size_t>(b);
  }
  OcpSpec s_;
  std::vector<int> hmap_, hrow_, hcol_;
  std::vector<int> voff_;
  int nvar_ = 0;
  int nnz_ = 0;
};

Ipopt::SmartPtr<Oracle> SolveWithIpopt(const OcpSpec& spec) {
  Ipopt::SmartPtr<Oracle> nlp = new Oracle(spec);
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetIntegerValue("print_level", 0);
  app->Options()->SetStringValue("sb", "yes");
  app->Options()->SetStringValue("hessian_approximation", "exact");
  // Tolerances at the finite differences' precision. The gradient's rounding error is about
  // ε_mach·|f|/e = 2e-16 · 160 / 1e-6 ≈ 3e-8 on the robot problem, so its dual infeasibility
  // cannot fall below ~1e-8: at tol 1e-10 Ipopt sat on the optimum (objective constant to 8
  // digits, constraint violation 1e-13) for thousands of iterations (134 s) and, with the 1 N
  // cone smoothing and the ±0.15 m foot box, ended in a restoration failure there (status −2)
  // instead of reporting it. What is checked is the agreement below (cost 1e-4 relative,
  // states 1e-3), not Ipopt's own stopping test.
  app->Options()->SetNumericValue("tol", 1e-7);
  app->Options()->SetNumericValue("acceptable_tol", 1e-6);
  app->Options()->SetIntegerValue("max_iter", 3000);
  EXPECT_EQ(app->Initialize(), Ipopt::Solve_Succeeded);
  const Ipopt::ApplicationReturnStatus st = app->OptimizeTNLP(Ipopt::GetRawPtr(nlp));
  EXPECT_TRUE(st == Ipopt::Solve_Succeeded || st == Ipopt::Solved_To_Acceptable_Level) << static_cast<int>(st);
  return nlp;
}

// Horizon of both oracle problems. The 900 s an ASan+UBSan build once took on the robot case
// were Ipopt iterating on the optimum below its derivatives' precision (see SolveWithIpopt's
// tolerances); at those tolerances the 10-node problems are the check in every build.
constexpr int kN = 10;
constexpr double kDt = 0.05;

TEST(IpoptOracle, RobotWithGivenHandleWrenchMatchesSqp) {
  StandardRobotProblem<kN> s(GaitType::kTrot, kDt, 0.6, true);
  s.x_init.segment<3>(0) += Vec3(-0.03, 0.02, 0.01);
  const RobotProblem prob = s.problem();
  // Ipopt first, from the SQP's initial guess.
  OcpSpec spec;
  spec.nx = 24;
  spec.n = kN;
  for (int k = 0; k < kN; ++k) spec.nv.push_back(prob.context(k).map.n_free);
  auto full = [&](int k, const double* x, const double* v) {
    RobotOcpInput u = s.sqp->u[static_cast<std::size_t>(k)];
    const InputMap& m = prob.context(k).map;
    for (int c = 0; c < m.n_free; ++c) u(m.full_of_free[static_cast<std::size_t>(c)]) = v[c];
    prob.Project(k, Eigen::Map<const RobotOcpState>(x), &u);
    return u;
  };
  spec.stage = [&](int k, const double* x, const double* v) {
    const RobotOcpState xs = Eigen::Map<const RobotOcpState>(x);
    const RobotOcpInput u = full(k, x, v);
    return prob.StageCost(k, xs, u) + prob.BarrierSum(k, xs, u);
  };
  spec.terminal = [&](const double* x) { return prob.EvalTerminal(Eigen::Map<const RobotOcpState>(x)); };
  spec.defect = [&](int k, const double* x, const double* v, const double* x1, double* d) {
    Eigen::Map<RobotOcpState> out(d);
    out = RobotDefect(s.model.robot, kDt, Eigen::Map<const RobotOcpState>(x), full(k, x, v),
                                            Eigen::Map<const RobotOcpState>(x1), prob.context(k + 1).p_handle);
  };
  spec.x_init.assign(s.x_init.data(), s.x_init.data() + 24);
  for (int k = 0; k <= kN; ++k) spec.start.insert(spec.start.end(), s.sqp->x[k].data(), s.sqp->x[k].data() + 24);
  for (int k = 0; k < kN; ++k) {
    const InputMap& m = prob.context(k).map;
    for (int c = 0; c < m.n_free; ++c) spec.start.push_back(s.sqp->u[k](m.full_of_free[static_cast<std::size_t>(c)]));
  }
  const auto ip = SolveWithIpopt(spec);
  // SQP to convergence.
  SqpSettings st;
  st.max_iterations = 300;
  const SqpStatus ss = s.sqp->Solve(prob, st);
  ASSERT_EQ(ss, SqpStatus::kConverged) << ToString(ss);
  double cost = prob.EvalTerminal(s.sqp->x[kN]);
  for (int k = 0; k < kN; ++k) cost += prob.StageCost(k, s.sqp->x[k], s.sqp->u[k]) + prob.BarrierSum(k, s.sqp->x[k], s.sqp->u[k]);
  EXPECT_NEAR(cost, ip->objective, 1e-4 * std::abs(ip->objective));
  double dx = 0.0;
  for (int k = 0; k <= kN; ++k)
    for (int i = 0; i < 24; ++i) dx = std::max(dx, std::abs(s.sqp->x[k](i) - ip->solution[static_cast<std::size_t>(24 * k + i)]));
  EXPECT_LT(dx, 1e-3);
}

TEST(IpoptOracle, PayloadWithGivenWrenchesMatchesSqp) {
  constexpr int R = 2;
  StandardPayloadProblem<R, kN> s(kDt, 0.6, true);
  s.x_init.segment<3>(0) += Vec3(0.03, -0.02, 0.02);
  s.x_init(6) += 0.05;
  const PayloadProblem<R> prob = s.problem();
  OcpSpec spec;
  spec.nx = 12;
  spec.n = kN;
  spec.nv.assign(kN, 6 * R);
  spec.stage = [&](int k, const double* x, const double* v) {
    const PayloadState xs = Eigen::Map<const PayloadState>(x);
    const PayloadInput<R> u = Eigen::Map<const PayloadInput<R>>(v);
    return prob.StageCost(k, xs, u) + prob.BarrierSum(k, xs);
  };
  spec.terminal = [&](const double* x) { return prob.EvalTerminal(Eigen::Map<const PayloadState>(x)); };
  spec.defect = [&](int, const double* x, const double* v, const double* x1, double* d) {
    const PayloadState b = Eigen::Map<const PayloadState>(x1);
    Eigen::Map<PayloadState> out(d);
    out = b - Eigen::Map<const PayloadState>(x) - kDt * PayloadFlow<R>(s.model.payload, b, Eigen::Map<const PayloadInput<R>>(v));
  };
  spec.x_init.assign(s.x_init.data(), s.x_init.data() + 12);
  for (int k = 0; k <= kN; ++k) spec.start.insert(spec.start.end(), s.sqp->x[k].data(), s.sqp->x[k].data() + 12);
  for (int k = 0; k < kN; ++k) spec.start.insert(spec.start.end(), s.sqp->u[k].data(), s.sqp->u[k].data() + 6 * R);
  const auto ip = SolveWithIpopt(spec);
  SqpSettings st;
  st.max_iterations = 300;
  const SqpStatus ss = s.sqp->Solve(prob, st);
  ASSERT_EQ(ss, SqpStatus::kConverged) << ToString(ss);
  double cost = prob.EvalTerminal(s.sqp->x[kN]);
  for (int k = 0; k < kN; ++k) cost += prob.StageCost(k, s.sqp->x[k], s.sqp->u[k]) + prob.BarrierSum(k, s.sqp->x[k]);
  EXPECT_NEAR(cost, ip->objective, 1e-4 * std::abs(ip->objective));
  double dx = 0.0;
  for (int k = 0; k <= kN; ++k)
    for (int i = 0; i < 12; ++i) dx = std::max(dx, std::abs(s.sqp->x[k](i) - ip->solution[static_cast<std::size_t>(12 * k + i)]));
  EXPECT_LT(dx, 1e-3);
}

}  // namespace
}  // namespace aclm::planning
