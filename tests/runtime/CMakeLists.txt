# The team runtime (firmware/src/runtime/team_runtime.cc and its parts): whole runs on the simulated HAL in
# lockstep (allocation guard on every RT thread, determinism, stale-plan hold), the CAN RT
# refusal, and SIGTERM handling of the `aclm run` binary.
aclm_gtest(NAME runtime_tests
  SOURCES team_runtime_test.cc latency_histogram_test.cc mpc_plan_source_test.cc team_supervisor_test.cc
          robot_loop_test.cc mpc_loop_test.cc fault_record_run_test.cc reset_run_test.cc
  LIBS aclm_firmware
  LABELS sim
  TIMEOUT 900)
# The SIGTERM test runs the binary.
add_dependencies(runtime_tests aclm)

# The reference plan source's programs (`aclm run --motion`; plan/reference_motion.h).
aclm_gtest(NAME reference_motion_tests SOURCES reference_motion_test.cc LIBS aclm_firmware)

# The terrain experiment's result and statistics code on synthetic series (fast), and
# `aclm experiment terrains` through the binary on a short flat walk (a physics run: label sim).
aclm_gtest(NAME experiment_tests SOURCES terrain_experiment_test.cc robustness_experiment_test.cc LIBS aclm_firmware)
add_test(NAME cli.experiment_terrains_flat
         COMMAND ${CMAKE_COMMAND} -DCMD=$<TARGET_FILE:aclm>
                 -DCONFIG_DIR=${CMAKE_CURRENT_SOURCE_DIR}/config
                 -DOUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/experiment_terrains_flat
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_terrains_json.cmake)
set_tests_properties(cli.experiment_terrains_flat PROPERTIES LABELS sim TIMEOUT 600)
add_test(NAME cli.experiment_terrains_jobs
         COMMAND ${CMAKE_COMMAND} -DCMD=$<TARGET_FILE:aclm>
                 -DCONFIG_DIR=${CMAKE_CURRENT_SOURCE_DIR}/config
                 -DOUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/experiment_terrains_jobs
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_terrains_jobs.cmake)
set_tests_properties(cli.experiment_terrains_jobs PROPERTIES LABELS sim TIMEOUT 600)
add_test(NAME cli.experiment_terrains_unknown_scenario COMMAND ${CMAKE_COMMAND}
         -DCMD=$<TARGET_FILE:aclm>$<SEMICOLON>experiment$<SEMICOLON>terrains$<SEMICOLON>--scenarios$<SEMICOLON>two-robots-flat-box,no-such-terrain
         -DEXPECT_RC_NONZERO=1 -DEXPECT_OUTPUT=no-such-terrain
         -P ${PROJECT_SOURCE_DIR}/tests/firmware/expect_failure.cmake)
set_tests_properties(cli.experiment_terrains_unknown_scenario PROPERTIES LABELS unit)

# `aclm experiment obstacles` through the binary (6 s of the course), and its refusal of a
# scenario without obstacles.
add_test(NAME cli.experiment_obstacles_short
         COMMAND ${CMAKE_COMMAND} -DCMD=$<TARGET_FILE:aclm>
                 -DOUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/experiment_obstacles_short
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_obstacles_json.cmake)
set_tests_properties(cli.experiment_obstacles_short PROPERTIES LABELS sim TIMEOUT 600)
add_test(NAME cli.experiment_obstacles_needs_obstacles COMMAND ${CMAKE_COMMAND}
         -DCMD=$<TARGET_FILE:aclm>$<SEMICOLON>experiment$<SEMICOLON>obstacles$<SEMICOLON>--scenario$<SEMICOLON>two-robots-flat-box
         -DEXPECT_RC_NONZERO=1 "-DEXPECT_OUTPUT=has no obstacles"
         -P ${PROJECT_SOURCE_DIR}/tests/firmware/expect_failure.cmake)
set_tests_properties(cli.experiment_obstacles_needs_obstacles PROPERTIES LABELS unit)
# aclm experiment robustness / ablation refuse bad values naming them, before any run.
add_test(NAME cli.experiment_robustness_bad_error COMMAND ${CMAKE_COMMAND}
         -DCMD=$<TARGET_FILE:aclm>$<SEMICOLON>experiment$<SEMICOLON>robustness$<SEMICOLON>--errors$<SEMICOLON>0,-1
         -DEXPECT_RC_NONZERO=1 "-DEXPECT_OUTPUT=--errors: -1 is out of range [-0.9, 4]"
         -DFORBID_OUTPUT=cell
         -P ${PROJECT_SOURCE_DIR}/tests/firmware/expect_failure.cmake)
