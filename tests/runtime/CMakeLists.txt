# The team runtime (firmware/src/app/team_runtime.cc): whole runs on the simulated HAL in
# lockstep (allocation guard on every RT thread, determinism, stale-plan hold), the CAN RT
# refusal, and SIGTERM handling of the `aclm run` binary.
aclm_gtest(NAME runtime_tests
  SOURCES team_runtime_test.cc latency_histogram_test.cc mpc_plan_source_test.cc
  LIBS aclm_firmware
  LABELS sim
  TIMEOUT 900)
# The SIGTERM test runs the binary.
add_dependencies(runtime_tests aclm)

# Smoke run of the latency profiler (Release only: timing commands refuse other builds).
# Reports numbers; passes on a clean exit and a written JSON, never on timing.
if(ACLM_RELEASE_BUILD AND NOT ACLM_CROSS_SUBSET)
  add_test(NAME bench.profile_smoke
           COMMAND $<TARGET_FILE:aclm> profile --hal sim --duration 1 --quiet
                   --json ${CMAKE_CURRENT_BINARY_DIR}/profile_smoke.json)
  set_tests_properties(bench.profile_smoke PROPERTIES LABELS bench TIMEOUT 300
                       PASS_REGULAR_EXPRESSION "wrote .*profile_smoke.json")
endif()
# Where the SIGTERM test finds the binary (the build tree's aclm).
target_compile_definitions(runtime_tests PRIVATE ACLM_EXE_PATH="$<TARGET_FILE:aclm>")
