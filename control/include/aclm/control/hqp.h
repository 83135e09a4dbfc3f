#pragma once
// Hierarchical quadratic program (HQP) with strict priorities, equalities and inequalities at
// every level. Our own solver: fixed capacities, no heap after construction, warm-started from
// the previous solve (docs/wbc.md "HQP solver").
//
// Level k (k = 0 first, highest priority) solves, over the optimal set of levels 0..k-1,
//
//   min_x  ½‖A_k x − b_k‖² + ½‖w_k‖²   s.t.  l_k − w_k ≤ C_k x ≤ u_k + w_k,
//
// i.e. equalities in the least-squares sense and inequalities with least-squares slacks
// (w eliminated: ½ Σ dist(C_k x, [l_k, u_k])²). An infeasible level therefore returns slacks,
// never fails. The optimal set is then fixed for the lower levels: A_k x is frozen through a
// null-space basis Z (rank-revealing, so rank-deficient levels are normal), and every
// inequality row of level k becomes a hard constraint with its bounds relaxed by its slack.
// Each level is solved by a primal active-set method in the null-space coordinates v
// (x = x_{k−1} + Z v); v = 0 is always feasible for the hard rows, so no phase 1 is needed.
// A level with no freedom left (nz = 0) is "exhausted": its slacks are reported at the
// current x and nothing else happens. Two shortcuts reach the same points (docs/wbc.md "HQP
// speed"): a level with no hard rows above it solves its EQPs in the range space of its rows,
// and a level with one free dimension and no soft rows in closed form.
//
// A tiny Tikhonov term ½ε‖v‖² (ε = settings.regularization × scale) makes each level's
// problem strictly convex; among a level's optimal points it picks the one closest to the
// higher levels' solution.
//
// Problem data: rows of all levels are stored back to back; level k owns equality rows
// [eq_begin[k], eq_begin[k+1]) and inequality rows [ineq_begin[k], ineq_begin[k+1]).
// Infinite bounds (±inf) are allowed.

#include <Eigen/Core>
#include <array>
#include <cstdint>

namespace aclm::control {

inline constexpr int kHqpMaxVars = 48;
inline constexpr int kHqpMaxLevels = 6;
inline constexpr int kHqpMaxEqRows = 96;     // all levels together
inline constexpr int kHqpMaxIneqRows = 128;  // all levels together

enum class [[nodiscard]] HqpStatus : std::int32_t {
  kOk = 0,
  kIterationLimit = 1,  // the active-set cap was hit; x is feasible for the hard rows but
                        // not optimal (callers fall back to their last good output)
  kNonFinite = 2,       // NaN/inf in the data (other than infinite bounds) or in the result
  kInvalidProblem = 3,  // dimensions beyond capacity or inconsistent level offsets
};

constexpr const char* ToString(HqpStatus s) noexcept {
  switch (s) {
    case HqpStatus::kOk: return "ok";
    case HqpStatus::kIterationLimit: return "iteration limit";
    case HqpStatus::kNonFinite: return "non-finite";
    case HqpStatus::kInvalidProblem: return "invalid problem";
  }
  return "unknown";
}

using HqpRowMatrix = Eigen::Matrix<double, kHqpMaxEqRows, kHqpMaxVars>;
using HqpIneqMatrix = Eigen::Matrix<double, kHqpMaxIneqRows, kHqpMaxVars>;

// The problem (constant during a solve). Large: hold it in static storage or on the heap.
struct HqpProblem {
  int n = 0;       // variables
  int levels = 0;  // number of levels
  std::array<int, kHqpMaxLevels + 1> eq_begin{};    // row offsets into A, b
  std::array<int, kHqpMaxLevels + 1> ineq_begin{};  // row offsets into C, l, u
  HqpRowMatrix A;                                    // (Σ m_eq × n) equality rows
  Eigen::Matrix<double, kHqpMaxEqRows, 1> b;         // (Σ m_eq)
  HqpIneqMatrix C;                                   // (Σ m_in × n) inequality rows
  Eigen::Matrix<double, kHqpMaxIneqRows, 1> l;       // (Σ m_in) lower bounds (may be −inf)
  Eigen::Matrix<double, kHqpMaxIneqRows, 1> u;       // (Σ m_in) upper bounds (may be +inf)

