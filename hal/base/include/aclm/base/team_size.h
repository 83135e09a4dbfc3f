#pragma once
// The compiled team limits, one definition for the whole project: the HAL, the planner, the
// estimator and the runtime size their fixed arrays with these (docs/conventions.md).
// `hal::kFeet` and `planning::kFeet` are using-declarations of the same constants.

namespace aclm {

inline constexpr int kFeet = 4;       // LF, RF, LH, RH
inline constexpr int kMaxRobots = 8;  // the largest team the binary is compiled for

}  // namespace aclm
