#pragma once
// Test helper: the `aclm bench hqp` JSON problem format (docs/wbc.md) into an HqpProblem.
#include <nlohmann/json.hpp>

#include "aclm/control/hqp.h"

namespace aclm::control::testing {

// Throws std::runtime_error on malformed input.
void ProblemFromJson(const nlohmann::json& j, HqpProblem* problem);

}  // namespace aclm::control::testing
