# Closed-loop WBC runs of `aclm run --planner reference --ground-truth` on the simulated HAL
# (label sim): the test drives the real binary and checks its per-cycle CSV log.
aclm_gtest(NAME sim_closed_loop_tests
  SOURCES closed_loop_test.cc
  LABELS sim
  TIMEOUT 900)
add_dependencies(sim_closed_loop_tests aclm)

# The team on the paper's terrains in physics (team runtime in-process: MPC + WBC + estimator,
# sensor noise on). Label physics (one label: gtest_discover_tests splits a list): `ctest -L physics`; each case ≤ 2 min on the CI machine.
aclm_gtest(NAME terrain_physics_tests
  SOURCES terrain_physics_test.cc
  LIBS aclm_firmware
  LABELS physics
  TIMEOUT 900)

# The obstacle course in physics (issue 12 part 1): the passage between the walls without
# contact, the whole course to the goal without contact, and the negative control without
# CBFs. Label physics; each case ≤ 2 min on the CI machine. All seeds: `aclm experiment
# obstacles` (docs/results/obstacles.md).
aclm_gtest(NAME obstacle_course_physics_tests
  SOURCES obstacle_course_test.cc
  LIBS aclm_firmware
  LABELS physics
  TIMEOUT 900)

# The robustness and wrench ablation study in physics (issue 12 parts 2 and 3): a 30 % payload
# mass error survived, 100 % faults (negative control), force-only tilts the payload far more
# than the full wrench. Label physics; each case ≤ 2 min on the CI machine. The whole studies:
# `aclm experiment robustness` / `ablation` (docs/results/robustness.md, ablation.md).
aclm_gtest(NAME payload_model_physics_tests
  SOURCES payload_model_physics_test.cc
  LIBS aclm_firmware
  LABELS physics
  TIMEOUT 900)
