// HQP solver tests: hand-made hierarchies with known answers, random hierarchies against an
// independent sequential-QP solution (python3-cvxopt, hqp_reference.py), warm start and the
// allocation guard.
#include "aclm/control/hqp.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "aclm/testing/alloc_guard.h"
#include "hqp_json.h"

namespace aclm::control {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Fixture {
  std::unique_ptr<HqpProblem> pb = std::make_unique<HqpProblem>();
  std::unique_ptr<HqpWorkspace> ws = std::make_unique<HqpWorkspace>();
  std::unique_ptr<HqpSolution> sol = std::make_unique<HqpSolution>();
  HqpSettings settings;
};

TEST(Hqp, StrictPriorityBetweenConflictingEqualities) {
  Fixture f;
  f.pb->Reset(2);
  ASSERT_TRUE(f.pb->BeginLevel());
  int r = f.pb->AddEqRows(1);
  f.pb->A.row(r) << 1.0, 1.0;  // x0 + x1 = 1
  f.pb->b(r) = 1.0;
  ASSERT_TRUE(f.pb->BeginLevel());
  r = f.pb->AddEqRows(2);
  f.pb->A.row(r) << 1.0, 0.0;  // x0 = 3   (conflicts with level 0 together with x1 = 3)
  f.pb->b(r) = 3.0;
  f.pb->A.row(r + 1) << 0.0, 1.0;
  f.pb->b(r + 1) = 3.0;
  ASSERT_EQ(SolveHqp(*f.pb, f.settings, f.ws.get(), f.sol.get()), HqpStatus::kOk);
  EXPECT_NEAR(f.sol->x(0) + f.sol->x(1), 1.0, 1e-12);  // level 0 exact
  EXPECT_NEAR(f.sol->x(0), 0.5, 1e-9);                 // level 1 least squares on the rest
  EXPECT_NEAR(f.sol->x(1), 0.5, 1e-9);
  EXPECT_NEAR(f.sol->eq_slack(1), -2.5, 1e-9);
  EXPECT_EQ(f.sol->level[0].rank, 1);
  EXPECT_EQ(f.sol->level[1].free_dims, 1);
}

TEST(Hqp, ActiveInequalityOfHigherLevelBlocksLowerLevel) {
  Fixture f;
  f.pb->Reset(2);
  ASSERT_TRUE(f.pb->BeginLevel());
  int r = f.pb->AddIneqRows(1);
  f.pb->C.row(r) << 1.0, 1.0;  // x0 + x1 ≤ 1
  f.pb->u(r) = 1.0;
  ASSERT_TRUE(f.pb->BeginLevel());
  r = f.pb->AddEqRows(2);
  f.pb->A.row(r) << 1.0, 0.0;
  f.pb->b(r) = 2.0;
  f.pb->A.row(r + 1) << 0.0, 1.0;
  f.pb->b(r + 1) = 1.0;
  ASSERT_EQ(SolveHqp(*f.pb, f.settings, f.ws.get(), f.sol.get()), HqpStatus::kOk);
  // Projection of (2, 1) onto x0 + x1 ≤ 1: (1, 0).
  EXPECT_NEAR(f.sol->x(0), 1.0, 1e-9);
  EXPECT_NEAR(f.sol->x(1), 0.0, 1e-9);
  EXPECT_NEAR(f.sol->ineq_slack(0), 0.0, 1e-12);
  EXPECT_EQ(f.sol->level[1].active_hard, 1);
}

TEST(Hqp, InfeasibleLevelReturnsLeastSquaresSlacks) {
  Fixture f;
  f.pb->Reset(3);
  ASSERT_TRUE(f.pb->BeginLevel());
  int r = f.pb->AddIneqRows(2);
  f.pb->C.row(r) << 1.0, 0.0, 0.0;  // x0 ≥ 1
  f.pb->l(r) = 1.0;
  f.pb->C.row(r + 1) << 1.0, 0.0, 0.0;  // x0 ≤ −1
  f.pb->u(r + 1) = -1.0;
  ASSERT_TRUE(f.pb->BeginLevel());
  r = f.pb->AddEqRows(3);
  f.pb->A.topRows<3>().setIdentity();
  f.pb->b.head<3>() << 5.0, 2.0, -3.0;
  ASSERT_EQ(SolveHqp(*f.pb, f.settings, f.ws.get(), f.sol.get()), HqpStatus::kOk);
  EXPECT_NEAR(f.sol->x(0), 0.0, 1e-9);  // the least-squares compromise of the two rows
  EXPECT_NEAR(f.sol->ineq_slack(0), -1.0, 1e-9);
  EXPECT_NEAR(f.sol->ineq_slack(1), 1.0, 1e-9);
  // The lower level may not move x0 (its slacks are fixed) but gets the rest.
  EXPECT_NEAR(f.sol->x(1), 2.0, 1e-9);
  EXPECT_NEAR(f.sol->x(2), -3.0, 1e-9);
}

TEST(Hqp, ExhaustedLevelsAreNormal) {
  Fixture f;
  f.pb->Reset(3);
  ASSERT_TRUE(f.pb->BeginLevel());
  int r = f.pb->AddEqRows(4);  // rank 3 (one dependent row), consistent
  f.pb->A.row(r) << 1, 0, 0;
  f.pb->A.row(r + 1) << 0, 1, 0;
  f.pb->A.row(r + 2) << 1, 1, 0;
  f.pb->A.row(r + 3) << 0, 0, 1;
  f.pb->b.head<4>() << 1, 2, 3, 4;
  ASSERT_TRUE(f.pb->BeginLevel());
  r = f.pb->AddEqRows(3);
  f.pb->A.block(r, 0, 3, 3).setIdentity();
  f.pb->b.segment<3>(r).setZero();
  ASSERT_TRUE(f.pb->BeginLevel());
  r = f.pb->AddIneqRows(1);
  f.pb->C.row(r) << 1, 0, 0;
  f.pb->u(r) = 0.0;  // violated, but no freedom left
  ASSERT_EQ(SolveHqp(*f.pb, f.settings, f.ws.get(), f.sol.get()), HqpStatus::kOk);
  EXPECT_EQ(f.sol->level[0].rank, 3);
  EXPECT_EQ(f.sol->level[1].free_dims, 0);
  EXPECT_EQ(f.sol->level[2].free_dims, 0);
  EXPECT_NEAR(f.sol->x(0), 1.0, 1e-12);
  EXPECT_NEAR(f.sol->x(1), 2.0, 1e-12);
  EXPECT_NEAR(f.sol->x(2), 4.0, 1e-12);
  EXPECT_NEAR(f.sol->ineq_slack(0), 1.0, 1e-12);
}

TEST(Hqp, RejectsNonFiniteAndBadBounds) {
  Fixture f;
  f.pb->Reset(2);
  ASSERT_TRUE(f.pb->BeginLevel());
  int r = f.pb->AddEqRows(1);
  f.pb->A.row(r) << std::nan(""), 1.0;
  EXPECT_EQ(SolveHqp(*f.pb, f.settings, f.ws.get(), f.sol.get()), HqpStatus::kNonFinite);
  f.pb->A.row(r) << 1.0, 1.0;
  r = f.pb->AddIneqRows(1);
  f.pb->C.row(r) << 1.0, 0.0;
  f.pb->l(r) = 2.0;
  f.pb->u(r) = 1.0;  // l > u
  EXPECT_EQ(SolveHqp(*f.pb, f.settings, f.ws.get(), f.sol.get()), HqpStatus::kInvalidProblem);
  f.pb->n = kHqpMaxVars + 1;
  EXPECT_EQ(SolveHqp(*f.pb, f.settings, f.ws.get(), f.sol.get()), HqpStatus::kInvalidProblem);
}

TEST(Hqp, IterationCapIsReported) {
  Fixture f;
  f.settings.max_iterations = 1;
  f.pb->Reset(2);
  ASSERT_TRUE(f.pb->BeginLevel());
  int r = f.pb->AddIneqRows(2);
  f.pb->C.row(r) << 1.0, 0.0;
  f.pb->u(r) = 0.0;
  f.pb->C.row(r + 1) << 0.0, 1.0;
  f.pb->u(r + 1) = 0.0;
  ASSERT_TRUE(f.pb->BeginLevel());
  r = f.pb->AddEqRows(2);
  f.pb->A.topRows<2>().setIdentity();
  f.pb->b.head<2>() << 1.0, 1.0;
  EXPECT_EQ(SolveHqp(*f.pb, f.settings, f.ws.get(), f.sol.get()), HqpStatus::kIterationLimit);
  // Still feasible for the hard rows.
  EXPECT_LE(f.sol->x(0), 1e-12);
  EXPECT_LE(f.sol->x(1), 1e-12);
}

// A degenerate vertex: the higher level leaves x0 ≤ 0 and a row nearly parallel to it
// (x0 + 1e-10 x1 ≤ 0: dependent within the QR's rank tolerance, yet moved by a step along
// x1) both active at x = 0. The lower level pulls x towards (1, 1). The solver blocks on
// x0, then the second row blocks the step along x1 at α = 0, joins the working set and is
// dropped by the QR as dependent. It used to block again every iteration until the cap (the
// WBC's fallbacks on flat ground and in the narrow turn, docs/wbc.md "HQP degeneracy").
TEST(Hqp, ADependentRowBlockingAtAZeroStepDoesNotCycle) {
  Fixture f;
  f.pb->Reset(2);
  ASSERT_TRUE(f.pb->BeginLevel());
  int r = f.pb->AddIneqRows(2);
  f.pb->C.row(r) << 1.0, 0.0;
  f.pb->u(r) = 0.0;
  f.pb->C.row(r + 1) << 1.0, 1e-10;
  f.pb->u(r + 1) = 0.0;
  ASSERT_TRUE(f.pb->BeginLevel());
  r = f.pb->AddEqRows(2);
  f.pb->A.topRows<2>().setIdentity();
  f.pb->b.head<2>() << 1.0, 1.0;
  ASSERT_EQ(SolveHqp(*f.pb, f.settings, f.ws.get(), f.sol.get()), HqpStatus::kOk);
  EXPECT_LT(f.sol->iterations, 20);
  EXPECT_NEAR(f.sol->x(0), 0.0, 1e-9);
  EXPECT_NEAR(f.sol->x(1), 1.0, 1e-6);
  // The nearly dependent row is violated by round-off at most.
  EXPECT_LE(f.sol->x(0) + 1e-10 * f.sol->x(1), 1e-9);
}

// A warm start whose working set holds a row that is no longer active at the start point.
// First solve: x0 ≤ 1 and x1 ≤ 0 end in the working set, x0 + x1 ≤ 5 is slack. Second
// solve: that bound tightens to 0, the warm start cannot move (the tightened row blocks at
// once), and x0 ≤ 1 is still in the working set but inactive. The step towards the working
// set's solution moves x0 + x1 (in the span of the other two), so it blocks at α = 0, joins,
// and was dropped by the QR as dependent: forever. The inactive guess now leaves first.
TEST(Hqp, AnInactiveWarmStartGuessDoesNotCycle) {
  Fixture f;
  auto build = [&](double sum_bound) {
    f.pb->Reset(3);
    ASSERT_TRUE(f.pb->BeginLevel());
    int r = f.pb->AddIneqRows(3);
    f.pb->C.row(r) << 1.0, 0.0, 0.0;  // x0 ≤ 1
    f.pb->u(r) = 1.0;
    f.pb->C.row(r + 1) << 0.0, 1.0, 0.0;  // x1 ≤ 0
    f.pb->u(r + 1) = 0.0;
    f.pb->C.row(r + 2) << 1.0, 1.0, 0.0;  // x0 + x1 ≤ sum_bound
    f.pb->u(r + 2) = sum_bound;
    ASSERT_TRUE(f.pb->BeginLevel());
    r = f.pb->AddEqRows(3);
    f.pb->A.topRows<3>().setIdentity();
    f.pb->b.head<3>() << 2.0, 2.0, 1.0;
  };
  build(5.0);
  ASSERT_EQ(SolveHqp(*f.pb, f.settings, f.ws.get(), f.sol.get()), HqpStatus::kOk);
  EXPECT_NEAR(f.sol->x(0), 1.0, 1e-9);
  EXPECT_NEAR(f.sol->x(1), 0.0, 1e-9);
  EXPECT_EQ(f.sol->level[1].active_hard, 2);
  build(0.0);
  ASSERT_EQ(SolveHqp(*f.pb, f.settings, f.ws.get(), f.sol.get()), HqpStatus::kOk);
  EXPECT_LT(f.sol->iterations, 20);
  // Projection of (2, 2) onto {x1 ≤ 0, x0 + x1 ≤ 0, x0 ≤ 1}: (0, 0); x2 is free.
  EXPECT_NEAR(f.sol->x(0), 0.0, 1e-9);
  EXPECT_NEAR(f.sol->x(1), 0.0, 1e-9);
  EXPECT_NEAR(f.sol->x(2), 1.0, 1e-9);
}

// A working-set entry the warm start carries over as pinned (side 0: the row was violated at
// its own level in the previous solve) while the row is inside its bounds in this one. As an
// equality at its upper bound it was never dropped (pinned entries have no multiplier test and
// count as active), so the level ended on the bound: x0 = 1 instead of 0.2 (docs/wbc.md
// "Tried and reverted").
TEST(Hqp, AStalePinnedWarmStartGuessIsDropped) {
  Fixture f;
  auto build = [&](double sum) {
    f.pb->Reset(3);
    ASSERT_TRUE(f.pb->BeginLevel());
    int r = f.pb->AddEqRows(1);
    f.pb->A.row(r) << 1.0, 1.0, 0.0;  // x0 + x1 = sum
    f.pb->b(r) = sum;
    r = f.pb->AddIneqRows(2);
    f.pb->C.row(r) << 1.0, 0.0, 0.0;  // x0 ≤ 1
    f.pb->u(r) = 1.0;
    f.pb->C.row(r + 1) << 0.0, 1.0, 0.0;  // x1 ≤ 1
    f.pb->u(r + 1) = 1.0;
    ASSERT_TRUE(f.pb->BeginLevel());
    r = f.pb->AddEqRows(2);
    f.pb->A.row(r) << 1.0, 0.0, 0.0;  // x0 = 0.2
    f.pb->b(r) = 0.2;
    f.pb->A.row(r + 1) << 0.0, 0.0, 1.0;  // x2 = 3
    f.pb->b(r + 1) = 3.0;
  };
  for (const bool shortcuts : {true, false}) {
    f.settings.update_factors = f.settings.range_space = f.settings.one_dimensional = f.settings.compact_wy = shortcuts;
    f.ws->ClearWarmStart();
    // x0 + x1 = 4 against both bounds: least-squares slacks, both rows pinned at 5/3.
    build(4.0);
    ASSERT_EQ(SolveHqp(*f.pb, f.settings, f.ws.get(), f.sol.get()), HqpStatus::kOk);
    EXPECT_NEAR(f.sol->x(0), 5.0 / 3.0, 1e-9);
    EXPECT_NEAR(f.sol->ineq_slack(0), 2.0 / 3.0, 1e-9);
    EXPECT_EQ(f.sol->level[1].active_hard, 1);  // one pinned row (the other is dependent)
    // x0 + x1 = 1: both rows inside their bounds; level 1 reaches x0 = 0.2 exactly.
    build(1.0);
    ASSERT_EQ(SolveHqp(*f.pb, f.settings, f.ws.get(), f.sol.get()), HqpStatus::kOk);
    EXPECT_NEAR(f.sol->x(0), 0.2, 1e-9) << "shortcuts " << shortcuts;
    EXPECT_NEAR(f.sol->x(1), 0.8, 1e-9) << "shortcuts " << shortcuts;
    EXPECT_NEAR(f.sol->x(2), 3.0, 1e-9) << "shortcuts " << shortcuts;
    EXPECT_EQ(f.sol->level[1].active_hard, 0) << "shortcuts " << shortcuts;
  }
}

// Two of robot 1's problems in the narrow turn (two-robots-narrow-turn-box, seed 3, 16.894 and
// 17.894 s; recorded by aclm run --dump-wbc-problems with main's solver of 0e834ce). In the
// first a joint-acceleration row of level 2 (row 38) is violated and pinned; in the second it
// is inside its bounds, and in the last level's one free dimension (the two stance feet's
// internal force) its coefficient is round-off (6e-17). Warm-started from the first, the
// null-space path kept the pinned guess as an equality with that coefficient, its solution
// 3e17 was no descent, and the last level ended where it started: cost 49.66 instead of 45.91,
// the feet's forces 33 N apart from the optimum; the 1-D closed form, which reads no working
// set, found the optimum, so the two paths answered differently (docs/wbc.md "Tried and
// reverted"). Every combination of the shortcuts must give the cold solve's answer.
TEST(Hqp, NarrowTurnLastLevelIsSolvedWhateverThePath) {
  std::ifstream in(ACLM_HQP_NARROW_TURN_PAIR);
  ASSERT_TRUE(in.good()) << ACLM_HQP_NARROW_TURN_PAIR;
  const nlohmann::json seq = nlohmann::json::parse(in).at("sequence");
  ASSERT_EQ(seq.size(), 2u);
  Fixture cold;
  testing::ProblemFromJson(seq[1].at("problem"), cold.pb.get());
  cold.settings.max_iterations = 300;  // the WBC's
  ASSERT_EQ(SolveHqp(*cold.pb, cold.settings, cold.ws.get(), cold.sol.get()), HqpStatus::kOk);
  const int n = cold.pb->n, last = cold.pb->levels - 1;
  auto last_cost = [&](const HqpSolution& s) {
    return 0.5 * s.eq_slack.segment(cold.pb->eq_begin[static_cast<std::size_t>(last)], cold.pb->EqRows(last)).squaredNorm();
  };
  EXPECT_NEAR(last_cost(*cold.sol), 45.9119121, 1e-6);
  double scale = 1.0;
  for (int c = 0; c < n; ++c) scale = std::max(scale, std::abs(cold.sol->x(c)));
  for (int mask = 0; mask < 16; ++mask) {
    Fixture f;
    f.settings.max_iterations = 300;
    f.settings.update_factors = (mask & 1) != 0;
    f.settings.range_space = (mask & 2) != 0;
    f.settings.one_dimensional = (mask & 4) != 0;
    f.settings.compact_wy = (mask & 8) != 0;
    for (std::size_t i = 0; i < seq.size(); ++i) {
      testing::ProblemFromJson(seq[i].at("problem"), f.pb.get());
      ASSERT_EQ(SolveHqp(*f.pb, f.settings, f.ws.get(), f.sol.get()), HqpStatus::kOk) << "mask " << mask;
    }
    EXPECT_NEAR(last_cost(*f.sol), last_cost(*cold.sol), 1e-6) << "mask " << mask;
    for (int c = 0; c < n; ++c) EXPECT_NEAR(f.sol->x(c), cold.sol->x(c), 1e-9 * scale) << "mask " << mask << " x " << c;
  }
}

struct Reference {
  nlohmann::json cases;
};

nlohmann::json LoadReference(int seed, int cases) {
  const std::string python = ACLM_CVXOPT_PYTHON;
  if (python.empty()) {
    ADD_FAILURE() << "no python3 with cvxopt and numpy was found at configure time "
                     "(toolchain/install-deps.sh installs python3-cvxopt)";
    return {};
  }
  const char* bin = std::getenv("ACLM_BINARY_DIR");
  const std::string out = std::string(bin ? bin : ".") + "/hqp_reference_" +
                          std::to_string(seed) + ".json";
  const std::string cmd = python + " " + ACLM_HQP_REFERENCE_SCRIPT + " --seed " +
                          std::to_string(seed) + " --cases " + std::to_string(cases) +
                          " --out " + out;
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    ADD_FAILURE() << "reference script failed: " << cmd;
    return {};
  }
  std::ifstream in(out);
  return nlohmann::json::parse(in);
}