  // Builder (allocation-free): Reset(n), then per level BeginLevel() and rows. Added rows
  // start zero (A, b, C) with infinite bounds.
  void Reset(int num_vars) noexcept;
  // Starts a new level; returns false beyond kHqpMaxLevels.
  bool BeginLevel() noexcept;
  // Appends rows to the current level; return the first row index, or −1 beyond capacity.
  // The caller fills A.row(i) / C.row(i), columns 0..n−1 (only those are read).
  int AddEqRows(int count) noexcept;
  int AddIneqRows(int count) noexcept;
  int EqRows(int level) const noexcept { return eq_begin[level + 1] - eq_begin[level]; }
  int IneqRows(int level) const noexcept { return ineq_begin[level + 1] - ineq_begin[level]; }
  int TotalEqRows() const noexcept { return eq_begin[levels]; }
  int TotalIneqRows() const noexcept { return ineq_begin[levels]; }
};

struct HqpSettings {
  int max_iterations = 100;       // active-set iterations over all levels
  double regularization = 1e-10;  // ε relative to the largest diagonal of the level Hessian
  int refinements = 2;  // proximal passes removing ε's bias (reuse the factorisation)
  double rank_tolerance = 1e-9;   // relative: a row is dependent below this residual norm
  double feasibility_tolerance = 1e-9;  // absolute, on a hard row's bound
  double multiplier_tolerance = 1e-10;  // relative to the gradient scale
  bool warm_start = true;
  // Update the working set's QR when a row joins it instead of refactorising (the same
  // factors up to round-off; false is for tests that compare the two).
  bool update_factors = true;
  // The other shortcuts of docs/wbc.md "HQP speed" (second round), each switchable so that a
  // replay can compare it with the null-space active-set path it replaces (false: the solver
  // of 0e834ce on that part, operation for operation): the EQPs of a level without hard rows
  // in the range space of its rows; the 1-D closed form of a level with one free dimension
  // and no soft rows; level 0's null space kept in compact WY form for the next level's
  // projections and null-space update.
  bool range_space = true;
  bool one_dimensional = true;
  bool compact_wy = true;
};

struct HqpLevelInfo {
  int iterations = 0;      // active-set iterations of this level
  int rank = 0;            // rank of the level's equality rows in the free space
  int free_dims = 0;       // nz before the level (0: exhausted)
  int active_hard = 0;     // hard rows in the working set at the end
  double eq_residual = 0;  // ‖A_k x − b_k‖
  double ineq_violation = 0;  // ‖w_k‖
  // Which solve the level's EQPs took (docs/wbc.md "HQP speed"): in the range space of its
  // rows (no hard rows above it, rows well independent), or the 1-D closed form (nz = 1, no
  // soft rows). Both false: the null-space active-set path (range_space is also false where
  // the range-space factor was rejected as ill-conditioned and the level fell back).
  bool range_space = false;
  bool one_dimensional = false;
};

// The result of a solve.
struct HqpSolution {
  int n = 0;
  Eigen::Matrix<double, kHqpMaxVars, 1> x;           // (n)
  Eigen::Matrix<double, kHqpMaxEqRows, 1> eq_slack;    // (Σ m_eq) A x − b, per level rows
  Eigen::Matrix<double, kHqpMaxIneqRows, 1> ineq_slack;  // (Σ m_in) C x − clamp(C x, l, u)
  std::array<HqpLevelInfo, kHqpMaxLevels> level{};
  int iterations = 0;  // total
  HqpStatus status = HqpStatus::kOk;
};

// Mutable workspace (≈ 0.54 MB): create once at start-up (heap or static), reuse every solve.
// Holds the warm start: the previous solve's x after each level, each level's final working
// set and its soft rows' final regime (docs/wbc.md "HQP speed").
struct HqpWorkspace {
  using Square = Eigen::Matrix<double, kHqpMaxVars, kHqpMaxVars>;
  using Vec = Eigen::Matrix<double, kHqpMaxVars, 1>;
  Square Z, Znew;  // (n × nz) orthonormal basis of the remaining freedom
  Square H_task;   // (nz × nz) level Hessian without the soft rows, + ε I
  Square H;        // (nz × nz) with the soft rows of the current regime
  Square Q;        // (nz × nz) Householder basis of the working set (Q1 | Q2)
  Square R;        // (r × r) upper triangular factor of the working set
  Square HQ2;      // (nz × nf)
  Square Hred;     // (nf × nf) reduced Hessian, then its Cholesky factor
  Square Kaa;      // (m_eq × m_eq) A_k Z (A_k Z)ᵀ + ε I (range-space levels)
  Square K;        // (m × m) B Bᵀ + ε I of the range-space EQP, then its Cholesky factor
  HqpRowMatrix At;  // (m_eq × nz) A_k Z
  HqpIneqMatrix S;  // (m_in × nz) C_k Z (soft rows of the level)
  HqpIneqMatrix G;  // (m_hard × nz) C_j Z for the hard rows (levels < k)
  HqpIneqMatrix E;  // (|W| × nz) working-set rows (scratch)
  Eigen::Matrix<double, kHqpMaxEqRows, 1> r;        // (m_eq) b − A x
  Eigen::Matrix<double, kHqpMaxEqRows, 1> r_p, r_v;  // (m_eq) A_k Z p, A_k Z v (range-space levels)
  Eigen::Matrix<double, kHqpMaxIneqRows, 1> s_lo, s_hi, s_val, s_dir;  // soft rows
  Eigen::Matrix<double, kHqpMaxIneqRows, 1> g_lo, g_hi, g_val, g_dir;  // hard rows
  Eigen::Matrix<double, kHqpMaxIneqRows, 1> hard_lo, hard_hi;  // relaxed bounds in x-space
  Eigen::Matrix<double, kHqpMaxIneqRows, 1> g_norm;  // (m_hard) ‖G_j‖∞ of the level
  Eigen::Matrix<double, kHqpMaxIneqRows, 1> c_norm;  // (m_in) ‖C_i‖∞ of each problem row (x-space)
  Eigen::Matrix<double, kHqpMaxIneqRows, 1> e;                  // (|W|) working-set rhs
  Eigen::Matrix<double, 2 * kHqpMaxIneqRows, 1> breaks;         // line-search breakpoints
  HqpIneqMatrix Sr;  // (n_regime × nz) soft rows in the least-squares model
  Eigen::Matrix<double, kHqpMaxIneqRows, 1> sr_target;
  Vec x, v, vhat, vc, p, c_task, c_soft, c, grad, tmp, tmp2, y, mu;
  std::array<std::int8_t, kHqpMaxIneqRows> regime{};  // soft row side in the model
  std::array<std::int8_t, kHqpMaxIneqRows> in_w{};    // hard row in the working set
  // Hard rows the QR found in the span of the working set when they joined it: they cannot
  // block (their value moves with the working set's rows, up to round-off) until the
  // working set loses an entry. Without this, a dependent row blocking at α = 0 joins, is
  // dropped, and blocks again forever (docs/wbc.md "HQP degeneracy").
  std::array<std::int8_t, kHqpMaxIneqRows> implied{};
  int last_added = -1;  // hard row that joined the working set at the last step, or −1
  int eqp_rank = 0;                                    // rank of the factorised working set
  // Working-set entries that Q, R factor (in order; −1: none). One less than w_count after a
  // row joined: the next factorisation appends it (AppendWorkingSetRow) instead of
  // refactorising. Dropping an entry resets it.
  int qr_count = -1;
  int qr_updates = 0;  // appends since construction (diagnostics, tests)
  std::array<int, kHqpMaxIneqRows> hard_row{};  // problem row of hard row j
  int hard_count = 0;
  // Working set: hard row index j and side (+1 upper, −1 lower, 0 pinned equality).
  std::array<int, kHqpMaxIneqRows> w_row{};
  std::array<int, kHqpMaxIneqRows> w_side{};
  int w_count = 0;
  std::array<int, kHqpMaxVars> kept{};  // working-set entries kept by the QR
  // Nonzero column range [lo, hi) of each problem row of A and C (sparse rows are projected
  // on their range alone).
  std::array<std::int16_t, kHqpMaxEqRows> a_lo{}, a_hi{};
  std::array<std::int16_t, kHqpMaxIneqRows> c_lo{}, c_hi{};
  // Z after the first null-space update from Z = I, in compact WY form as well:
  // Z = I_{:, r:} − U_wy Y_wyᵀ, r = wy_rank (0: not available; Z has been updated since, or
  // the update took the explicit path). While it holds, the dense rows' projections M Z and the
  // next null-space update go through it: r = 6 columns instead of n − 6 (docs/wbc.md "HQP speed").
  Square U_wy;       // (n × r) reflectors times their triangular factor, V T
  Square Y_wy;       // (n − r × r) the reflectors' rows r … n−1
  HqpIneqMatrix MU;  // (m × r) scratch: rows times U_wy
  int wy_rank = 0;

