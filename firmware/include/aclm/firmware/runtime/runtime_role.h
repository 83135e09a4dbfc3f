#pragma once
// Which parts of the team a process runs (RunOptions::part; docs/runtime.md, team_bus.h).

#include <cstdint>

namespace aclm::firmware {

enum class RuntimeRole : std::uint8_t {
  kTeam = 0,     // all of them (aclm run)
  kSim,          // the simulator: world, physics, truth (aclm sim-serve)
  kCoordinator,  // the MPC loop (payload, consensus, the robots' subproblems) and the supervisor (aclm coordinate)
  kRobot,        // one robot's loop: HAL, estimator, WBC (aclm run --robot I)
};
const char* ToString(RuntimeRole r) noexcept;

}  // namespace aclm::firmware