// Random hierarchies (strict priority, active inequalities, infeasible and rank-deficient
// levels) against cvxopt's sequential QPs: every level's slacks agree, and x where unique.
TEST(Hqp, MatchesSequentialQpReferenceOnRandomHierarchies) {
  const nlohmann::json cases = LoadReference(11, 60);
  ASSERT_EQ(cases.size(), 60u);
  Fixture f;
  int infeasible_levels = 0, rank_deficient_levels = 0, active_rows = 0;
  int range_space_levels = 0, range_space_fallbacks = 0;
  for (std::size_t c = 0; c < cases.size(); ++c) {
    const auto& cs = cases[c];
    testing::ProblemFromJson(cs.at("problem"), f.pb.get());
    f.ws->ClearWarmStart();
    ASSERT_EQ(SolveHqp(*f.pb, f.settings, f.ws.get(), f.sol.get()), HqpStatus::kOk) << "case " << c;
    const auto& ref = cs.at("reference");
    for (int k = 0; k < f.pb->levels; ++k) {
      const auto& rl = ref.at("levels")[static_cast<std::size_t>(k)];
      const auto& es = rl.at("eq_slack");
      const auto& is = rl.at("ineq_slack");
      for (int i = 0; i < f.pb->EqRows(k); ++i) {
        EXPECT_NEAR(f.sol->eq_slack(f.pb->eq_begin[k] + i), es[static_cast<std::size_t>(i)].get<double>(), 2e-5)
            << "case " << c << " (" << cs.at("kind") << ") level " << k << " eq row " << i;
      }
      for (int i = 0; i < f.pb->IneqRows(k); ++i) {
        const double w = f.sol->ineq_slack(f.pb->ineq_begin[k] + i);
        EXPECT_NEAR(w, is[static_cast<std::size_t>(i)].get<double>(), 2e-5)
            << "case " << c << " (" << cs.at("kind") << ") level " << k << " ineq row " << i;
        if (std::abs(w) > 1e-6) ++infeasible_levels;
      }
      if (f.sol->level[static_cast<std::size_t>(k)].free_dims > 0 &&
          f.sol->level[static_cast<std::size_t>(k)].rank <
              std::min(f.pb->EqRows(k), f.sol->level[static_cast<std::size_t>(k)].free_dims)) {
        ++rank_deficient_levels;
      }
      active_rows += f.sol->level[static_cast<std::size_t>(k)].active_hard;
      if (f.pb->ineq_begin[k] == 0 && f.pb->IneqRows(k) > 0 && f.sol->level[static_cast<std::size_t>(k)].free_dims > 0) {
        if (f.sol->level[static_cast<std::size_t>(k)].range_space) {
          ++range_space_levels;
        } else {
          ++range_space_fallbacks;  // no hard rows above, but rows nearly dependent (or too many)
        }
      }
    }
    if (cs.at("x_unique").get<bool>()) {
      for (int i = 0; i < f.pb->n; ++i) {
        EXPECT_NEAR(f.sol->x(i), ref.at("x")[static_cast<std::size_t>(i)].get<double>(), 2e-5)
            << "case " << c << " x " << i;
      }
    }
  }
  // The set must exercise what it claims to.
  EXPECT_GT(infeasible_levels, 10);
  EXPECT_GT(rank_deficient_levels, 5);
  EXPECT_GT(active_rows, 10);
  // Both sides of the range-space solve's conditioning check.
  EXPECT_GT(range_space_levels, 5);
  EXPECT_GT(range_space_fallbacks, 0);
}

