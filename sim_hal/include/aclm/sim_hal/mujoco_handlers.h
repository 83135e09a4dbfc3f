#pragma once
// MuJoCo's global error and warning handlers. MuJoCo 2.2.2's defaults print and, for errors,
// wait on getchar() and exit(1); ours never block:
//  - a warning is counted and its text kept in a fixed buffer (no allocation, no printing);
//    SimWorld also reads the per-data warning counters and turns CONTACTFULL / CNSTRFULL /
//    BADQACC into faults;
//  - an error (MuJoCo cannot continue: e.g. its stack overflowed) goes to the project's
//    safe-stop handler (ACLM_DEMAND), which damps the motors and ends the process.
// Install once at start-up, before any model is loaded (SimWorld::Create does).

#include <cstdint>

namespace aclm::sim_hal {

void InstallMujocoHandlers() noexcept;

// Warnings seen by the handler since start-up, and the text of the last one.
std::int64_t MujocoWarningCount() noexcept;
const char* LastMujocoWarning() noexcept;

}  // namespace aclm::sim_hal
