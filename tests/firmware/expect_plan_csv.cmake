# Runs CMD (`aclm plan ... --log CSV`), requires exit 0, a summary line, and the CSV's header
# to hold the issue's columns for two robots, with one row per 1 ms simulation step.
execute_process(COMMAND ${CMD} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "'${CMD}' exited ${rc}\n${out}${err}")
endif()
string(FIND "${out}" "summary: goal error" pos)
if(pos EQUAL -1)
  message(FATAL_ERROR "no summary in the output:\n${out}")
endif()
file(STRINGS ${CSV} lines)
list(LENGTH lines n)
if(NOT n EQUAL 1001)
  message(FATAL_ERROR "${CSV}: ${n} lines, expected a header and 1000 rows (1 s at 1 ms)")
endif()
list(GET lines 0 header)
string(REPLACE "," ";" cols "${header}")
foreach(c t solve_index p0_x p0_roll p0_yaw v0_z l0_z r1_x r2_yaw fh1_x th2_z fbar1_z tbar2_x
          foot11_x foot24_z f13_y contact21 residual admm_iters solve_ms critical_path_ms ref_x ref_y ref_z
          residual_paper residual_rss residual_peak_node residual_peak)
  list(FIND cols ${c} idx)
  if(idx EQUAL -1)
    message(FATAL_ERROR "${CSV}: column '${c}' missing from the header:\n${header}")
  endif()
endforeach()
list(LENGTH cols ncols)
# 2 + 12 payload + 2 × (6 + 12 wrench + 4 × 7 feet) + 4 + the payload reference ref_x/y/z
# + the two residual metrics and the worst node with its norm
if(NOT ncols EQUAL 117)
  message(FATAL_ERROR "${CSV}: ${ncols} columns, expected 117")
endif()
message(STATUS "plan CSV: ${n} lines, ${ncols} columns")
