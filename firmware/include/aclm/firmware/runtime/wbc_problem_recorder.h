#pragma once
// Records the HQP problems one robot's WBC solves in a closed-loop run (aclm run
// --dump-wbc-problems FILE --dump-robot I --dump-from T0 --dump-to T1), in the sequence format
// of `aclm bench wbc --dump-problems` (docs/wbc.md "Replay format"), for `aclm bench hqp
// --sequence`. The storage for every control period of [T0, T1] is reserved at set-up; the
// robot's wbc thread copies each problem and its solution into it (Record: no allocation, no
// lock); the file is written after the loops have ended (Write).

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "aclm/control/hqp.h"
#include "aclm/control/wbc.h"

namespace aclm::firmware {

// One HQP problem in the replay format: infinite bounds as null. With `settings`, a
// "settings" object (max_iterations, regularization, refinements) that the replay reads.
nlohmann::ordered_json HqpProblemJson(const control::HqpProblem& pb,
                                      const control::HqpSettings* settings = nullptr);

class WbcProblemRecorder {
 public:
  // Set-up: room for every control period of [t_from, t_to] (s of run time) of robot `robot`.
  // Refuses (false, `error`) a window of more than max_problems periods.
  bool Open(int robot, double t_from, double t_to, double period_s, const control::HqpSettings& settings,
            std::string* error);
  int robot() const noexcept { return robot_; }
  // RT, the robot's wbc thread, after Wbc::Step: copies the problem just built, its solution
  // and the WBC's status if t is in the window and there is room; `built` false (the model
  // failed, no problem) records nothing. stance_mask: bit f for stance foot f (a change marks
  // the entry "cold"). No allocation.
  void Record(double t, const control::Wbc& wbc, control::WbcStatus status, bool built, int stance_mask) noexcept;
  // After the loops have ended: the sequence as JSON to `path`.
  bool Write(const std::string& path, std::string* error) const;
  std::size_t recorded() const noexcept { return count_; }
  std::size_t dropped() const noexcept { return dropped_; }

  static constexpr std::size_t kMaxProblems = 20000;

 private:
  struct Entry {
    double t = 0.0;
    int n = 0, levels = 0;
    std::array<int, control::kHqpMaxLevels + 1> eq_begin{}, ineq_begin{};
    std::array<int, control::kHqpMaxLevels> level_iterations{};
    int iterations = 0;
    control::HqpStatus hqp_status = control::HqpStatus::kOk;
    control::WbcStatus wbc_status = control::WbcStatus::kOk;
    double hqp_us = 0.0;
    bool cold = false;
    int stance_mask = 0;
  };
  // Doubles per entry: A, b, C, l, u at capacity and x.
  static constexpr std::size_t kSlot =
      static_cast<std::size_t>(control::kHqpMaxEqRows + control::kHqpMaxIneqRows) * control::kHqpMaxVars +
      control::kHqpMaxEqRows + 2 * control::kHqpMaxIneqRows + control::kHqpMaxVars;

  int robot_ = -1;
  double t_from_ = 0.0, t_to_ = 0.0;
  control::HqpSettings settings_{};
  std::unique_ptr<Entry[]> entries_;
  std::unique_ptr<double[]> data_;  // capacity_ × kSlot, packed per entry at its offset
  std::size_t capacity_ = 0, count_ = 0, dropped_ = 0;
  int previous_mask_ = -1;
};

}  // namespace aclm::firmware
