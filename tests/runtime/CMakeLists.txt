# The team runtime (firmware/src/app/team_runtime.cc): whole runs on the simulated HAL in
# lockstep (allocation guard on every RT thread, determinism, stale-plan hold), the CAN RT
# refusal, and SIGTERM handling of the `aclm run-team` binary.
aclm_gtest(NAME runtime_tests
  SOURCES team_runtime_test.cc latency_histogram_test.cc
  LIBS aclm_firmware
  LABELS sim
  TIMEOUT 900)
# The SIGTERM test runs the binary.
add_dependencies(runtime_tests aclm)
