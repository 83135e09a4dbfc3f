# firmware/: the `aclm` binary. Libraries aclm_firmware_core and aclm_firmware hold what
# tests also need; the commands and main are compiled into the executable itself so that
# their self-registration is never dropped by the linker.

# The git revision the bench JSON's meta names, read at build time into one generated file
# (toolchain/cmake/AclmGitRevision.cmake): always the revision built, and a commit recompiles
# only that file.
set(aclm_git_revision_cc ${CMAKE_CURRENT_BINARY_DIR}/generated/git_revision.cc)
add_custom_target(aclm_git_revision
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${aclm_git_revision_cc}
          -P ${PROJECT_SOURCE_DIR}/toolchain/cmake/AclmGitRevision.cmake
  BYPRODUCTS ${aclm_git_revision_cc}
  COMMENT "git revision" VERBATIM)

include(${CMAKE_CURRENT_SOURCE_DIR}/lcm/LcmTypes.cmake)

# aclm_config (src/config/): the file-backed configuration — the TOML reader, robot, payload,
# terrain and scenario files, CAN configs, terrain geometry — with no MuJoCo, LCM or solver:
# what the motor-driver emulator, the config tests and aclm_firmware_core link (never its
# files by path). The planner and scene set-up (src/config/*_setup.cc) need planning/ and
# sim_hal/ and are part of aclm_firmware.
# The tuning tables (src/config/tuning.cc) fill the planner's and the WBC's parameter
# structs, which are header-only: aclm_config sees planning/ and control/ headers (and
# Eigen) but links neither library, so it stays quick to build and the emulator links no solver.
add_library(aclm_config STATIC src/config/toml_reader.cc src/config/config.cc src/config/can_config.cc
                               src/config/terrain_geometry.cc src/config/tuning.cc src/config/scenario_writer.cc)
target_include_directories(aclm_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                           ${PROJECT_SOURCE_DIR}/planning/include ${PROJECT_SOURCE_DIR}/control/include)
target_link_libraries(aclm_config PUBLIC aclm_hal_can aclm_hal aclm_base Eigen3::Eigen tomlplusplus::tomlplusplus
                      PRIVATE aclm_warnings)
