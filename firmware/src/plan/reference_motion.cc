// The reference source's programs (plan/reference_motion.h).
#include "aclm/firmware/plan/reference_motion.h"

namespace aclm::firmware {

bool ParseReferenceMotion(const std::string& name, ReferenceMotion* out) {
  for (const ReferenceMotion m :
       {ReferenceMotion::kAuto, ReferenceMotion::kStand, ReferenceMotion::kTrot, ReferenceMotion::kWalk}) {
    if (name == ToString(m)) {
      *out = m;
      return true;
    }
  }
  return false;
}

const char* ToString(ReferenceMotion motion) noexcept {
  switch (motion) {
    case ReferenceMotion::kAuto: return "auto";
    case ReferenceMotion::kStand: return "stand";
    case ReferenceMotion::kTrot: return "trot";
    case ReferenceMotion::kWalk: return "walk";
  }
  return "?";
}

void ApplyReferenceMotion(ReferenceMotion motion, double run_s, control::SimpleReferenceSettings* s) noexcept {
  switch (motion) {
    case ReferenceMotion::kAuto:
      break;
    case ReferenceMotion::kStand:
      s->enable_trot = false;
      break;
    case ReferenceMotion::kTrot:
      s->enable_trot = true;
      s->enable_walk = false;
      s->trot_in_place_s = run_s > 0.0 ? run_s : 0.0;
      break;
    case ReferenceMotion::kWalk:
      // The reference's own program (its default 2 s in place): long enough that one robot's
      // 2 m walk trots for more than 10 s, as the WBC's closed-loop test asks.
      s->enable_trot = true;
      s->trot_in_place_s = control::SimpleReferenceSettings{}.trot_in_place_s;
      break;
  }
}

}  // namespace aclm::firmware