add_test(NAME cli.experiment_robustness_bad_kind COMMAND ${CMAKE_COMMAND}
         -DCMD=$<TARGET_FILE:aclm>$<SEMICOLON>experiment$<SEMICOLON>robustness$<SEMICOLON>--kinds$<SEMICOLON>mass,shape
         -DEXPECT_RC_NONZERO=1 "-DEXPECT_OUTPUT=--kinds: 'shape' is not mass or inertia"
         -P ${PROJECT_SOURCE_DIR}/tests/firmware/expect_failure.cmake)
add_test(NAME cli.experiment_ablation_bad_mode COMMAND ${CMAKE_COMMAND}
         -DCMD=$<TARGET_FILE:aclm>$<SEMICOLON>experiment$<SEMICOLON>ablation$<SEMICOLON>--modes$<SEMICOLON>full,torque
         -DEXPECT_RC_NONZERO=1 "-DEXPECT_OUTPUT=--modes: 'torque' is not full, force or torque_x"
         -P ${PROJECT_SOURCE_DIR}/tests/firmware/expect_failure.cmake)
add_test(NAME cli.run_model_error_out_of_range COMMAND ${CMAKE_COMMAND}
         -DCMD=$<TARGET_FILE:aclm>$<SEMICOLON>run$<SEMICOLON>--model-error-mass$<SEMICOLON>5
         -DEXPECT_RC_NONZERO=1 "-DEXPECT_OUTPUT=--model-error-mass"
         -P ${PROJECT_SOURCE_DIR}/tests/firmware/expect_failure.cmake)
add_test(NAME cli.run_link_partition_malformed COMMAND ${CMAKE_COMMAND}
         -DCMD=$<TARGET_FILE:aclm>$<SEMICOLON>run$<SEMICOLON>--link-partition$<SEMICOLON>1:x:2
         -DEXPECT_RC_NONZERO=1 "-DEXPECT_OUTPUT=--link-partition '1:x:2' is not ROBOT:FROM:TO"
         -P ${PROJECT_SOURCE_DIR}/tests/firmware/expect_failure.cmake)
add_test(NAME cli.run_link_partition_no_such_robot COMMAND ${CMAKE_COMMAND}
         -DCMD=$<TARGET_FILE:aclm>$<SEMICOLON>run$<SEMICOLON>--link-partition$<SEMICOLON>5:1:2
         -DEXPECT_RC_NONZERO=1 "-DEXPECT_OUTPUT=partition_robot 5 is not a robot of this team of 2"
         -P ${PROJECT_SOURCE_DIR}/tests/firmware/expect_failure.cmake)
set_tests_properties(cli.experiment_robustness_bad_error cli.experiment_robustness_bad_kind
                     cli.experiment_ablation_bad_mode cli.run_model_error_out_of_range
                     cli.run_link_partition_malformed cli.run_link_partition_no_such_robot PROPERTIES LABELS unit)

# Smoke run of the latency profiler (Release only: timing commands refuse other builds).
# Reports numbers; passes on a clean exit and a written JSON, never on timing.
if(ACLM_RELEASE_BUILD AND NOT ACLM_CROSS_SUBSET)
  add_test(NAME bench.profile_smoke
           COMMAND $<TARGET_FILE:aclm> profile --hal sim --duration 1 --quiet
                   --json ${CMAKE_CURRENT_BINARY_DIR}/profile_smoke.json)
  set_tests_properties(bench.profile_smoke PROPERTIES LABELS bench TIMEOUT 300
                       PASS_REGULAR_EXPRESSION "wrote .*profile_smoke.json")
  # The black box's cost bench: its three rows printed (never judged on time).
  add_test(NAME bench.blackbox_smoke
           COMMAND $<TARGET_FILE:aclm> bench blackbox --samples 10 --dumps 2 --dir ${CMAKE_CURRENT_BINARY_DIR}
                   --json ${CMAKE_CURRENT_BINARY_DIR}/blackbox_smoke.json)
  set_tests_properties(bench.blackbox_smoke PROPERTIES LABELS bench TIMEOUT 120
                       PASS_REGULAR_EXPRESSION "blackbox_push.*fault_count_wbc.*blackbox_dump")
endif()
# Where the SIGTERM test finds the binary (the build tree's aclm).
target_compile_definitions(runtime_tests PRIVATE ACLM_EXE_PATH="$<TARGET_FILE:aclm>")