// Warm start: re-solving a perturbed problem from the previous solution gives the cold
// answer, and the solve allocates nothing.
TEST(Hqp, WarmStartAgreesWithColdAndDoesNotAllocate) {
  const nlohmann::json cases = LoadReference(5, 12);
  ASSERT_EQ(cases.size(), 12u);
  Fixture warm, cold;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 1e-3);
  for (const auto& cs : cases) {
    testing::ProblemFromJson(cs.at("problem"), warm.pb.get());
    warm.ws->ClearWarmStart();
    ASSERT_EQ(SolveHqp(*warm.pb, warm.settings, warm.ws.get(), warm.sol.get()), HqpStatus::kOk);
    const int first_iterations = warm.sol->iterations;
    for (int i = 0; i < warm.pb->TotalEqRows(); ++i) warm.pb->b(i) += noise(rng);
    *cold.pb = *warm.pb;
    cold.ws->ClearWarmStart();
    ASSERT_EQ(SolveHqp(*cold.pb, cold.settings, cold.ws.get(), cold.sol.get()), HqpStatus::kOk);
    HqpStatus st;
    {
      aclm::testing::AllocGuard guard;
      st = SolveHqp(*warm.pb, warm.settings, warm.ws.get(), warm.sol.get());
      EXPECT_EQ(guard.allocations(), 0);
    }
    ASSERT_EQ(st, HqpStatus::kOk);
    EXPECT_GT(warm.sol->iterations, 0);  // it did the work
    EXPECT_GT(first_iterations, 0);
    // Slacks are unique; x only where the hierarchy ends with a full-rank level (elsewhere
    // the flat directions are fixed only by the ε term, to ≈ cond·1e-16).
    for (int i = 0; i < warm.pb->TotalEqRows(); ++i)
      EXPECT_NEAR(warm.sol->eq_slack(i), cold.sol->eq_slack(i), 1e-7);
    for (int i = 0; i < warm.pb->TotalIneqRows(); ++i)
      EXPECT_NEAR(warm.sol->ineq_slack(i), cold.sol->ineq_slack(i), 1e-7);
    if (cs.at("x_unique").get<bool>()) {
      for (int i = 0; i < warm.pb->n; ++i) EXPECT_NEAR(warm.sol->x(i), cold.sol->x(i), 1e-7);
    }
  }
}

