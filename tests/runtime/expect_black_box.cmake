# The black box in a physics run (docs/reliability.md "Black-box recorder"): `aclm run` on the
# simulated HAL in lockstep with the NaN drill (robot 0's WBC output carries a NaN from 2 s on:
# a fault) writes the black box, and `aclm blackbox` reads it back with the fault visible and
# plots it. Called with CMD (the aclm binary), CONFIG_DIR, OUT_DIR.
file(REMOVE_RECURSE ${OUT_DIR})
file(MAKE_DIRECTORY ${OUT_DIR})
set(box ${OUT_DIR}/fault.bin)
execute_process(COMMAND ${CMD} run --scenario two-robots-flat-box --duration 3 --clock sim --seed 3 --noise 1
                        --nan-drill-at 2 --config-dir ${CONFIG_DIR} --no-telemetry --quiet
                        --blackbox ${box} --log ${OUT_DIR}/run.csv
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 4)
  message(FATAL_ERROR "aclm run with the NaN drill exited ${rc}, expected 4 (a robot in fault):\n${out}${err}")
endif()
if(NOT out MATCHES "black box written: [^\n]*fault.bin")
  message(FATAL_ERROR "aclm run did not say that it wrote the black box:\n${out}${err}")
endif()
if(EXISTS ${box}.2)
  message(FATAL_ERROR "one fault, but a second dump ${box}.2 was written (the exit dump is only for a run without one)")
endif()
execute_process(COMMAND ${CMD} blackbox ${box} --plot ${OUT_DIR}/fault.png
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message(STATUS "aclm blackbox:\n${out}")
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "aclm blackbox exited ${rc}:\n${out}${err}")
endif()
foreach(want
    "reason fault, robot 0 at 2.000 s"
    "cause: NaN: robot 0 non-finite command"
    "robot 0: [0-9]+ cycles, t 0.000 .. 2.[5-9]"   # the dump waits 0.5 s past the fault
    "; 2.00[0-9] s: fault"                       # robot 0's mode change to fault
    "fault command_nonfinite: [0-9]+ cycle\\(s\\), first 2.000 s"
    "robot 1: [0-9]+ cycles"
    "mpc: [0-9]+ solves")
  if(NOT out MATCHES "${want}")
    message(FATAL_ERROR "aclm blackbox output lacks '${want}':\n${out}")
  endif()
endforeach()
foreach(f fault.png fault.png.wbc.csv fault.png.mpc.csv)
  if(NOT EXISTS ${OUT_DIR}/${f})
    message(FATAL_ERROR "aclm blackbox --plot did not write ${OUT_DIR}/${f}")
  endif()
endforeach()
