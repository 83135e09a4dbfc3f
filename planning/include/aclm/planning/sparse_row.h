#pragma once
// A constraint gradient with few nonzeros (every barrier term touches ≤ 12 variables), and
// the sinks that turn barrier terms into merit values or Gauss–Newton quadratic models.
// Indices address the stacked [x; u_full] vector of the subsystem.

#include <array>

#include "aclm/planning/math.h"

namespace aclm::planning {

struct SparseRow {
  static constexpr int kMax = 12;
  int n = 0;
  std::array<int, kMax> idx{};
  std::array<double, kMax> val{};
  void Clear() { n = 0; }
  void Add(int i, double v) {
    idx[static_cast<std::size_t>(n)] = i;
    val[static_cast<std::size_t>(n)] = v;
    ++n;
  }
  void Add3(int i0, const Vec3& v) {
    Add(i0, v.x());
    Add(i0 + 1, v.y());
    Add(i0 + 2, v.z());
  }
};

// Sums weighted barrier values only (line search).
struct ValueSink {
  double weight = 1.0;
  double merit = 0.0;
  static constexpr bool kNeedsGradient = false;
  template <class Row>  // SparseRow or a dense row on a fixed pattern (payload_ocp.h)
  void Barrier(double h, const Row&, const BarrierParams& bp) {
    merit += weight * RelaxedBarrierValue(h, bp);
  }
  void BarrierCurved(double h, const SparseRow& row, const BarrierParams& bp, int, const Mat3&) { Barrier(h, row, bp); }
};

}  // namespace aclm::planning

namespace aclm::planning {
// Records the smallest barrier margin h − δ seen (tests and diagnostics).
struct MarginSink {
  static constexpr bool kNeedsGradient = false;
  double min_margin = 1e300;
  int count = 0;
  template <class Row>
  void Barrier(double h, const Row&, const BarrierParams& bp) {
    min_margin = h - bp.delta < min_margin ? h - bp.delta : min_margin;
    ++count;
  }
  void BarrierCurved(double h, const SparseRow& row, const BarrierParams& bp, int, const Mat3&) { Barrier(h, row, bp); }
};
}  // namespace aclm::planning
