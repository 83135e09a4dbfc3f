// libFuzzer harness: the CAN configuration loader (firmware/src/config/can_config.cc) on
// arbitrary text. Properties: only ConfigError escapes (anything else is a crash: libFuzzer
// reports the uncaught exception); an accepted config passes the checks the backend's
// constructor demands (ValidateBusMap, ValidateBackendConfig), so it constructs a backend.
#include <cstdint>
#include <string>
#include <string_view>

#include "aclm/firmware/config/can_config.h"
#include "aclm/firmware/config/toml_reader.h"
#include "fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  aclm::hal::can::CanBackendConfig c;
  try {
    c = aclm::firmware::ParseCanConfig(text, "fuzz.toml");
  } catch (const aclm::firmware::ConfigError&) {
    return 0;  // refused with a located message: the expected outcome for most inputs
  }
  std::string error;
  FUZZ_CHECK(aclm::hal::can::ValidateBusMap(c.map, &error), "accepted map fails ValidateBusMap: %s", error.c_str());
  FUZZ_CHECK(aclm::hal::can::ValidateBackendConfig(c, &error), "accepted config fails ValidateBackendConfig: %s",
             error.c_str());
  FUZZ_CHECK(c.map.control_rate_hz > 0.0, "control_rate_hz %g", c.map.control_rate_hz);
  return 0;
}
