# control/: HQP solver, robot model, WBC. The HQP reference test runs python3 + cvxopt
# (tests/control/hqp_reference.py); the interpreter that imports cvxopt is found here.
set(aclm_cvxopt_python "")
foreach(py IN ITEMS /usr/bin/python3 python3)
  execute_process(COMMAND ${py} -c "import cvxopt, numpy" RESULT_VARIABLE rc OUTPUT_QUIET ERROR_QUIET)
  if(rc EQUAL 0)
    set(aclm_cvxopt_python ${py})
    break()
  endif()
endforeach()

aclm_gtest(NAME control_hqp_tests
  SOURCES hqp_test.cc hqp_json.cc
  LIBS aclm_control nlohmann_json::nlohmann_json)
target_compile_definitions(control_hqp_tests PRIVATE
  ACLM_CVXOPT_PYTHON="${aclm_cvxopt_python}"
  ACLM_HQP_REFERENCE_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/hqp_reference.py"
  ACLM_HQP_WBC_SEQUENCE="${CMAKE_CURRENT_SOURCE_DIR}/hqp_wbc_sequence.json"
  ACLM_HQP_NARROW_TURN_PAIR="${CMAKE_CURRENT_SOURCE_DIR}/hqp_narrow_turn_pair.json")

aclm_gtest(NAME control_model_tests
  SOURCES robot_model_test.cc
  LIBS aclm_control mujoco::mujoco)

aclm_gtest(NAME control_wbc_tests
  SOURCES wbc_test.cc
  LIBS aclm_control)

# `aclm bench hqp` is a replay tool (any build): replay the documented example.
add_test(NAME control_bench_hqp_replay
  COMMAND $<TARGET_FILE:aclm> bench hqp --problem ${CMAKE_CURRENT_SOURCE_DIR}/hqp_example.json
          --json ${CMAKE_CURRENT_BINARY_DIR}/hqp_example_out.json)
set_tests_properties(control_bench_hqp_replay PROPERTIES LABELS unit TIMEOUT 60)
# ... and the recorded WBC sequence through `--sequence` (the tolerance check on x is
# Hqp.ReplayedWbcProblemsGiveTheRecordedSolutions; this covers the CLI path).
add_test(NAME control_bench_hqp_sequence_replay
  COMMAND $<TARGET_FILE:aclm> bench hqp --sequence ${CMAKE_CURRENT_SOURCE_DIR}/hqp_wbc_sequence.json
          --json ${CMAKE_CURRENT_BINARY_DIR}/hqp_wbc_sequence_out.json)
set_tests_properties(control_bench_hqp_sequence_replay PROPERTIES LABELS unit TIMEOUT 60)

if(ACLM_RELEASE_BUILD AND NOT ACLM_CROSS_SUBSET)
  add_test(NAME control_bench_wbc_smoke
    COMMAND $<TARGET_FILE:aclm> bench wbc --warmup 400 --cycles 300
            --json ${CMAKE_CURRENT_BINARY_DIR}/wbc_bench.json)
  set_tests_properties(control_bench_wbc_smoke PROPERTIES LABELS bench TIMEOUT 300)
endif()