  // Warm start.
  bool have_previous = false;
  int previous_n = 0;
  Vec x_prev;  // final x of the previous solve
  Eigen::Matrix<double, kHqpMaxVars, kHqpMaxLevels> x_level_prev;  // (n × levels) its x after each level
  // Per level: problem inequality row and side of each working-set entry at the end.
  std::array<std::array<int, kHqpMaxVars>, kHqpMaxLevels> prev_w_row{};
  std::array<std::array<int, kHqpMaxVars>, kHqpMaxLevels> prev_w_side{};
  std::array<int, kHqpMaxLevels> prev_w_count{};
  // Per level: the soft rows' regime at the end (the first iteration's model guess), valid
  // where prev_ms[k] equals the level's row count.
  std::array<std::array<std::int8_t, kHqpMaxIneqRows>, kHqpMaxLevels> prev_regime{};
  std::array<int, kHqpMaxLevels> prev_ms{};
  std::array<int, kHqpMaxLevels + 1> prev_ineq_begin{};  // the previous problem's row offsets
  int prev_levels = 0;

  void ClearWarmStart() noexcept { have_previous = false; }
  // Carries the warm start over to a problem whose variables and inequality rows are a
  // re-arrangement of the previous one's (the WBC's stance switches, which add or remove a
  // foot's force columns and friction rows): new variable j was the previous variable
  // var_from[j] (−1: none; the next solve starts it where the level above leaves it), new inequality row i was the previous row
  // ineq_from[i] (−1: none), in the same level. Working-set entries and regime guesses of rows
  // without a counterpart are dropped. `problem` is the new problem (built: its n and row
  // offsets are read). The answer of the next solve does not depend on this, only its path.
  // No-op without a warm start. Allocation-free.
  void RemapWarmStart(const HqpProblem& problem, const int* var_from, const int* ineq_from) noexcept;
};

// Solves `problem`. No allocation, no exceptions. `solution` is fully written.
HqpStatus SolveHqp(const HqpProblem& problem, const HqpSettings& settings, HqpWorkspace* ws,
                   HqpSolution* solution) noexcept;

}  // namespace aclm::control
