# State estimation (control/estimation): the base Kalman filter, contact detection, the payload
# from the grasp (unit, synthetic data and the robot MJCF), and closed-loop checks on the MuJoCo
# sim HAL against ground truth (sim).
aclm_gtest(NAME estimation_tests
  SOURCES base_kf_test.cc contact_detector_test.cc payload_estimator_test.cc payload_identifier_test.cc
          state_estimator_test.cc
  LIBS aclm_control
  LABELS unit)

if(TARGET aclm_sim_hal)
  aclm_gtest(NAME estimation_sim_tests
    SOURCES estimation_sim_test.cc
    LIBS aclm_control aclm_sim_hal
    LABELS sim
    TIMEOUT 900)
endif()