// The WBC's stance switches re-arrange the variables and inequality rows, and RemapWarmStart
// carries the warm start over to the new layout. Here: every variable and every level's
// inequality rows in reverse order, the first variable and first inequality row declared new
// (no counterpart), and b perturbed. The remapped warm solve gives the cold answer (the start
// changes only the path) and, with the remap, allocates nothing.
TEST(Hqp, RemappedWarmStartAgreesWithColdAndDoesNotAllocate) {
  const nlohmann::json cases = LoadReference(5, 12);
  ASSERT_EQ(cases.size(), 12u);
  Fixture first, warm, cold;
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0.0, 1e-3);
  int remapped_rows = 0;
  for (const auto& cs : cases) {
    testing::ProblemFromJson(cs.at("problem"), first.pb.get());
    warm.ws->ClearWarmStart();
    ASSERT_EQ(SolveHqp(*first.pb, warm.settings, warm.ws.get(), warm.sol.get()), HqpStatus::kOk);
    const HqpProblem& a = *first.pb;
    HqpProblem& b = *warm.pb;
    const int n = a.n;
    b.Reset(n);
    std::array<int, kHqpMaxVars> var_from{};
    std::array<int, kHqpMaxIneqRows> ineq_from{};
    for (int j = 0; j < n; ++j) var_from[static_cast<std::size_t>(j)] = n - 1 - j;
    var_from[0] = -1;
    for (int k = 0; k < a.levels; ++k) {
      ASSERT_TRUE(b.BeginLevel());
      const int me = a.EqRows(k), mi = a.IneqRows(k);
      const int re = b.AddEqRows(me);
      for (int i = 0; i < me; ++i) {
        for (int j = 0; j < n; ++j) b.A(re + i, j) = a.A(a.eq_begin[k] + i, n - 1 - j);
        b.b(re + i) = a.b(a.eq_begin[k] + i) + noise(rng);
      }
      const int ri = b.AddIneqRows(mi);
      for (int i = 0; i < mi; ++i) {
        const int from = a.ineq_begin[k] + mi - 1 - i;
        for (int j = 0; j < n; ++j) b.C(ri + i, j) = a.C(from, n - 1 - j);
        b.l(ri + i) = a.l(from);
        b.u(ri + i) = a.u(from);
        ineq_from[static_cast<std::size_t>(ri + i)] = from;
        ++remapped_rows;
      }
    }
    if (b.TotalIneqRows() > 0) ineq_from[0] = -1;
    *cold.pb = b;
    cold.ws->ClearWarmStart();
    ASSERT_EQ(SolveHqp(*cold.pb, cold.settings, cold.ws.get(), cold.sol.get()), HqpStatus::kOk);
    HqpStatus st;
    {
      aclm::testing::AllocGuard guard;
      warm.ws->RemapWarmStart(b, var_from.data(), ineq_from.data());
      st = SolveHqp(b, warm.settings, warm.ws.get(), warm.sol.get());
      EXPECT_EQ(guard.allocations(), 0);
    }
    ASSERT_EQ(st, HqpStatus::kOk);
    for (int i = 0; i < b.TotalEqRows(); ++i)
      EXPECT_NEAR(warm.sol->eq_slack(i), cold.sol->eq_slack(i), 1e-7);
    for (int i = 0; i < b.TotalIneqRows(); ++i)
      EXPECT_NEAR(warm.sol->ineq_slack(i), cold.sol->ineq_slack(i), 1e-7);
    if (cs.at("x_unique").get<bool>()) {
      for (int i = 0; i < n; ++i) EXPECT_NEAR(warm.sol->x(i), cold.sol->x(i), 1e-7);
    }
  }
  EXPECT_GT(remapped_rows, 20);
}

