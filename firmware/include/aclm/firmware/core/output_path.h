#pragma once
// Outputs of a run (--log, --render, --plot, --json) are checked before the motors are
// activated: a file that cannot be written is refused up front (docs/reliability.md), not
// discovered after the run. Set-up code: allocates, never on an RT thread.

#include <string>

namespace aclm::firmware {

// True when `path` can be opened for writing (created if absent; an existing file keeps its
// contents, a file this call created is removed again). "" is no output: true. Otherwise
// false with *error naming the flag, the path and the system's reason, e.g.
// "--log '/nonexistent/x.csv' cannot be written: No such file or directory".
bool CheckOutputWritable(const char* flag, const std::string& path, std::string* error);

// The file a part of a team in several processes writes for an output every part records
// for itself (--blackbox): the part's name before the extension of the last path component,
// e.g. "out/box.bin" → "out/box.robot-1.bin" (part "robot-1"), "box" → "box.coordinator".
std::string PartOutputPath(const std::string& path, const std::string& part);

}  // namespace aclm::firmware
