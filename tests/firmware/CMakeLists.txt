aclm_gtest(NAME firmware_tests
  SOURCES config_test.cc bench_report_test.cc lcm_roundtrip_test.cc safety_test.cc command_validation_test.cc doctor_test.cc rt_limits_test.cc telemetry_test.cc
          operator_requests_test.cc command_auth_test.cc fault_counters_test.cc tuning_test.cc
  LIBS aclm_firmware_core)

# The CLI: --help for every command exits 0; unknown flags and bad values fail naming them.
set(aclm_bin $<TARGET_FILE:aclm>)
add_test(NAME cli.help COMMAND ${aclm_bin} --help)
set_tests_properties(cli.help PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION "Subcommands:")
foreach(sub IN ITEMS run plan bench profile doctor blackbox launch sim-serve coordinate)
  add_test(NAME cli.help_${sub} COMMAND ${aclm_bin} ${sub} --help)
  set_tests_properties(cli.help_${sub} PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION "Usage: aclm ${sub}")
endforeach()
add_test(NAME cli.unknown_flag COMMAND ${CMAKE_COMMAND} -DCMD=${aclm_bin}$<SEMICOLON>--no-such-flag
         -DEXPECT_RC_NONZERO=1 -DEXPECT_OUTPUT=--no-such-flag -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
add_test(NAME cli.no_command COMMAND ${CMAKE_COMMAND} -DCMD=${aclm_bin}
         -DEXPECT_RC_NONZERO=1 "-DEXPECT_OUTPUT=a command is required" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
add_test(NAME cli.unknown_command COMMAND ${CMAKE_COMMAND} -DCMD=${aclm_bin}$<SEMICOLON>fly
         -DEXPECT_RC_NONZERO=1 -DEXPECT_OUTPUT=fly -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
set_tests_properties(cli.unknown_flag cli.no_command cli.unknown_command PROPERTIES LABELS unit)
# --version names the git revision the binary was built from (and its build type, ISA).
add_test(NAME cli.version_names_the_built_revision COMMAND ${CMAKE_COMMAND} -DCMD=${aclm_bin}
         -DSRC=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_version_revision.cmake)
set_tests_properties(cli.version_names_the_built_revision PROPERTIES LABELS unit)

# The team in several processes: a part without a team bus, a robot the scenario lacks, and
# a launcher told which robot to be fail naming what is wrong.
add_test(NAME cli.coordinate_missing_bus COMMAND ${CMAKE_COMMAND}
         -DCMD=${aclm_bin}$<SEMICOLON>coordinate$<SEMICOLON>--bus$<SEMICOLON>aclm-no-such-bus$<SEMICOLON>--no-telemetry
         -DEXPECT_RC_NONZERO=1 "-DEXPECT_OUTPUT=start the team with aclm launch" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
add_test(NAME cli.run_robot_out_of_range COMMAND ${CMAKE_COMMAND}
         -DCMD=${aclm_bin}$<SEMICOLON>run$<SEMICOLON>--robot$<SEMICOLON>5$<SEMICOLON>--bus$<SEMICOLON>x$<SEMICOLON>--no-telemetry
         -DEXPECT_RC_NONZERO=1 "-DEXPECT_OUTPUT=--robot 5: scenario 'two-robots-flat-box' has robots 0-1"
         -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
add_test(NAME cli.launch_refuses_robot COMMAND ${CMAKE_COMMAND}
         -DCMD=${aclm_bin}$<SEMICOLON>launch$<SEMICOLON>--robot$<SEMICOLON>1
         -DEXPECT_RC_NONZERO=1 "-DEXPECT_OUTPUT=--robot is set by the launcher" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
# --clock-drift-ppm (fault injection) drifts a robot part's clock off the bus: refused, naming
# what it needs, in a one-process run.
add_test(NAME cli.run_refuses_clock_drift COMMAND ${CMAKE_COMMAND}
         -DCMD=${aclm_bin}$<SEMICOLON>run$<SEMICOLON>--clock-drift-ppm$<SEMICOLON>100$<SEMICOLON>--duration$<SEMICOLON>0.1
         -DEXPECT_RC_NONZERO=1 "-DEXPECT_OUTPUT=--clock-drift-ppm drifts the clock of a robot's part off the bus"
         -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
set_tests_properties(cli.coordinate_missing_bus cli.run_robot_out_of_range cli.launch_refuses_robot
                     cli.run_refuses_clock_drift PROPERTIES LABELS unit)

# aclm doctor's FAIL paths through the binary: exit non-zero, the failing check named.
add_test(NAME cli.doctor_can_missing_config COMMAND ${CMAKE_COMMAND}
         -DCMD=${aclm_bin}$<SEMICOLON>doctor$<SEMICOLON>--hal$<SEMICOLON>can$<SEMICOLON>--config$<SEMICOLON>/nonexistent/can.toml$<SEMICOLON>--lcm-url$<SEMICOLON>memq://
         -DEXPECT_RC_NONZERO=1 "-DEXPECT_OUTPUT=FAIL can config" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
add_test(NAME cli.doctor_bad_scenario COMMAND ${CMAKE_COMMAND}
         -DCMD=${aclm_bin}$<SEMICOLON>doctor$<SEMICOLON>--scenario$<SEMICOLON>no-such$<SEMICOLON>--lcm-url$<SEMICOLON>memq://
         -DEXPECT_RC_NONZERO=1 "-DEXPECT_OUTPUT=FAIL config" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
set_tests_properties(cli.doctor_can_missing_config cli.doctor_bad_scenario PROPERTIES LABELS unit)
# aclm doctor --listen with nobody publishing: exit non-zero, saying that nothing came.
add_test(NAME cli.doctor_listen_nothing COMMAND ${CMAKE_COMMAND}
         -DCMD=${aclm_bin}$<SEMICOLON>doctor$<SEMICOLON>--listen$<SEMICOLON>0.2$<SEMICOLON>--lcm-url$<SEMICOLON>memq://
         -DEXPECT_RC_NONZERO=1 "-DEXPECT_OUTPUT=no fault counters on memq://" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
set_tests_properties(cli.doctor_listen_nothing PROPERTIES LABELS unit)
# aclm blackbox on a file that is not there: exit non-zero, naming the file.
add_test(NAME cli.blackbox_missing_file COMMAND ${CMAKE_COMMAND}
         -DCMD=${aclm_bin}$<SEMICOLON>blackbox$<SEMICOLON>/nonexistent/box.bin
         -DEXPECT_RC_NONZERO=1 "-DEXPECT_OUTPUT=black box '/nonexistent/box.bin' cannot be read" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
set_tests_properties(cli.blackbox_missing_file PROPERTIES LABELS unit)

# Issue 13 (docs/reliability.md): a duration that cannot be represented is refused, and an
# output that cannot be written is refused before the run starts (no thread, no motor):
# "aclm: threads" is printed once the RT threads exist, so it must not appear.
set(aclm_run_quick ${aclm_bin}$<SEMICOLON>run$<SEMICOLON>--no-telemetry$<SEMICOLON>--quiet)
add_test(NAME cli.run_duration_unrepresentable COMMAND ${CMAKE_COMMAND}
         -DCMD=${aclm_run_quick}$<SEMICOLON>--no-outputs$<SEMICOLON>--duration$<SEMICOLON>1e10
         -DEXPECT_RC_NONZERO=1 "-DEXPECT_OUTPUT=--duration 1e+10 s cannot be represented"
         "-DFORBID_OUTPUT=aclm: threads" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
add_test(NAME cli.run_log_unwritable COMMAND ${CMAKE_COMMAND}
         -DCMD=${aclm_run_quick}$<SEMICOLON>--duration$<SEMICOLON>0.1$<SEMICOLON>--log$<SEMICOLON>/nonexistent-dir/x.csv
         -DEXPECT_RC_NONZERO=1 "-DEXPECT_OUTPUT=--log '/nonexistent-dir/x.csv' cannot be written"
         "-DFORBID_OUTPUT=aclm: threads" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
add_test(NAME cli.run_render_unwritable COMMAND ${CMAKE_COMMAND}
         -DCMD=${aclm_run_quick}$<SEMICOLON>--duration$<SEMICOLON>0.1$<SEMICOLON>--render$<SEMICOLON>/nonexistent-dir/x.png
         -DEXPECT_RC_NONZERO=1 "-DEXPECT_OUTPUT=--render '/nonexistent-dir/x.png' cannot be written"
         "-DFORBID_OUTPUT=aclm: threads" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
add_test(NAME cli.run_plot_unwritable COMMAND ${CMAKE_COMMAND}
         -DCMD=${aclm_run_quick}$<SEMICOLON>--duration$<SEMICOLON>0.1$<SEMICOLON>--log$<SEMICOLON>${CMAKE_CURRENT_BINARY_DIR}/plot_unwritable.csv$<SEMICOLON>--plot$<SEMICOLON>/nonexistent-dir/x.png
         -DEXPECT_RC_NONZERO=1 "-DEXPECT_OUTPUT=--plot '/nonexistent-dir/x.png' cannot be written"
         "-DFORBID_OUTPUT=aclm: threads" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
set_tests_properties(cli.run_duration_unrepresentable cli.run_log_unwritable cli.run_render_unwritable
                     cli.run_plot_unwritable PROPERTIES LABELS unit)
# Issue 13, the CSV run log's flush: a whole lockstep run SIGKILLed 1.2 s of wall time after it
# printed "t = 3.0 s" still has the row of t = 3.0 s in its CSV (docs/reliability.md, "The CSV
# run log"). It fails when the once-a-second flush is disabled (checked: the CSV then ends at
# the last mode change, t = 0.52 s).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME cli.run_log_survives_sigkill
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/run_log_kill_test.py ${aclm_bin}
                 ${PROJECT_SOURCE_DIR}/firmware/config ${CMAKE_CURRENT_BINARY_DIR}/run_log_kill)
set_tests_properties(cli.run_log_survives_sigkill PROPERTIES LABELS sim TIMEOUT 300 PASS_REGULAR_EXPRESSION "PASS: ")
if(ACLM_RELEASE_BUILD)
  add_test(NAME cli.profile_json_unwritable COMMAND ${CMAKE_COMMAND}
           -DCMD=${aclm_bin}$<SEMICOLON>profile$<SEMICOLON>--duration$<SEMICOLON>0.1$<SEMICOLON>--json$<SEMICOLON>/nonexistent-dir/x.json
           -DEXPECT_RC_NONZERO=1 "-DEXPECT_OUTPUT=--json '/nonexistent-dir/x.json' cannot be written"
           "-DFORBID_OUTPUT=aclm: threads" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
  set_tests_properties(cli.profile_json_unwritable PROPERTIES LABELS unit)
endif()

# Scenario files → simulator scene (needs MuJoCo and sim_hal).
# aclm command (issue 13, authenticated commands): the key checks without a controller, then
# the whole path against a running aclm run.
foreach(sub IN ITEMS goal stop stand carry reset keygen)
  add_test(NAME cli.help_command_${sub} COMMAND ${aclm_bin} command ${sub} --help)
  set_tests_properties(cli.help_command_${sub} PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION "Usage: .*${sub}")
endforeach()
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/open.key "00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff\n")
file(CHMOD ${CMAKE_CURRENT_BINARY_DIR}/open.key PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ WORLD_READ)
add_test(NAME cli.command_key_readable_by_others COMMAND ${CMAKE_COMMAND}
         -DCMD=${aclm_bin}$<SEMICOLON>command$<SEMICOLON>stand$<SEMICOLON>--key$<SEMICOLON>${CMAKE_CURRENT_BINARY_DIR}/open.key$<SEMICOLON>--lcm-url$<SEMICOLON>memq://$<SEMICOLON>--wait$<SEMICOLON>0
         "-DEXPECT_OUTPUT=has mode 0644: group or others may read it" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
add_test(NAME cli.command_goal_without_key COMMAND ${CMAKE_COMMAND}
         -DCMD=${aclm_bin}$<SEMICOLON>command$<SEMICOLON>goal$<SEMICOLON>1$<SEMICOLON>0$<SEMICOLON>0.8$<SEMICOLON>--lcm-url$<SEMICOLON>memq://
         "-DEXPECT_OUTPUT=no key: give --key FILE" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
add_test(NAME cli.command_stop_needs_no_key COMMAND ${aclm_bin} command stop --lcm-url memq:// --wait 0)
set_tests_properties(cli.command_stop_needs_no_key PROPERTIES PASS_REGULAR_EXPRESSION "sent stop")
set_tests_properties(cli.command_key_readable_by_others cli.command_goal_without_key cli.command_stop_needs_no_key
                     PROPERTIES LABELS unit)
add_test(NAME cli.command_signed_end_to_end
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/command_e2e.sh ${aclm_bin} ${PROJECT_SOURCE_DIR}/firmware/config
                 ${CMAKE_CURRENT_BINARY_DIR}/command_e2e)
set_tests_properties(cli.command_signed_end_to_end PROPERTIES LABELS sim TIMEOUT 180 PASS_REGULAR_EXPRESSION "PASS: signed stand")

aclm_gtest(NAME firmware_scene_tests SOURCES scene_setup_test.cc LIBS aclm_firmware)

# Scenario → planner (height map vs the simulated ground, refusals) and the default
# scenario's MPC run on the kinematic simulator.
aclm_gtest(NAME firmware_planner_tests SOURCES planner_setup_test.cc LIBS aclm_firmware TIMEOUT 600)

# aclm plan through the binary: the CSV header names the issue's columns; bad input fails
# naming it.
add_test(NAME cli.plan_short COMMAND ${CMAKE_COMMAND}
         -DCMD=${aclm_bin}$<SEMICOLON>plan$<SEMICOLON>--duration$<SEMICOLON>1$<SEMICOLON>--log$<SEMICOLON>${CMAKE_CURRENT_BINARY_DIR}/plan_short.csv
         -DCSV=${CMAKE_CURRENT_BINARY_DIR}/plan_short.csv -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_plan_csv.cmake)
add_test(NAME cli.plan_unknown_scenario COMMAND ${CMAKE_COMMAND}
         -DCMD=${aclm_bin}$<SEMICOLON>plan$<SEMICOLON>--scenario$<SEMICOLON>no-such
         -DEXPECT_RC_NONZERO=1 -DEXPECT_OUTPUT=no-such -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
add_test(NAME cli.plan_no_payload COMMAND ${CMAKE_COMMAND}
         -DCMD=${aclm_bin}$<SEMICOLON>plan$<SEMICOLON>--scenario$<SEMICOLON>one-robot-flat
         -DEXPECT_RC_NONZERO=1 -DEXPECT_OUTPUT=payload -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
add_test(NAME cli.plan_list COMMAND ${aclm_bin} plan --list-scenarios)
set_tests_properties(cli.plan_list PROPERTIES PASS_REGULAR_EXPRESSION "two-robots-flat-box")
set_tests_properties(cli.plan_short cli.plan_unknown_scenario cli.plan_no_payload cli.plan_list PROPERTIES LABELS unit)
if(ACLM_RELEASE_BUILD)
  add_test(NAME bench.mpc_smoke COMMAND ${aclm_bin} bench mpc --robots 2,3 --terrain flat --duration 0.5
           --json ${CMAKE_CURRENT_BINARY_DIR}/bench_mpc_smoke.json)
  add_test(NAME bench.convergence_smoke COMMAND ${aclm_bin} bench convergence --trials 1 --duration 0.5
           --json ${CMAKE_CURRENT_BINARY_DIR}/bench_convergence_smoke.json)
  set_tests_properties(bench.mpc_smoke bench.convergence_smoke PROPERTIES LABELS bench TIMEOUT 300)
endif()

# Tuning without recompiling (docs/configuration.md "Tuning"): --print-config round-trips and
# an out-of-range gain is refused (fast, no run), and the printed file runs to the same state
# hash while a changed weight or gain changes it (sim).
add_test(NAME cli.run_print_config_roundtrip
         COMMAND ${CMAKE_COMMAND} -DCMD=${aclm_bin} -DCONFIG_DIR=${PROJECT_SOURCE_DIR}/firmware/config
                 -DSCENARIO=two-robots-flat-box -DOUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/print_config
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_print_config.cmake)
set_tests_properties(cli.run_print_config_roundtrip PROPERTIES LABELS unit)
add_test(NAME cli.run_tuning_changes_hash
         COMMAND ${CMAKE_COMMAND} -DCMD=${aclm_bin} -DCONFIG_DIR=${PROJECT_SOURCE_DIR}/firmware/config
                 -DSCENARIO=two-robots-flat-box -DDURATION=3 -DSEED=3
                 -DOUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/tuned_hash
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_tuned_hash.cmake)
set_tests_properties(cli.run_tuning_changes_hash PROPERTIES LABELS sim TIMEOUT 600)