// Logged WBC problems (aclm bench wbc --dump-problems: one robot trotting, 37 and 43
// variables), replayed in order through one workspace as the WBC solves them (warm-started,
// cold after a stance switch), give the x that the solver of 777bfc2 wrote into the file.
// The problems' x is unique (the last level is full rank), so any change of the solver's path
// (factorisation reuse, warm-started active sets) may only move x by round-off.
TEST(Hqp, ReplayedWbcProblemsGiveTheRecordedSolutions) {
  std::ifstream in(ACLM_HQP_WBC_SEQUENCE);
  ASSERT_TRUE(in.good()) << ACLM_HQP_WBC_SEQUENCE;
  const nlohmann::json seq = nlohmann::json::parse(in).at("sequence");
  ASSERT_EQ(seq.size(), 8u);
  Fixture f;
  for (std::size_t i = 0; i < seq.size(); ++i) {
    testing::ProblemFromJson(seq[i].at("problem"), f.pb.get());
    if (seq[i].at("cold").get<bool>()) f.ws->ClearWarmStart();
    f.sol->x.setConstant(std::nan(""));
    HqpStatus st;
    {
      aclm::testing::AllocGuard guard;
      st = SolveHqp(*f.pb, f.settings, f.ws.get(), f.sol.get());
      EXPECT_EQ(guard.allocations(), 0);
    }
    ASSERT_EQ(st, HqpStatus::kOk) << "problem " << i;
    const auto& x_ref = seq[i].at("x");
    ASSERT_EQ(x_ref.size(), static_cast<std::size_t>(f.pb->n));
    double scale = 1.0;
    for (const auto& v : x_ref) scale = std::max(scale, std::abs(v.get<double>()));
    for (int c = 0; c < f.pb->n; ++c) {
      EXPECT_NEAR(f.sol->x(c), x_ref[static_cast<std::size_t>(c)].get<double>(), 1e-9 * scale)
          << "problem " << i << " x " << c;
    }
  }
}

