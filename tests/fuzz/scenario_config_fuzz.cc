// libFuzzer harness: the scenario loader (firmware/src/config/config.cc, ParseScenario) on
// arbitrary text. Properties: only ConfigError escapes; an accepted scenario has a plain
// identifier as its name (it goes into the generated MJCF), a positive speed, a duration the
// run clock can represent, and finite start and waypoint coordinates; and what
// `aclm run --print-config` writes for it (WriteScenario) reads back to the same text.
#include <cmath>
#include <cstdint>
#include <string>

#include "aclm/firmware/config/config.h"
#include "fuzz_check.h"

namespace {
bool PlainIdentifier(const std::string& s) {
  if (s.empty() || s.size() > 64 || s[0] == '.') return false;
  for (const char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' ||
                    c == '_' || c == '.';
    if (!ok) return false;
  }
  return true;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  aclm::firmware::ScenarioConfig s;
  try {
    aclm::firmware::TomlDocument doc = aclm::firmware::TomlDocument::Parse(text, "fuzz.toml");
    s = aclm::firmware::ParseScenario(doc.Root());
  } catch (const aclm::firmware::ConfigError&) {
    return 0;
  }
  FUZZ_CHECK(PlainIdentifier(s.name), "accepted name '%s'", s.name.c_str());
  FUZZ_CHECK(s.speed > 0.0 && s.speed <= 2.0, "speed %g", s.speed);
  FUZZ_CHECK(s.duration > 0.0 && s.duration <= 3600.0, "duration %g", s.duration);
  for (const double v : s.start_position) FUZZ_CHECK(std::isfinite(v), "start position %g", v);
  for (const auto& w : s.waypoints) {
    for (const double v : w.position) FUZZ_CHECK(std::isfinite(v), "waypoint %g", v);
  }
  const std::string written = aclm::firmware::WriteScenario(s);
  std::string again;
  try {
    aclm::firmware::TomlDocument doc = aclm::firmware::TomlDocument::Parse(written, "written.toml");
    again = aclm::firmware::WriteScenario(aclm::firmware::ParseScenario(doc.Root()));
  } catch (const aclm::firmware::ConfigError& e) {
    FUZZ_CHECK(false, "the written scenario is refused: %s", e.what());
  }
  FUZZ_CHECK(again == written, "written scenario reads back differently:\n%s\n---\n%s", written.c_str(), again.c_str());
  return 0;
}
