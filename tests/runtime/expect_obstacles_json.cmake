# `aclm experiment obstacles` through the binary: 6 s of the obstacle course (the team is
# still short of the first wall: exit 1, the goal is not reached), one seed, noise on. The JSON
# row has the documented obstacle fields with plausible values — three bodies (two robots, the
# payload) with a positive finite clearance and no contact, CBF shares in [0, 1] over the
# solves — and the run's outputs (log, series, clearance, plot) exist. Called with CMD (the
# aclm binary) and OUT_DIR.
file(REMOVE_RECURSE ${OUT_DIR})
set(json ${OUT_DIR}/obstacles.json)
execute_process(COMMAND ${CMD} experiment obstacles --seeds 1 --noise 1 --duration 6 --out-dir ${OUT_DIR}
                        --json ${json}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message(STATUS "${out}${err}")
if(NOT rc EQUAL 1)
  message(FATAL_ERROR "aclm experiment obstacles exited ${rc}, expected 1 (the goal is 14.5 m away)")
endif()
file(READ ${json} doc)
string(JSON experiment GET "${doc}" meta experiment)
if(NOT experiment STREQUAL "obstacles")
  message(FATAL_ERROR "meta.experiment is '${experiment}'")
endif()
string(JSON name GET "${doc}" results 0 name)
if(NOT name STREQUAL "obstacles.payload_track_pos")
  message(FATAL_ERROR "results[0].name is '${name}'")
endif()
foreach(key robot_clearance_min_m payload_clearance_min_m cbf_solves cbf_active_share cbf_robot_active_share
            cbf_payload_active_share cbf_active_argument window_track_pos_max_m window_track_ang_max_deg
            track_pos_max_m goal_err_m)
  string(JSON type ERROR_VARIABLE missing TYPE "${doc}" results 0 ${key})
  if(missing OR NOT type STREQUAL "NUMBER")
    message(FATAL_ERROR "results[0].${key}: ${missing} ${type} (expected a number)")
  endif()
  string(JSON v_${key} GET "${doc}" results 0 ${key})
endforeach()
string(JSON contact GET "${doc}" results 0 obstacle_contact)
string(JSON bodies LENGTH "${doc}" results 0 bodies)
macro(expect cond)
  if(NOT (${ARGV}))
    message(FATAL_ERROR "expected: ${ARGV}")
  endif()
endmacro()
expect(bodies EQUAL 3)
expect(contact STREQUAL "OFF" OR contact STREQUAL "false")
# Bounds written here: at 6 s the front robot is nearing the first wall (its clearance
# positive and under 1.5 m), the payload under 3 m from it; 600 solves at 100 Hz in 6 s, minus
# the start-up; shares are fractions.
expect(v_robot_clearance_min_m GREATER 0 AND v_robot_clearance_min_m LESS 1.5)
expect(v_payload_clearance_min_m GREATER 0 AND v_payload_clearance_min_m LESS 3.0)
expect(v_cbf_solves GREATER 400)
foreach(k cbf_active_share cbf_robot_active_share cbf_payload_active_share)
  expect(v_${k} GREATER_EQUAL 0 AND v_${k} LESS_EQUAL 1)
endforeach()
expect(v_cbf_active_argument EQUAL 1)
expect(NOT v_window_track_pos_max_m GREATER v_track_pos_max_m)
foreach(f two-robots-obstacle-course-box-seed1.csv two-robots-obstacle-course-box-seed1-series.csv
          two-robots-obstacle-course-box-seed1-clearance.csv two-robots-obstacle-course-box-seed1-plan-cbf.csv
          two-robots-obstacle-course-box-seed1-plot.png)
  if(NOT EXISTS ${OUT_DIR}/${f})
    message(FATAL_ERROR "missing output ${OUT_DIR}/${f}")
  endif()
endforeach()
# The plans' CBF series: a header naming both robots, and one row per solve (100 Hz: ≥ 500
# rows in 6 s), the payload's and each robot's smallest argument finite.
file(STRINGS ${OUT_DIR}/two-robots-obstacle-course-box-seed1-plan-cbf.csv cbf_lines)
list(GET cbf_lines 0 cbf_header)
expect(cbf_header STREQUAL "t,cbf_payload,cbf_robot0,cbf_robot1")
list(LENGTH cbf_lines cbf_count)
expect(cbf_count GREATER 500)
list(GET cbf_lines 300 cbf_row)
string(REPLACE "," ";" cbf_cells "${cbf_row}")
foreach(c ${cbf_cells})
  if(NOT c MATCHES "^-?[0-9]+[.][0-9]+$")
    message(FATAL_ERROR "plan-cbf row 300: '${c}' is not a finite number (${cbf_row})")
  endif()
endforeach()
message(STATUS "experiment obstacles JSON: clearance robots ${v_robot_clearance_min_m} m, payload ${v_payload_clearance_min_m} m")
