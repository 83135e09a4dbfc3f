#pragma once
// The smallest valid scenario (one robot, one waypoint) that the config and tuning tests
// extend. Line 1 is empty and its keys end on line 9, so a table appended to it opens on
// line 10 and that table's first key is on line 11 (the tuning tests' file:line checks).

namespace aclm::firmware::testing {

inline constexpr const char* kMinimalScenario = R"(
name = "s"
robots = 1
duration = 5
[start]
position = [0, 0, 0.8]
formation = [[0, 0, 0, 0]]
[[waypoints]]
position = [1, 0, 0.8]
)";

}  // namespace aclm::firmware::testing
