# Real SocketCAN tests (label vcan): under qemu on Debian's kernel where the host has no
# CAN, natively where it has vcan. How it works and how to add a test: docs/vcan.md.
include(${CMAKE_CURRENT_SOURCE_DIR}/AclmVcan.cmake)

# The kernel's raw CAN sockets as the backend uses them. Not an aclm_gtest: its cases must
# not run on the host (no AF_CAN); the harness runs them in the VM.
add_executable(vcan_raw_socket_test raw_socket_test.cc)
target_link_libraries(vcan_raw_socket_test PRIVATE aclm_alloc_guard GTest::gtest_main aclm_warnings)

# The harness itself, without a VM (cpio writer, path mirroring, gtest listing, verdicts).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME vcan_harness_selftest
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/harness_selftest.py)
set_tests_properties(vcan_harness_selftest PROPERTIES LABELS unit TIMEOUT 60)

# The SocketCAN backend against the emulator core on vcan0..vcan6, candump/cansend as peers.
if(TARGET aclm_hal_can AND TARGET aclm_motor_emulator_core)
  add_executable(vcan_can_backend_test can_backend_vcan_test.cc)
  target_link_libraries(vcan_can_backend_test PRIVATE aclm_hal_can aclm_motor_emulator_core
                        aclm_alloc_guard GTest::gtest_main aclm_warnings)
endif()

# ---- Registrations: one line per test (or per GoogleTest binary). -------------------------
aclm_vcan_test(NAME candump_sees_cansend TIMEOUT 90
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/scripts/candump_sees_cansend.sh vcan0)
aclm_vcan_gtest(TARGET vcan_raw_socket_test NAME raw_socket TIMEOUT 60)
if(TARGET vcan_can_backend_test)
  aclm_vcan_gtest(TARGET vcan_can_backend_test NAME can_backend TIMEOUT 180)
endif()
# The emulator binary against can-utils only (no project code on the checking side).
if(TARGET aclm-motor-emulator)
  aclm_vcan_test(NAME emulator_protocol TIMEOUT 90
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/scripts/emulator_protocol.sh
            $<TARGET_FILE:aclm-motor-emulator> ${PROJECT_SOURCE_DIR}/firmware/config/can/b1-z1.toml)
endif()
# The SocketCAN engineer's vcan binary (tests/hal/can_vcan_test.cc): real-time backend and
# emulator thread on one bus, and the full robot against the aclm-motor-emulator process.
if(TARGET can_vcan_test AND TARGET aclm-motor-emulator)
  aclm_vcan_gtest(TARGET can_vcan_test NAME can_vcan TIMEOUT 300
    FILES $<TARGET_FILE:aclm-motor-emulator> ${PROJECT_SOURCE_DIR}/firmware/config/can
    ENV ACLM_CAN_IFACES=vcan0,vcan1,vcan2,vcan3,vcan4,vcan5,vcan6
        ACLM_MOTOR_EMULATOR=$<TARGET_FILE:aclm-motor-emulator>
        ACLM_CAN_CONFIG=${PROJECT_SOURCE_DIR}/firmware/config/can/b1-z1.toml)
