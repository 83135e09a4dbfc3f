#pragma once
// A recorder for a failed ACLM_DEMAND (check.h): called by the default safe-stop handler after
// its report line, before abort() — the runtime's black-box recorder (firmware
// runtime/black_box.h). A safe-stop handler that damps the motors ends in the default handler
// (it restores it and calls DemandFailed again), so the recorder runs after the damping.
// Called at most once per process. Same rules as a handler: no allocation, only write(2)-class
// calls. Kept apart from check.h so that the many files that include it do not depend on it.

namespace aclm::base {

using DemandRecorder = void (*)(const char* expr, const char* what) noexcept;

// Installs `recorder` (nullptr: none) and returns the previous one.
DemandRecorder SetDemandRecorder(DemandRecorder recorder) noexcept;

}  // namespace aclm::base
