# The arm64 aclm under the emulator (tests/arm64/CMakeLists.txt). Called with EMULATOR, EXE and
#   MODE=doctor   `aclm doctor --lcm-url memq://`: exit 0, every check PASS
#   MODE=run      `aclm run --hal sim --clock sim --duration DURATION` of the default scenario:
#                 exit 0, the summary after DURATION s, both robots without WBC fallback,
#                 estimator fault or NaN command; its state hash is printed in the test log
#                 (an arm64 hash differs from the amd64 one: floating-point contraction and
#                 libm differ, so it is not compared).
if(MODE STREQUAL "doctor")
  set(args doctor --lcm-url memq://)
elseif(MODE STREQUAL "run")
  set(args run --hal sim --clock sim --duration ${DURATION} --no-outputs --no-telemetry --hash)
else()
  message(FATAL_ERROR "MODE '${MODE}': doctor or run")
endif()
string(TIMESTAMP t0 "%s")
execute_process(COMMAND ${EMULATOR} ${EXE} ${args} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
string(TIMESTAMP t1 "%s")
math(EXPR wall "${t1} - ${t0}")
set(all "${out}${err}")
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "'${EMULATOR} ${EXE} ${args}' exited ${rc}:\n${all}")
endif()

function(require text)
  string(FIND "${all}" "${text}" pos)
  if(pos EQUAL -1)
    message(FATAL_ERROR "output of aclm ${MODE} lacks '${text}':\n${all}")
  endif()
endfunction()
function(require_count regex count)
  string(REGEX MATCHALL "${regex}" hits "${all}")
  list(LENGTH hits n)
  if(NOT n EQUAL count)
    message(FATAL_ERROR "output of aclm ${MODE}: ${n} lines match '${regex}', expected ${count}:\n${all}")
  endif()
endfunction()

if(MODE STREQUAL "doctor")
  require("PASS config: scenario 'two-robots-flat-box'")
  require("PASS lcm route")
  require(" checks, 0 failed")
  message(STATUS "aclm doctor under ${EMULATOR}: every check passed (${wall} s)")
else()
  require("summary after ${DURATION}.00 s")
  require_count("robot [01]: final mode carry;[^\n]*WBC fallbacks 0, estimator faults 0, NaN commands 0" 2)
  string(REGEX MATCH "state_hash=([0-9a-f]+)" line "${all}")
  if(NOT line)
    message(FATAL_ERROR "aclm run printed no state_hash=… line:\n${all}")
  endif()
  string(REGEX MATCH "goal error [0-9.]+ m" goal "${all}")
  message(STATUS "aclm run under ${EMULATOR}: ${DURATION} s simulated in ${wall} s wall, "
                 "state_hash=${CMAKE_MATCH_1}, ${goal}")
endif()