# GCC 12 for aarch64 (the `arm64` preset), -O3: -Wnull-dereference inside std::string's
# destructor (basic_string.h _M_is_local), inlined from std::vector<ObstacleConfig>'s copy
# assignment in ExpandTerrain. The x86-64 build of the same file does not report it; nothing
# of ours is dereferenced there.
if(CMAKE_SYSTEM_PROCESSOR STREQUAL "aarch64" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND
   CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  set_source_files_properties(src/config/terrain_geometry.cc PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
endif()

# aclm_firmware_core (src/core/): bench report, safety state machine, command
# validation — what unit tests need, without the solver, WBC or
# simulator libraries, so its tests build fast and alone.
file(GLOB_RECURSE aclm_firmware_core_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/core/*.cc)
add_library(aclm_firmware_core STATIC ${aclm_firmware_core_sources} ${aclm_git_revision_cc})
add_dependencies(aclm_firmware_core aclm_git_revision)
target_include_directories(aclm_firmware_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(aclm_firmware_core
  PUBLIC aclm_config aclm_hal aclm_lcm_types aclm_lcm CLI11::CLI11 tomlplusplus::tomlplusplus
         nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE aclm_sodium aclm_warnings)
if(TARGET aclm_hal_can)
  target_link_libraries(aclm_firmware_core PUBLIC aclm_hal_can)
endif()
# LCM 1.4's generated decoders write doubles through int64_t pointers (lcm_coretypes.h,
# __double_decode_array): undefined under strict aliasing, and GCC -O2 really does read back
# the zero a value-initialised message held before decode (seen: a decoded signed goal with
# position 0, 0, 0). The files that decode LCM messages are compiled without that assumption.
set_source_files_properties(src/core/signed_command.cc src/core/telemetry.cc src/core/fault_listener.cc
                            src/plan/network_link.cc
                            PROPERTIES COMPILE_OPTIONS -fno-strict-aliasing)
set_property(SOURCE src/core/bench_report.cc APPEND PROPERTY COMPILE_DEFINITIONS
  ACLM_BUILD_TYPE="${CMAKE_BUILD_TYPE}" ACLM_MARCH="${ACLM_MARCH}")

# aclm_firmware (src/runtime/, src/plan/, src/experiment/): the integration — the runtime's
# parts (RT loops, plan hand-off, telemetry, estimator wiring; docs/runtime.md), the plan
# sources and plan runs, the physics experiments — on top of every library.
file(GLOB_RECURSE aclm_firmware_app_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/plan/*.cc
     ${CMAKE_CURRENT_SOURCE_DIR}/src/experiment/*.cc ${CMAKE_CURRENT_SOURCE_DIR}/src/runtime/*.cc
     ${CMAKE_CURRENT_SOURCE_DIR}/src/config/*_setup.cc)
if(aclm_firmware_app_sources)
  add_library(aclm_firmware STATIC ${aclm_firmware_app_sources})
  set(aclm_firmware_scope PUBLIC)
else()
  add_library(aclm_firmware INTERFACE)
  set(aclm_firmware_scope INTERFACE)
endif()
target_link_libraries(aclm_firmware ${aclm_firmware_scope}
  aclm_firmware_core aclm_planning aclm_control aclm_sim_hal Eigen3::Eigen)
if(aclm_firmware_app_sources)
  target_link_libraries(aclm_firmware PRIVATE aclm_warnings)
endif()

# src/cli/: main, the command registry and one file per command; src/bench/: the bench and
# profiler commands (docs/runtime.md "Source layout").
file(GLOB aclm_command_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/cli/*.cc
     ${CMAKE_CURRENT_SOURCE_DIR}/src/bench/*.cc)
# A command file still in the old src/commands/ (a branch from before the move) is built
# too, never silently dropped, and named so that it can be moved.
file(GLOB aclm_legacy_command_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/commands/*.cc)
if(aclm_legacy_command_sources)
  message(WARNING "firmware/src/commands/ is gone (commands live in src/cli/ and src/bench/); "
                  "still built from there: ${aclm_legacy_command_sources}")
endif()
# Commands register in static-initialisation order, which follows the link order: sorted by
# file name across the folders, `aclm --help` lists them as before the move (bench, doctor,
# experiment, plan, profile, run).
set(aclm_keyed_sources "")
foreach(f IN LISTS aclm_command_sources aclm_legacy_command_sources)
  get_filename_component(n ${f} NAME)
  list(APPEND aclm_keyed_sources "${n}|${f}")
endforeach()
list(SORT aclm_keyed_sources)
list(TRANSFORM aclm_keyed_sources REPLACE "^[^|]*\\|" "")
add_executable(aclm ${aclm_keyed_sources})
# GCC 12 false positive: -Wnull-dereference inside CLI11's CLI::detail::split
# (/usr/include/CLI/StringTools.hpp → std::string's destructor in vector::_M_realloc_insert),
# reported only in this translation unit's inlining context. Nothing of ours is involved.
set_source_files_properties(src/bench/bench_sqp.cc PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
target_link_libraries(aclm PRIVATE aclm_firmware aclm_warnings)
# Benches count allocations per timed call with the test suite's allocation guard
# (tests/support, defined whenever tests are built; without it the rows carry no count).
if(ACLM_BUILD_TESTS)
  target_link_libraries(aclm PRIVATE aclm_alloc_counter)
endif()
set_target_properties(aclm PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

# Configuration files travel next to the binary (the first place the search path looks).
add_custom_target(aclm_config_files ALL
  COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_CURRENT_SOURCE_DIR}/config
          ${PROJECT_BINARY_DIR}/config
  COMMENT "Copying firmware/config next to the aclm binary")
add_dependencies(aclm aclm_config_files)

# The plot scripts travel next to the binary too (aclm run --plot, aclm experiment terrains / obstacles /
# robustness / ablation, aclm blackbox --plot; firmware/src/experiment/tool_script.cc finds them there).
# One list for the build tree (here) and the install (toolchain/cmake/AclmInstall.cmake).
set(ACLM_TOOL_SCRIPTS firmware_run_plot.py terrains_plot.py obstacles_plot.py robustness_plot.py ablation_plot.py
    blackbox_plot.py CACHE INTERNAL "plot scripts aclm runs (tool_script.cc)")
set(aclm_tool_copies)
foreach(script IN LISTS ACLM_TOOL_SCRIPTS)
  list(APPEND aclm_tool_copies COMMAND ${CMAKE_COMMAND} -E copy ${PROJECT_SOURCE_DIR}/docs/results/${script}
       ${PROJECT_BINARY_DIR}/tools/${script})
endforeach()
add_custom_target(aclm_tools ALL
  COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/tools
  ${aclm_tool_copies}
  COMMENT "Copying the plot scripts next to the aclm binary")
add_dependencies(aclm aclm_tools)

# Robot models travel next to the binary too (models/<file>, looked up by the robot config's
# `mjcf`).
add_custom_target(aclm_models ALL
  COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/models
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${PROJECT_SOURCE_DIR}/sim_hal/models/b1_z1.xml
          ${PROJECT_BINARY_DIR}/models/b1_z1.xml
  COMMENT "Copying robot models next to the aclm binary")
add_dependencies(aclm aclm_models)

# `aclm bench can` runs the motor-driver emulator core against the CAN backend (SocketCAN issue).
if(TARGET aclm_motor_emulator_core)
  target_link_libraries(aclm PRIVATE aclm_motor_emulator_core)
endif()
