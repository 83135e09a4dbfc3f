# The state hash of `aclm run --clock sim --hash` (docs/runtime.md "State hash"): two
# separate processes with the same scenario, seed and duration print the same hash, and a
# third with another seed prints a different one (the hash sees the run). Called with CMD
# (the aclm binary), CONFIG_DIR, SCENARIO, DURATION, SEED. The hash is printed in the test
# log so that a refactoring can be compared with the value recorded before it.
function(run_hash seed out_var)
  execute_process(COMMAND ${CMD} run --scenario ${SCENARIO} --duration ${DURATION} --clock sim --seed ${seed}
                          --noise 1 --config-dir ${CONFIG_DIR} --no-telemetry --no-outputs --quiet --hash
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "aclm run (seed ${seed}) exited ${rc}:\n${out}${err}")
  endif()
  string(REGEX MATCH "state_hash=([0-9a-f]+)" line "${out}")
  if(NOT line)
    message(FATAL_ERROR "aclm run (seed ${seed}) printed no state_hash=… line:\n${out}${err}")
  endif()
  string(LENGTH "${CMAKE_MATCH_1}" len)
  if(NOT len EQUAL 16)
    message(FATAL_ERROR "state hash '${CMAKE_MATCH_1}' is not 16 hex digits")
  endif()
  set(${out_var} ${CMAKE_MATCH_1} PARENT_SCOPE)
endfunction()

run_hash(${SEED} first)
run_hash(${SEED} second)
math(EXPR other "${SEED} + 1")
run_hash(${other} third)
message(STATUS "${SCENARIO}, ${DURATION} s, seed ${SEED}: state_hash=${first} (twice); seed ${other}: ${third}")
if(NOT first STREQUAL second)
  message(FATAL_ERROR "same scenario and seed, two hashes: ${first} vs ${second} (the lockstep run is not deterministic)")
endif()
if(first STREQUAL third)
  message(FATAL_ERROR "seeds ${SEED} and ${other} gave the same hash ${first}: the hash does not see the run")
endif()
