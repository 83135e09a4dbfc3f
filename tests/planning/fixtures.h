#pragma once
// Test fixtures: the library's standard problems under the tests' names.
#include "aclm/planning/standard_problems.h"

namespace aclm::planning::testing {
template <int N>
using RobotSetup = StandardRobotProblem<N>;
template <int R, int N>
using PayloadSetup = StandardPayloadProblem<R, N>;
}  // namespace aclm::planning::testing
