# Tuning reaches the run (docs/configuration.md "Tuning"): `aclm run --clock sim --hash` of
# the scenario and of its `--print-config` file give the same state hash (the printed file is
# the same configuration), and a planner weight or a WBC gain changed in that file changes
# the hash. Called with CMD, CONFIG_DIR, SCENARIO, DURATION, SEED, OUT_DIR.
file(MAKE_DIRECTORY ${OUT_DIR})
function(run_hash out_var)
  execute_process(COMMAND ${CMD} run ${ARGN} --duration ${DURATION} --clock sim --seed ${SEED} --noise 1
                          --config-dir ${CONFIG_DIR} --no-telemetry --no-outputs --quiet --hash
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "aclm run ${ARGN} exited ${rc}:\n${out}${err}")
  endif()
  string(REGEX MATCH "state_hash=([0-9a-f]+)" line "${out}")
  if(NOT line)
    message(FATAL_ERROR "aclm run ${ARGN} printed no state_hash=… line:\n${out}${err}")
  endif()
  set(${out_var} ${CMAKE_MATCH_1} PARENT_SCOPE)
endfunction()

execute_process(COMMAND ${CMD} run --config-dir ${CONFIG_DIR} --scenario ${SCENARIO} --print-config
                RESULT_VARIABLE rc OUTPUT_VARIABLE printed ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "--print-config exited ${rc}: ${err}")
endif()
file(WRITE ${OUT_DIR}/printed.toml "${printed}")
# One key changed at a time; each key name occurs once in the printed file.
string(REGEX REPLACE "\nr_foot_velocity = [^\n]*" "\nr_foot_velocity = 7.5" weight "${printed}")
string(REGEX REPLACE "\nkp_base_pos = [^\n]*" "\nkp_base_pos = 120.0" gain "${printed}")
if(weight STREQUAL printed OR gain STREQUAL printed)
  message(FATAL_ERROR "test bug: the key to change is not in the printed file:\n${printed}")
endif()
file(WRITE ${OUT_DIR}/weight.toml "${weight}")
file(WRITE ${OUT_DIR}/gain.toml "${gain}")

run_hash(h_scenario --scenario ${SCENARIO})
run_hash(h_printed --config ${OUT_DIR}/printed.toml)
run_hash(h_weight --config ${OUT_DIR}/weight.toml)
run_hash(h_gain --config ${OUT_DIR}/gain.toml)
message(STATUS "${SCENARIO}, ${DURATION} s, seed ${SEED}: scenario ${h_scenario}, printed ${h_printed}, "
               "weights.robot.r_foot_velocity = 7.5: ${h_weight}, wbc.kp_base_pos = 120: ${h_gain}")
if(NOT h_scenario STREQUAL h_printed)
  message(FATAL_ERROR "the printed configuration runs differently: ${h_scenario} vs ${h_printed}")
endif()
if(h_weight STREQUAL h_scenario)
  message(FATAL_ERROR "weights.robot.r_foot_velocity changed, the hash did not (${h_weight}): the weight is not wired")
endif()
if(h_gain STREQUAL h_scenario)
  message(FATAL_ERROR "wbc.kp_base_pos changed, the hash did not (${h_gain}): the gain is not wired")
endif()
