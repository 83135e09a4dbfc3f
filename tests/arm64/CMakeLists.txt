# The arm64 tier (label arm64): the whole project cross-built for Debian arm64 (the `arm64`
# preset, toolchain/arm64-multiarch.cmake) and run under qemu-aarch64-static, the
# CMAKE_CROSSCOMPILING_EMULATOR that CMake puts in front of every test whose command is one of
# our executables. What runs (docs/deployment.md#arm64 has the reasons and the times):
#   planning, control and estimation unit tests, the CAN backend against the motor-driver
#   emulator over socketpairs, the MuJoCo model and scene builder, the firmware's unit tests,
#   `aclm --help`, `aclm doctor`, a short `aclm run --hal sim --clock sim` and the arm64 .deb.
# Each test binary is one ctest entry (qemu starts once per binary). The folders' other tests
# (closed-loop physics runs of minutes natively, the vcan VM, benches, scripts that start the
# binary without the emulator) stay registered but DISABLED here, and their binaries are not
# built by default.

# binary | gtest filter ('' = every test) | timeout (s)
set(aclm_arm64_binaries
  "base_tests||300"
  "planning_tests||900"
  "control_hqp_tests||600"
  "control_model_tests||300"
  "control_wbc_tests||600"
  "estimation_tests||600"
  "can_codec_test||300"
  "can_backend_test||600"
  "can_config_test||300"
  "sim_hal_model_tests||600"
  "firmware_tests||600")

set(aclm_arm64_targets aclm aclm-motor-emulator aclm-sim-scene)
foreach(entry IN LISTS aclm_arm64_binaries)
  string(REPLACE "|" ";" fields "${entry}")
  list(GET fields 0 bin)
  list(GET fields 1 filter)
  list(GET fields 2 timeout)
  if(NOT TARGET ${bin})
    message(FATAL_ERROR "tests/arm64: no test binary '${bin}'")
  endif()
  list(APPEND aclm_arm64_targets ${bin})
  set(args --gtest_brief=1)
  if(filter)
    list(APPEND args --gtest_filter=${filter})
  endif()
  add_test(NAME arm64.${bin} COMMAND ${bin} ${args})
  set_tests_properties(arm64.${bin} PROPERTIES LABELS arm64 TIMEOUT ${timeout}
                       ENVIRONMENT "ACLM_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endforeach()

# The folders' own registrations: disabled, their extra binaries out of `all`. (CMake 3.25's
# set_tests_properties sees only this folder's tests, so each folder gets a ctest include file
# that disables its own.)
foreach(dir IN LISTS aclm_arm64_test_dirs)
  set(d ${CMAKE_CURRENT_SOURCE_DIR}/../${dir})
  get_property(dir_tests DIRECTORY ${d} PROPERTY TESTS)
  if(dir_tests)
    set(include_file ${CMAKE_CURRENT_BINARY_DIR}/disable_${dir}_tests.cmake)
    list(JOIN dir_tests "]==] [==[" quoted)
    file(WRITE ${include_file} "# Generated (tests/arm64): not part of the arm64 tier.\n"
         "set_tests_properties([==[${quoted}]==] PROPERTIES DISABLED ON)\n")
    set_property(DIRECTORY ${d} APPEND PROPERTY TEST_INCLUDE_FILES ${include_file})
  endif()
  get_property(dir_targets DIRECTORY ${d} PROPERTY BUILDSYSTEM_TARGETS)
  foreach(t IN LISTS dir_targets)
    get_target_property(type ${t} TYPE)
    if(type STREQUAL "EXECUTABLE" AND NOT t IN_LIST aclm_arm64_targets)
      set_target_properties(${t} PROPERTIES EXCLUDE_FROM_ALL ON)
    endif()
  endforeach()
endforeach()

# The binary itself under qemu: its help, the bring-up checks that need no CAN, and a short
# lockstep run of the default scenario on the MuJoCo HAL.
add_test(NAME arm64.aclm_help COMMAND aclm --help)
set_tests_properties(arm64.aclm_help PROPERTIES LABELS arm64 TIMEOUT 120 PASS_REGULAR_EXPRESSION "Subcommands:")
add_test(NAME arm64.aclm_doctor
         COMMAND ${CMAKE_COMMAND} -DEMULATOR=${CMAKE_CROSSCOMPILING_EMULATOR} -DEXE=$<TARGET_FILE:aclm>
                 -DMODE=doctor -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_run.cmake)
add_test(NAME arm64.run_sim_short
         COMMAND ${CMAKE_COMMAND} -DEMULATOR=${CMAKE_CROSSCOMPILING_EMULATOR} -DEXE=$<TARGET_FILE:aclm>
                 -DMODE=run -DDURATION=3 -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_run.cmake)
set_tests_properties(arm64.aclm_doctor PROPERTIES LABELS arm64 TIMEOUT 300)
set_tests_properties(arm64.run_sim_short PROPERTIES LABELS arm64 TIMEOUT 900)

# The arm64 .deb (cpack in this tree): architecture, Depends through dpkg-shlibdeps on the
# arm64 libraries, the layout, and the packaged programs starting under qemu from an
# extracted copy (tests/packaging/deb_contents_test.sh, shared with the amd64 check).
find_program(ACLM_DPKG_DEB dpkg-deb)
if(ACLM_DPKG_DEB)
  add_test(NAME arm64.deb_contents
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/packaging/deb_contents_test.sh ${PROJECT_BINARY_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/deb_contents arm64 ${CMAKE_CROSSCOMPILING_EMULATOR}
                   ${ACLM_ARM64_SYSROOT}/usr/lib/aarch64-linux-gnu)
  set_tests_properties(arm64.deb_contents PROPERTIES LABELS arm64 TIMEOUT 600)
endif()