// The two closed-form paths against the null-space active-set path on the recorded WBC
// problems: the contact level (no hard rows above it) in the range space of its rows, and the
// trot's last level (one free dimension, no soft rows) in closed form. The same problems with
// one zero inequality row added to level 0 (a hard row for every later level that never
// constrains anything) and one to the last level (a soft row that costs nothing) take the
// active-set path on every later level; x must agree to round-off. The fast paths run under the
// allocation guard.
TEST(Hqp, RangeSpaceAndOneDimensionalLevelsAgreeWithTheActiveSetPath) {
  std::ifstream in(ACLM_HQP_WBC_SEQUENCE);
  ASSERT_TRUE(in.good()) << ACLM_HQP_WBC_SEQUENCE;
  const nlohmann::json seq = nlohmann::json::parse(in).at("sequence");
  Fixture fast, slow;
  int range_space_levels = 0, one_dimensional_levels = 0;
  for (std::size_t i = 0; i < seq.size(); ++i) {
    const nlohmann::json& pj = seq[i].at("problem");
    testing::ProblemFromJson(pj, fast.pb.get());
    nlohmann::json padded = pj;
    const int n = pj.at("n").get<int>();
    auto& levels = padded.at("levels");
    for (std::size_t k : {std::size_t{0}, levels.size() - 1}) {
      levels[k]["C"].push_back(std::vector<double>(static_cast<std::size_t>(n), 0.0));
      levels[k]["l"].push_back(-1.0);
      levels[k]["u"].push_back(1.0);
    }
    testing::ProblemFromJson(padded, slow.pb.get());
    fast.ws->ClearWarmStart();
    slow.ws->ClearWarmStart();
    fast.sol->x.setConstant(std::nan(""));
    HqpStatus st;
    {
      aclm::testing::AllocGuard guard;
      st = SolveHqp(*fast.pb, fast.settings, fast.ws.get(), fast.sol.get());
      EXPECT_EQ(guard.allocations(), 0);
    }
    ASSERT_EQ(st, HqpStatus::kOk) << "problem " << i;
    ASSERT_EQ(SolveHqp(*slow.pb, slow.settings, slow.ws.get(), slow.sol.get()), HqpStatus::kOk)
        << "problem " << i;
    for (int k = 0; k < fast.pb->levels; ++k) {
      // (The padded level 0 itself has no hard rows above it: range space there.)
      if (k > 0) {
        EXPECT_FALSE(slow.sol->level[static_cast<std::size_t>(k)].range_space) << "problem " << i << " level " << k;
      }
      EXPECT_FALSE(slow.sol->level[static_cast<std::size_t>(k)].one_dimensional) << "problem " << i << " level " << k;
      if (fast.sol->level[static_cast<std::size_t>(k)].range_space) ++range_space_levels;
      if (fast.sol->level[static_cast<std::size_t>(k)].one_dimensional) ++one_dimensional_levels;
    }
    EXPECT_TRUE(fast.sol->level[1].range_space) << "problem " << i;
    double scale = 1.0;
    for (int c = 0; c < n; ++c) scale = std::max(scale, std::abs(slow.sol->x(c)));
    for (int c = 0; c < n; ++c) {
      EXPECT_NEAR(fast.sol->x(c), slow.sol->x(c), 1e-9 * scale) << "problem " << i << " x " << c;
    }
  }
  EXPECT_EQ(range_space_levels, static_cast<int>(seq.size()));
  EXPECT_GE(one_dimensional_levels, 1);  // the trot problems' last level
}

