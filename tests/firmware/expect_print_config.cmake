# `aclm run --print-config` (docs/configuration.md "Tuning"): the printed scenario is fed back
# with --config and printed again: the two texts are identical. A weight out of range in such
# a file is refused before any thread starts, naming the file, line, key and range. Called
# with CMD (the aclm binary), CONFIG_DIR, SCENARIO, OUT_DIR.
file(MAKE_DIRECTORY ${OUT_DIR})
function(print_config out_var)
  execute_process(COMMAND ${CMD} run --config-dir ${CONFIG_DIR} ${ARGN} --print-config
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "aclm run ${ARGN} --print-config exited ${rc}:\n${out}${err}")
  endif()
  set(${out_var} "${out}" PARENT_SCOPE)
endfunction()

print_config(first --scenario ${SCENARIO})
file(WRITE ${OUT_DIR}/printed.toml "${first}")
print_config(second --config ${OUT_DIR}/printed.toml)
if(NOT first STREQUAL second)
  file(WRITE ${OUT_DIR}/printed-again.toml "${second}")
  message(FATAL_ERROR "print → load → print differs: ${OUT_DIR}/printed.toml vs ${OUT_DIR}/printed-again.toml")
endif()
foreach(table IN ITEMS "[weights.robot]" "[weights.payload]" "[barrier.friction]" "[wbc]" "[wbc.hqp]" "[gait]")
  string(FIND "${first}" "\n${table}\n" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "--print-config lacks the table ${table}:\n${first}")
  endif()
endforeach()
# The payload tilt weight (docs/planning.md: pitch and roll 10x the authors') is shown.
string(FIND "${first}" "\n[weights.payload]\n" payload_at)
string(SUBSTRING "${first}" ${payload_at} -1 payload_on)
string(FIND "${payload_on}" "\nq_theta = [300.0, 3000.0, 3000.0]\n" q_at)
if(q_at EQUAL -1)
  message(FATAL_ERROR "--print-config does not show weights.payload.q_theta = [300.0, 3000.0, 3000.0]:\n${first}")
endif()

string(REGEX REPLACE "\nkp_leg = [^\n]*" "\nkp_leg = 900.0" bad "${first}")
file(WRITE ${OUT_DIR}/bad-gain.toml "${bad}")
execute_process(COMMAND ${CMD} run --config-dir ${CONFIG_DIR} --config ${OUT_DIR}/bad-gain.toml --duration 0.1
                        --no-telemetry --no-outputs --quiet
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc EQUAL 0)
  message(FATAL_ERROR "kp_leg = 900 was accepted:\n${out}${err}")
endif()
if(NOT "${out}${err}" MATCHES "bad-gain.toml:[0-9]+:[0-9]+: wbc.kp_leg: 900 is out of range \\[0, 500\\]")
  message(FATAL_ERROR "the refusal does not name file:line, wbc.kp_leg and its range:\n${out}${err}")
endif()
if("${out}${err}" MATCHES "aclm: threads")
  message(FATAL_ERROR "threads were started before the refusal:\n${out}${err}")
endif()
message(STATUS "print-config round trip identical; kp_leg = 900 refused")
