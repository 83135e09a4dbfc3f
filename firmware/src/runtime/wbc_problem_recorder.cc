// aclm run --dump-wbc-problems: the HQP problems of one robot's WBC in a closed-loop run
// (wbc_problem_recorder.h).
#include "aclm/firmware/runtime/wbc_problem_recorder.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <vector>

namespace aclm::firmware {

nlohmann::ordered_json HqpProblemJson(const control::HqpProblem& pb, const control::HqpSettings* settings) {
  auto bound = [](double v) { return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(); };
  nlohmann::ordered_json j;
  j["n"] = pb.n;
  if (settings != nullptr) {
    j["settings"] = {{"max_iterations", settings->max_iterations},
                     {"regularization", settings->regularization},
                     {"refinements", settings->refinements}};
  }
  nlohmann::ordered_json levels = nlohmann::ordered_json::array();
  for (int k = 0; k < pb.levels; ++k) {
    const std::size_t ks = static_cast<std::size_t>(k);
    nlohmann::ordered_json A = nlohmann::ordered_json::array(), b = nlohmann::ordered_json::array();
    nlohmann::ordered_json C = nlohmann::ordered_json::array(), l = nlohmann::ordered_json::array(),
                           u = nlohmann::ordered_json::array();
    for (int i = pb.eq_begin[ks]; i < pb.eq_begin[ks + 1]; ++i) {
      std::vector<double> row(static_cast<std::size_t>(pb.n));
      for (int c = 0; c < pb.n; ++c) row[static_cast<std::size_t>(c)] = pb.A(i, c);
      A.push_back(row);
      b.push_back(pb.b(i));
    }
    for (int i = pb.ineq_begin[ks]; i < pb.ineq_begin[ks + 1]; ++i) {
      std::vector<double> row(static_cast<std::size_t>(pb.n));
      for (int c = 0; c < pb.n; ++c) row[static_cast<std::size_t>(c)] = pb.C(i, c);
      C.push_back(row);
      l.push_back(bound(pb.l(i)));
      u.push_back(bound(pb.u(i)));
    }
    levels.push_back({{"A", A}, {"b", b}, {"C", C}, {"l", l}, {"u", u}});
  }
  j["levels"] = std::move(levels);
  return j;
}

bool WbcProblemRecorder::Open(int robot, double t_from, double t_to, double period_s,
                              const control::HqpSettings& settings, std::string* error) {
  if (!(t_to >= t_from) || !(period_s > 0.0)) {
    *error = "--dump-from/--dump-to: need from <= to";
    return false;
  }
  const double periods = std::floor((t_to - t_from) / period_s) + 2.0;
  if (periods > static_cast<double>(kMaxProblems)) {
    *error = "--dump-from/--dump-to: " + std::to_string(static_cast<long long>(periods)) +
             " control periods, at most " + std::to_string(kMaxProblems) + " can be recorded";
    return false;
  }
  robot_ = robot;
  t_from_ = t_from;
  t_to_ = t_to;
  settings_ = settings;
  capacity_ = static_cast<std::size_t>(periods);
  entries_ = std::make_unique<Entry[]>(capacity_);
  // Not value-initialised: the pages an entry does not use are never touched.
  data_ = std::unique_ptr<double[]>(new double[capacity_ * kSlot]);
  count_ = dropped_ = 0;
  previous_mask_ = -1;
  return true;
}

void WbcProblemRecorder::Record(double t, const control::Wbc& wbc, control::WbcStatus status, bool built,
                                int stance_mask) noexcept {
  if (!built || !(t >= t_from_) || !(t <= t_to_)) return;
  if (count_ >= capacity_) {
    ++dropped_;
    return;
  }
  const control::HqpProblem& pb = wbc.problem();
  const control::HqpSolution& sol = wbc.solution();
  Entry& e = entries_[count_];
  e.t = t;
  e.n = pb.n;
  e.levels = pb.levels;
  e.eq_begin = pb.eq_begin;
  e.ineq_begin = pb.ineq_begin;
  for (int k = 0; k < control::kHqpMaxLevels; ++k) {
    e.level_iterations[static_cast<std::size_t>(k)] = sol.level[static_cast<std::size_t>(k)].iterations;
  }
  e.iterations = sol.iterations;
  e.hqp_status = sol.status;
  e.wbc_status = status;
  e.hqp_us = static_cast<double>(wbc.diagnostics().hqp_ns) * 1e-3;
  // A stance switch changes the problem's columns: the replay starts it cold (the WBC remaps
  // its warm start instead; the answer does not depend on it).
  const int mask = stance_mask;
  e.stance_mask = mask;
  e.cold = count_ == 0 || mask != previous_mask_;
  previous_mask_ = mask;
  double* d = data_.get() + count_ * kSlot;
  const int n = pb.n, me = pb.TotalEqRows(), mi = pb.TotalIneqRows();
  for (int c = 0; c < n; ++c) {
    std::memcpy(d, pb.A.col(c).data(), sizeof(double) * static_cast<std::size_t>(me));
    d += me;
    std::memcpy(d, pb.C.col(c).data(), sizeof(double) * static_cast<std::size_t>(mi));
    d += mi;
  }
  std::memcpy(d, pb.b.data(), sizeof(double) * static_cast<std::size_t>(me));
  d += me;
  std::memcpy(d, pb.l.data(), sizeof(double) * static_cast<std::size_t>(mi));
  d += mi;
  std::memcpy(d, pb.u.data(), sizeof(double) * static_cast<std::size_t>(mi));
  d += mi;
  std::memcpy(d, sol.x.data(), sizeof(double) * static_cast<std::size_t>(n));
  ++count_;
}

bool WbcProblemRecorder::Write(const std::string& path, std::string* error) const {
  // One problem at a time through a scratch HqpProblem (large: on the heap).
  auto pb = std::make_unique<control::HqpProblem>();
  std::ofstream out(path);
  if (!out) {
    *error = "cannot write --dump-wbc-problems '" + path + "'";
    return false;
  }
  out << "{\"robot\":" << robot_ << ",\"sequence\":[";
  for (std::size_t i = 0; i < count_; ++i) {
    const Entry& e = entries_[i];
    pb->n = e.n;
    pb->levels = e.levels;
    pb->eq_begin = e.eq_begin;
    pb->ineq_begin = e.ineq_begin;
    const int n = e.n, me = e.eq_begin[static_cast<std::size_t>(e.levels)],
              mi = e.ineq_begin[static_cast<std::size_t>(e.levels)];
    const double* d = data_.get() + i * kSlot;
    for (int c = 0; c < n; ++c) {
      std::memcpy(pb->A.col(c).data(), d, sizeof(double) * static_cast<std::size_t>(me));
      d += me;
      std::memcpy(pb->C.col(c).data(), d, sizeof(double) * static_cast<std::size_t>(mi));
      d += mi;
    }
    std::memcpy(pb->b.data(), d, sizeof(double) * static_cast<std::size_t>(me));
    d += me;
    std::memcpy(pb->l.data(), d, sizeof(double) * static_cast<std::size_t>(mi));
    d += mi;
    std::memcpy(pb->u.data(), d, sizeof(double) * static_cast<std::size_t>(mi));
    d += mi;
    std::vector<double> x(d, d + n);
    std::vector<int> level_iterations(e.level_iterations.begin(), e.level_iterations.begin() + e.levels);
    nlohmann::ordered_json j;
    j["t"] = e.t;
    j["cold"] = e.cold;
    j["wbc_status"] = control::ToString(e.wbc_status);
    j["status"] = control::ToString(e.hqp_status);
    j["iterations"] = e.iterations;
    j["stance_mask"] = e.stance_mask;
    j["wbc_iterations"] = level_iterations;
    j["wbc_hqp_us"] = e.hqp_us;
    j["x"] = x;
    j["problem"] = HqpProblemJson(*pb, &settings_);
    out << (i == 0 ? "" : ",") << j.dump();
  }
  out << "]}\n";
  if (!out) {
    *error = "writing --dump-wbc-problems '" + path + "' failed";
    return false;
  }
  return true;
}

}  // namespace aclm::firmware
