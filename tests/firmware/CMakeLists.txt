aclm_gtest(NAME firmware_tests
  SOURCES config_test.cc bench_report_test.cc lcm_roundtrip_test.cc safety_test.cc command_validation_test.cc doctor_test.cc telemetry_test.cc
  LIBS aclm_firmware_core)

# The CLI: --help for every command exits 0; unknown flags and bad values fail naming them.
set(aclm_bin $<TARGET_FILE:aclm>)
add_test(NAME cli.help COMMAND ${aclm_bin} --help)
set_tests_properties(cli.help PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION "Subcommands:")
foreach(sub IN ITEMS run plan bench profile doctor)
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

# aclm doctor's FAIL paths through the binary: exit non-zero, the failing check named.
add_test(NAME cli.doctor_can_missing_config COMMAND ${CMAKE_COMMAND}
         -DCMD=${aclm_bin}$<SEMICOLON>doctor$<SEMICOLON>--hal$<SEMICOLON>can$<SEMICOLON>--config$<SEMICOLON>/nonexistent/can.toml$<SEMICOLON>--lcm-url$<SEMICOLON>memq://
         -DEXPECT_RC_NONZERO=1 "-DEXPECT_OUTPUT=FAIL can config" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
add_test(NAME cli.doctor_bad_scenario COMMAND ${CMAKE_COMMAND}
         -DCMD=${aclm_bin}$<SEMICOLON>doctor$<SEMICOLON>--scenario$<SEMICOLON>no-such$<SEMICOLON>--lcm-url$<SEMICOLON>memq://
         -DEXPECT_RC_NONZERO=1 "-DEXPECT_OUTPUT=FAIL config" -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
set_tests_properties(cli.doctor_can_missing_config cli.doctor_bad_scenario PROPERTIES LABELS unit)

# Scenario files → simulator scene (needs MuJoCo and sim_hal).
aclm_gtest(NAME firmware_scene_tests SOURCES scene_setup_test.cc LIBS aclm_firmware)