// The working set's QR updated when a row joins (AppendWorkingSetRow) against a
// refactorisation at every change (settings.update_factors = false): the recorded WBC problems
// (stance and touchdowns grow level 2's working set row by row) and 40 random hierarchies.
// The factors agree to round-off, so x does (≤ 3e-11 relative where both take the same
// iterations; up to 3e-10 where round-off changes the path by an iteration or two, the
// solver's termination tolerance); the updates run under the allocation guard and must happen.
TEST(Hqp, WorkingSetQrUpdatesAgreeWithRefactorisation) {
  std::ifstream in(ACLM_HQP_WBC_SEQUENCE);
  ASSERT_TRUE(in.good()) << ACLM_HQP_WBC_SEQUENCE;
  const nlohmann::json seq = nlohmann::json::parse(in).at("sequence");
  std::vector<nlohmann::json> problems;
  for (const auto& e : seq) problems.push_back(e.at("problem"));
  const nlohmann::json cases = LoadReference(12, 40);
  for (const auto& c : cases) problems.push_back(c.at("problem"));
  Fixture upd, ref;
  ref.settings.update_factors = false;
  upd.settings.max_iterations = ref.settings.max_iterations = 300;
  double worst = 0.0;
  int wbc_updates = 0;
  for (std::size_t i = 0; i < problems.size(); ++i) {
    testing::ProblemFromJson(problems[i], upd.pb.get());
    testing::ProblemFromJson(problems[i], ref.pb.get());
    upd.ws->ClearWarmStart();
    ref.ws->ClearWarmStart();
    const int updates_before = upd.ws->qr_updates;
    HqpStatus st;
    {
      aclm::testing::AllocGuard guard;
      st = SolveHqp(*upd.pb, upd.settings, upd.ws.get(), upd.sol.get());
      EXPECT_EQ(guard.allocations(), 0);
    }
    ASSERT_EQ(st, HqpStatus::kOk) << "problem " << i;
    ASSERT_EQ(SolveHqp(*ref.pb, ref.settings, ref.ws.get(), ref.sol.get()), HqpStatus::kOk) << "problem " << i;
    EXPECT_EQ(ref.ws->qr_updates, 0);
    if (i < seq.size()) wbc_updates += upd.ws->qr_updates - updates_before;
    double scale = 1.0;
    for (int c = 0; c < upd.pb->n; ++c) scale = std::max(scale, std::abs(ref.sol->x(c)));
    for (int c = 0; c < upd.pb->n; ++c) {
      worst = std::max(worst, std::abs(upd.sol->x(c) - ref.sol->x(c)) / scale);
      EXPECT_NEAR(upd.sol->x(c), ref.sol->x(c), 1e-9 * scale) << "problem " << i << " x " << c;
    }
  }
  EXPECT_GT(wbc_updates, 0);  // the stance and touchdown problems grow level 2's working set
  std::printf("working-set QR updates against refactorisation: max |dx| / max(1, |x|) = %.3g\n", worst);
}

}  // namespace
}  // namespace aclm::control
