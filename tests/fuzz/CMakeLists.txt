# Fuzz harnesses (tests/fuzz/README): one per input surface, each with a property and a seed
# corpus in corpus/<name>/. In every build the harness is linked with replay_main.cc and
# ctest replays the corpus (plus the shipped config files) through it. Configured with clang
# and -DACLM_FUZZ=ON, the harness links libFuzzer instead and ctest fuzzes each for a bounded
# time (ACLM_FUZZ_SECONDS, 30 s each, the four ≤ 2.5 min).
option(ACLM_FUZZ "Link the fuzz harnesses with libFuzzer (clang only)" OFF)
set(ACLM_FUZZ_SECONDS 30 CACHE STRING "Seconds each fuzz harness runs under ctest (ACLM_FUZZ)")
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
set(aclm_fuzz_sources_scenario_config ${aclm_fuzz_config}/config.cc ${aclm_fuzz_config}/toml_reader.cc)
set(aclm_fuzz_sources_command_validation ${aclm_fuzz_core}/command_validation.cc)
set(aclm_fuzz_seeds_mit_codec "")
set(aclm_fuzz_seeds_command_validation "")
set(aclm_fuzz_seeds_can_config ${PROJECT_SOURCE_DIR}/firmware/config/can/b1-z1.toml)
file(GLOB aclm_fuzz_seeds_scenario_config ${PROJECT_SOURCE_DIR}/firmware/config/scenarios/*.toml)

foreach(name IN ITEMS mit_codec can_config scenario_config command_validation)
  set(target fuzz_${name})
  add_executable(${target} ${name}_fuzz.cc ${aclm_fuzz_sources_${name}})
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/firmware/include)
  target_link_libraries(${target} PRIVATE aclm_hal_can aclm_lcm_types tomlplusplus::tomlplusplus aclm_warnings)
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
