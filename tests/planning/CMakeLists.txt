# planning_tests: Eigen + aclm_planning only (also cross-built for aarch64 and run under
# qemu-aarch64-static, so the whole binary stays well under a minute natively).
aclm_gtest(NAME planning_tests
  SOURCES math_test.cc gait_test.cc terrain_test.cc robot_model_test.cc payload_model_test.cc
          constraints_test.cc sqp_test.cc small_blas_test.cc admm_test.cc admm_link_test.cc centralized_test.cc
          reference_test.cc
  LIBS aclm_planning Eigen3::Eigen
  TIMEOUT 120)

# The Ipopt oracle (test-only dependency, not in the cross subset).
if(NOT ACLM_CROSS_SUBSET AND IPOPT_FOUND)
  aclm_gtest(NAME planning_ipopt_tests
    SOURCES ipopt_oracle_test.cc
    LIBS aclm_planning Eigen3::Eigen PkgConfig::IPOPT
    TIMEOUT 300)  # finite-difference Hessians: about 1 s of CPU since the tolerances match them
endif()

# Bench smoke test: `aclm bench sqp` runs and writes its JSON (never gates on time).
if(ACLM_RELEASE_BUILD AND NOT ACLM_CROSS_SUBSET AND TARGET aclm)
  add_test(NAME planning_bench_sqp_smoke
           COMMAND aclm bench sqp --repeats 20 --json ${CMAKE_CURRENT_BINARY_DIR}/bench_sqp_smoke.json)
  set_tests_properties(planning_bench_sqp_smoke PROPERTIES LABELS bench TIMEOUT 120)
endif()

# The MPC loop in closed loop with the kinematic simulator (native only: seconds of solves).
if(NOT ACLM_CROSS_SUBSET)
  aclm_gtest(NAME mpc_tests
    SOURCES team_planner_test.cc
    LIBS aclm_planning Eigen3::Eigen
    LABELS unit
    TIMEOUT 600)
endif()