endif()
# `aclm run --hal can --clock sim` (lockstep CAN clock) against one emulator process per
# robot; protocol assertions only (docs/vcan.md). One robot on vcan0..vcan6 for 2 s of
# simulated time; the two-robot team (14 buses, vcan8..vcan13 created by the script) for 1 s.
if(TARGET aclm AND TARGET aclm-motor-emulator)
  # Under the sanitizers (ACLM_SANITIZE: the asan preset) the two whole runs are far slower in
  # the TCG VM (the team's was killed at 400 s): there they get 1500 s each and a boot of their
  # own (group vcan_runs), which `ctest -j2` runs beside the other vcan tests' VM. The runs and
  # their assertions are the same.
  if(ACLM_SANITIZE)
    set(aclm_run_can_sim_limits TIMEOUT 1500 GROUP vcan_runs)
  else()
    # 900 s: the qemu tier's TCG runs these about 100-250 times slower than real time, and
    # in the whole suite (ctest -j2) the VM shares the two cores with the physics tests: the
    # 1 s two-robot launch took 247 s in a fresh-clone CI, so the 3 s killed run needs more
    # than the 400 s it had (it timed out there, 2026-12-25).
    set(aclm_run_can_sim_limits TIMEOUT 900)
  endif()
  aclm_vcan_test(NAME run_can_sim ${aclm_run_can_sim_limits}
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/scripts/run_can_sim.sh $<TARGET_FILE:aclm>
            $<TARGET_FILE:aclm-motor-emulator> ${PROJECT_SOURCE_DIR}/firmware/config 2 1
    FILES ${PROJECT_SOURCE_DIR}/firmware/config ${PROJECT_SOURCE_DIR}/sim_hal/models)
  aclm_vcan_test(NAME run_can_sim_team ${aclm_run_can_sim_limits}
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/scripts/run_can_sim.sh $<TARGET_FILE:aclm>
            $<TARGET_FILE:aclm-motor-emulator> ${PROJECT_SOURCE_DIR}/firmware/config 1 2
    FILES ${PROJECT_SOURCE_DIR}/firmware/config ${PROJECT_SOURCE_DIR}/sim_hal/models)
  # Issue 15: the same team as `aclm launch --hal can --clock sim`: each robot's own process
  # (aclm run --robot I) drives only its own 7 buses against its emulator, the simulator's part
  # is the CAN lockstep's clock, the coordinator plans; the same protocol assertions per robot.
  aclm_vcan_test(NAME run_can_launch ${aclm_run_can_sim_limits}
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/scripts/run_can_sim.sh $<TARGET_FILE:aclm>
            $<TARGET_FILE:aclm-motor-emulator> ${PROJECT_SOURCE_DIR}/firmware/config 1 2 launch
    FILES ${PROJECT_SOURCE_DIR}/firmware/config ${PROJECT_SOURCE_DIR}/sim_hal/models)
  # Robot 1's process SIGKILLed once both carry (3 s simulated): the CAN stepper counts it from
  # then on, the team holds, the run reaches its duration, robot 0's buses keep every check.
  aclm_vcan_test(NAME run_can_launch_killed ${aclm_run_can_sim_limits}
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/scripts/run_can_sim.sh $<TARGET_FILE:aclm>
            $<TARGET_FILE:aclm-motor-emulator> ${PROJECT_SOURCE_DIR}/firmware/config 3 2 killed
    FILES ${PROJECT_SOURCE_DIR}/firmware/config ${PROJECT_SOURCE_DIR}/sim_hal/models)
  # The same four runs natively on unix buses (hal/can/transport.h: the same frames over
  # AF_UNIX seqpacket sockets, no AF_CAN needed): the CAN HAL, the backend's protocol and the
  # launched team's parts against the emulator on every host, in seconds instead of minutes.
  foreach(spec IN ITEMS "run_can_sim|2 1 run" "run_can_sim_team|1 2 run" "run_can_launch|1 2 launch"
                        "run_can_launch_killed|3 2 killed")
    string(REPLACE "|" ";" parts "${spec}")
    list(GET parts 0 name)
    list(GET parts 1 args)
    separate_arguments(args)
    add_test(NAME can_unix.${name}
      COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/scripts/run_can_sim.sh $<TARGET_FILE:aclm>
              $<TARGET_FILE:aclm-motor-emulator> ${PROJECT_SOURCE_DIR}/firmware/config ${args} unix)
    set_tests_properties(can_unix.${name} PROPERTIES LABELS sim TIMEOUT 300 PASS_REGULAR_EXPRESSION "PASS")
  endforeach()
  # Issue 15: the launched team on the wall clock with the CAN HAL (each robot's part on its own
  # 500 Hz timer, the coordinator's part stepping the supervisor on its own clock), 4 s in real
  # time. Alone (RUN_SERIAL): beside another test the host's two cores would miss CAN replies
  # and the fault ladder would rightly damp the robots; its real-time counts are printed only.
  add_test(NAME can_unix.run_can_launch_wall
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/scripts/run_can_sim.sh $<TARGET_FILE:aclm>
            $<TARGET_FILE:aclm-motor-emulator> ${PROJECT_SOURCE_DIR}/firmware/config 4 2 wall unix)
  set_tests_properties(can_unix.run_can_launch_wall PROPERTIES LABELS sim TIMEOUT 300 RUN_SERIAL TRUE
                       PASS_REGULAR_EXPRESSION "PASS")
  # The same with --mirror-ports: the coordinator's part off the bus, everything it exchanges
  # with the robots' parts over UDP (their first CAN readings, their start, the run's end too).
  add_test(NAME can_unix.run_can_launch_wall_mirror
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/scripts/run_can_sim.sh $<TARGET_FILE:aclm>
            $<TARGET_FILE:aclm-motor-emulator> ${PROJECT_SOURCE_DIR}/firmware/config 4 2 wall-mirror unix)
  set_tests_properties(can_unix.run_can_launch_wall_mirror PROPERTIES LABELS sim TIMEOUT 300 RUN_SERIAL TRUE
                       PASS_REGULAR_EXPRESSION "PASS")
  # The same with every robot's clock drifting 400 µs/s: team time follows it (6 s: a gain of
  # about 2.4 ms against the 0.5 ms the check leaves).
  add_test(NAME can_unix.run_can_launch_wall_drift
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/scripts/run_can_sim.sh $<TARGET_FILE:aclm>
            $<TARGET_FILE:aclm-motor-emulator> ${PROJECT_SOURCE_DIR}/firmware/config 6 2 wall-drift unix)
  set_tests_properties(can_unix.run_can_launch_wall_drift PROPERTIES LABELS sim TIMEOUT 300 RUN_SERIAL TRUE
                       PASS_REGULAR_EXPRESSION "PASS")
  # Issue 13: a failed ACLM_DEMAND in `aclm run --hal can` (a hung MPC under the lockstep
  # timeout) damps every motor before the process aborts (candump sees the damping frames).
  aclm_vcan_test(NAME run_can_safe_stop TIMEOUT 200
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/scripts/run_can_safe_stop.sh $<TARGET_FILE:aclm>
            $<TARGET_FILE:aclm-motor-emulator> ${PROJECT_SOURCE_DIR}/firmware/config
    FILES ${PROJECT_SOURCE_DIR}/firmware/config ${PROJECT_SOURCE_DIR}/sim_hal/models)
  # Issue 13: a fault-ladder rung (a bus silent for 100 ticks) latches damping; the operator's
  # signed reset over LCM (UDP multicast on the VM's lo) clears it, and the robot stays in
  # damping (no automatic re-arming).
  # Its own VM (group vcan_reset): `ctest -R run_can_reset` boots only it, and `ctest -j2` runs
  # it beside the main group.
  if(ACLM_SANITIZE)
    set(aclm_run_can_reset_limits TIMEOUT 1500 GROUP vcan_reset)
  else()
    set(aclm_run_can_reset_limits TIMEOUT 400 GROUP vcan_reset)
  endif()
  aclm_vcan_test(NAME run_can_reset ${aclm_run_can_reset_limits}
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/scripts/run_can_reset.sh $<TARGET_FILE:aclm>
            $<TARGET_FILE:aclm-motor-emulator> ${PROJECT_SOURCE_DIR}/firmware/config
    FILES ${PROJECT_SOURCE_DIR}/firmware/config ${PROJECT_SOURCE_DIR}/sim_hal/models)
endif()

aclm_vcan_finalize()
