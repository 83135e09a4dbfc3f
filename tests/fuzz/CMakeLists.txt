# Fuzz harnesses (tests/fuzz/README): one per input surface, each with a property and a seed
# corpus in corpus/<name>/. In every build the harness is linked with replay_main.cc and
# ctest replays the corpus (plus the shipped config files) through it. Configured with clang
# and -DACLM_FUZZ=ON, the harness links libFuzzer instead and ctest fuzzes each for a bounded
# time (ACLM_FUZZ_SECONDS, 20 s each, the nine ≤ 3 min).
option(ACLM_FUZZ "Link the fuzz harnesses with libFuzzer (clang only)" OFF)
set(ACLM_FUZZ_SECONDS 20 CACHE STRING "Seconds each fuzz harness runs under ctest (ACLM_FUZZ)")
if(ACLM_FUZZ AND NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "ACLM_FUZZ=ON needs clang (CC=clang-14 CXX=clang++-14, tests/fuzz/README)")
endif()

set(aclm_fuzz_core ${PROJECT_SOURCE_DIR}/firmware/src/core)
set(aclm_fuzz_config ${PROJECT_SOURCE_DIR}/firmware/src/config)
# The code under test is compiled into the harness (instrumented for coverage under ACLM_FUZZ;
# the static library then supplies only the rest).
set(aclm_fuzz_sources_mit_codec ${PROJECT_SOURCE_DIR}/hal/can/src/mit_codec.cc)
set(aclm_fuzz_sources_can_config ${aclm_fuzz_config}/can_config.cc ${aclm_fuzz_config}/toml_reader.cc
    ${PROJECT_SOURCE_DIR}/hal/can/src/bus_map.cc)
set(aclm_fuzz_sources_scenario_config ${aclm_fuzz_config}/config.cc ${aclm_fuzz_config}/toml_reader.cc
    ${aclm_fuzz_config}/tuning.cc ${aclm_fuzz_config}/scenario_writer.cc)
# The tuning tables fill planning/ and control/ parameter structs (header-only use).
set(aclm_fuzz_libs_scenario_config aclm_hal Eigen3::Eigen)
set(aclm_fuzz_sources_command_validation ${aclm_fuzz_core}/command_validation.cc)
set(aclm_fuzz_sources_can_backend ${PROJECT_SOURCE_DIR}/hal/can/src/can_backend.cc)
set(aclm_fuzz_libs_can_backend aclm_motor_emulator_core)
set(aclm_fuzz_sources_estimator ${PROJECT_SOURCE_DIR}/control/src/estimation/state_estimator.cc
    ${PROJECT_SOURCE_DIR}/control/src/estimation/base_kf.cc ${PROJECT_SOURCE_DIR}/control/src/estimation/contact_detector.cc)
set(aclm_fuzz_libs_estimator aclm_control)
set(aclm_fuzz_sources_mpc_plan_source ${PROJECT_SOURCE_DIR}/firmware/src/plan/mpc_plan_source.cc)
set(aclm_fuzz_libs_mpc_plan_source aclm_firmware)
set(aclm_fuzz_sources_signed_command ${aclm_fuzz_core}/signed_command.cc ${aclm_fuzz_core}/command_auth.cc
    ${aclm_fuzz_core}/command_validation.cc)
set(aclm_fuzz_libs_signed_command aclm_sodium)
# The command thread's handlers (telemetry.cc) with what they call: validation, the signed
# envelope and its authenticator; LCM itself (memq://) and sodium from their libraries.
set(aclm_fuzz_sources_telemetry_handlers ${aclm_fuzz_core}/telemetry.cc ${aclm_fuzz_core}/command_validation.cc
    ${aclm_fuzz_core}/command_auth.cc ${aclm_fuzz_core}/signed_command.cc)
set(aclm_fuzz_libs_telemetry_handlers aclm_sodium aclm_lcm aclm_base Threads::Threads)
set(aclm_fuzz_seeds_telemetry_handlers "")
set(aclm_fuzz_seeds_mit_codec "")
set(aclm_fuzz_seeds_signed_command "")
set(aclm_fuzz_seeds_mpc_plan_source "")
set(aclm_fuzz_seeds_estimator "")
set(aclm_fuzz_seeds_can_backend "")
set(aclm_fuzz_seeds_command_validation "")
set(aclm_fuzz_seeds_can_config ${PROJECT_SOURCE_DIR}/firmware/config/can/b1-z1.toml)
file(GLOB aclm_fuzz_seeds_scenario_config CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/firmware/config/scenarios/*.toml)

# LCM's generated decoders write doubles through int64_t pointers (firmware/CMakeLists.txt):
# the harness that decodes them is compiled without the strict-aliasing assumption.
set_source_files_properties(command_validation_fuzz.cc signed_command_fuzz.cc ${aclm_fuzz_core}/signed_command.cc
                            telemetry_handlers_fuzz.cc ${aclm_fuzz_core}/telemetry.cc
                            PROPERTIES COMPILE_OPTIONS -fno-strict-aliasing)
foreach(name IN ITEMS mit_codec can_config scenario_config command_validation can_backend estimator mpc_plan_source
                     signed_command telemetry_handlers)
  set(target fuzz_${name})
  add_executable(${target} ${name}_fuzz.cc ${aclm_fuzz_sources_${name}})
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/firmware/include
                             ${PROJECT_SOURCE_DIR}/planning/include ${PROJECT_SOURCE_DIR}/control/include)
  target_link_libraries(${target} PRIVATE aclm_hal_can aclm_lcm_types tomlplusplus::tomlplusplus ${aclm_fuzz_libs_${name}}
                        aclm_warnings)
  target_compile_definitions(${target} PRIVATE ACLM_FUZZ_ROBOT_MJCF="${PROJECT_SOURCE_DIR}/sim_hal/models/b1_z1.xml"
                             ACLM_FUZZ_CONFIG_DIR="${PROJECT_SOURCE_DIR}/firmware/config")
  file(GLOB seeds ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}/*)
  if(ACLM_FUZZ)
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
    # A scratch corpus in the build tree, seeded from the repo's (the repo's stays as is).
    set(work ${CMAKE_CURRENT_BINARY_DIR}/corpus_${name})
    add_test(NAME fuzz.${name}
             COMMAND sh -c "mkdir -p '${work}' && exec '$<TARGET_FILE:${target}>' -max_total_time=${ACLM_FUZZ_SECONDS} -timeout=10 '${work}' '${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}'")
    set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT 300)
  else()
    target_sources(${target} PRIVATE replay_main.cc)
    add_test(NAME fuzz.${name}_corpus COMMAND ${target} ${seeds} ${aclm_fuzz_seeds_${name}})
    set_tests_properties(fuzz.${name}_corpus PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION "every property held")
  endif()
endforeach()