# The state hash (docs/runtime.md): two `aclm run --clock sim --hash` processes of the
# default scenario with one seed agree, another seed differs. Its log line is the value a
# refactoring of the runtime is checked against.
add_test(NAME cli.run_state_hash_repeatable
         COMMAND ${CMAKE_COMMAND} -DCMD=$<TARGET_FILE:aclm> -DCONFIG_DIR=${PROJECT_SOURCE_DIR}/firmware/config
                 -DSCENARIO=two-robots-flat-box -DDURATION=3 -DSEED=3
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_state_hash.cmake)
set_tests_properties(cli.run_state_hash_repeatable PROPERTIES LABELS sim TIMEOUT 300)

# The black-box recorder: the ring, the dump and its reader (unit), and a physics run with the
# NaN drill that writes the box, read back by `aclm blackbox` with the fault visible (sim).
aclm_gtest(NAME black_box_tests SOURCES black_box_test.cc LIBS aclm_firmware)
add_test(NAME cli.run_black_box_on_fault
         COMMAND ${CMAKE_COMMAND} -DCMD=$<TARGET_FILE:aclm> -DCONFIG_DIR=${PROJECT_SOURCE_DIR}/firmware/config
                 -DOUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/run_black_box_on_fault
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_black_box.cmake)
set_tests_properties(cli.run_black_box_on_fault PROPERTIES LABELS sim TIMEOUT 300)

# The ADMM iterates' LCM wire format and the simulated network with its faults (unit), and
# physics runs with the iterates over it (sim): lossless gives the in-process state hash,
# loss and delay still reach the goal, a partitioned robot holds the team.
aclm_gtest(NAME network_link_tests SOURCES network_link_test.cc LIBS aclm_firmware)
aclm_gtest(NAME link_run_tests SOURCES link_run_test.cc LIBS aclm_firmware LABELS sim TIMEOUT 900)
# The same messages between processes over LCM UDP multicast on loopback (unit: a few seconds).
aclm_gtest(NAME udp_link_tests SOURCES udp_link_test.cc LIBS aclm_firmware)
# Team forming on the same group: every robot joined with the same team file, clock offsets,
# refusals (unit: about 2 s).
aclm_gtest(NAME team_forming_tests SOURCES team_forming_test.cc LIBS aclm_firmware)
# The team bus in shared memory: places, refusals, a futex across processes (unit, < 1 s).
aclm_gtest(NAME team_bus_tests SOURCES team_bus_test.cc LIBS aclm_firmware)
# The robots' subproblems answering from their own loops over UDP: the in-place plans bit for
# bit, no allocation on either side (unit: a few seconds).
aclm_gtest(NAME remote_subproblem_tests SOURCES remote_subproblem_test.cc LIBS aclm_firmware)
# The team bus's crossing ports mirrored over UDP between two heap buses on loopback: byte for
# byte, wake events, loss, duplicates, reordering, foreign datagrams, repeated modes, no
# allocation in the publish or the pumps (unit: about a second).
aclm_gtest(NAME port_mirror_tests SOURCES port_mirror_test.cc LIBS aclm_firmware)
# aclm launch: the team in several processes on this host (docs/runtime.md). The state hashes
# of the one-process run (hash: 3 s runs; goal: the default scenario to its end), a robot's
# process SIGKILLed, a late part refused, SIGINT through the coordinator's stop sequence,
# 5 % of the ADMM messages lost, the outputs (the log byte for byte the one-process run's), each
# part's own black box on a fault (the one-process box's records), every robot's telemetry from
# its own part (lcm-logger on a private port), the parts on their own clocks (--clock wall), the
# coordinator on its own bus with robot i's ports mirrored over UDP (--mirror-ports).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
foreach(case IN ITEMS hash goal loss killed late sigint outputs blackbox telemetry wall mirror mirror_killed mirror_coordinator_killed robot_sigterm)
  add_test(NAME cli.launch_${case}
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/launch_test.py $<TARGET_FILE:aclm> ${case})
  set_tests_properties(cli.launch_${case} PROPERTIES LABELS sim TIMEOUT 900 PASS_REGULAR_EXPRESSION "PASS")
endforeach()
# The cases in real time (--clock wall --rt: every part's loops SCHED_FIFO on this host's cores)
# run alone, as the CAN wall-clock runs do: two such teams on the two cores of CI's machine
# starve each other's FIFO threads (seen 2026-12-25: cli.launch_mirror beside
# cli.launch_mirror_killed, the MPC over its deadline 5 periods in a row, the team held and
# resumed nine times, robot 0 tipped at 0.8 rad). Their assertions are unchanged.
set_tests_properties(cli.launch_wall cli.launch_mirror cli.launch_mirror_killed cli.launch_mirror_coordinator_killed
                     cli.launch_robot_sigterm PROPERTIES RUN_SERIAL TRUE)
