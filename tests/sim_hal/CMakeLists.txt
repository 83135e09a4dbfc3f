# sim_hal tests: the robot model against FACTS.md, the scene builder, the simulated HAL
# (motor law, grasp weld, lockstep determinism, faults, allocation), offscreen rendering, the
# obstacle monitor.
aclm_gtest(NAME sim_hal_model_tests
  SOURCES model_test.cc scene_builder_test.cc
  LIBS aclm_sim_hal
  LABELS unit)
aclm_gtest(NAME sim_hal_world_tests
  SOURCES sim_world_test.cc render_test.cc obstacle_monitor_test.cc
  LIBS aclm_sim_hal
  LABELS sim
  TIMEOUT 600)
