# Closed-loop runs of `aclm run-wbc --hal sim` (label sim): the test drives the real binary and
# checks its per-cycle CSV log.
aclm_gtest(NAME sim_closed_loop_tests
  SOURCES closed_loop_test.cc
  LABELS sim
  TIMEOUT 900)
add_dependencies(sim_closed_loop_tests aclm)
