#pragma once
// The program the simple reference source runs (`aclm run --motion`, docs/wbc.md "Simple
// reference source"). The runtime builds the source's settings from the scenario (its gait,
// speed and goal: kAuto); another motion changes that program before the source is made.
// Set-up code, not RT.

#include <cstdint>
#include <string>

#include "aclm/control/reference.h"

namespace aclm::firmware {

enum class ReferenceMotion : std::int32_t {
  kAuto = 0,   // the scenario's: trot in place 1 s if its [gait] is a trot, then walk to the goal
  kStand = 1,  // stand-up, then stand until the run ends
  kTrot = 2,   // trot in place until the run ends (no walk)
  kWalk = 3,   // trot in place 2 s whatever the [gait] type, then walk to the goal (WBC bring-up)
};

// "auto" | "stand" | "trot" | "walk"; false (and `out` untouched) for any other name.
bool ParseReferenceMotion(const std::string& name, ReferenceMotion* out);
const char* ToString(ReferenceMotion motion) noexcept;

// Changes the scenario's program `s` (as the runtime builds it for kAuto) into `motion`'s;
// `run_s` is the run's length (kTrot trots past it). kAuto leaves `s` as it is.
void ApplyReferenceMotion(ReferenceMotion motion, double run_s, control::SimpleReferenceSettings* s) noexcept;

}  // namespace aclm::firmware
