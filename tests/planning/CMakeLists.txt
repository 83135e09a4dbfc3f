# planning_tests: Eigen + aclm_planning only (also cross-built for aarch64 and run under
# qemu-aarch64-static, so the whole binary stays well under a minute natively).
aclm_gtest(NAME planning_tests
  SOURCES math_test.cc gait_test.cc terrain_test.cc robot_model_test.cc payload_model_test.cc
          constraints_test.cc sqp_test.cc
  LIBS aclm_planning Eigen3::Eigen
  TIMEOUT 120)
