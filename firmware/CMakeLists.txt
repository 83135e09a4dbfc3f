# firmware/: the `aclm` binary. aclm_firmware holds what tests also need (config, bench
# report, LCM helpers); the commands and main are compiled into the executable itself so
# that their self-registration is never dropped by the linker.

execute_process(COMMAND git -C ${PROJECT_SOURCE_DIR} rev-parse --short=12 HEAD
                OUTPUT_VARIABLE aclm_git_rev OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET RESULT_VARIABLE aclm_git_rc)
if(NOT aclm_git_rc EQUAL 0)
  set(aclm_git_rev "unknown")
endif()

include(${CMAKE_CURRENT_SOURCE_DIR}/lcm/LcmTypes.cmake)

file(GLOB_RECURSE aclm_firmware_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/core/*.cc)
add_library(aclm_firmware STATIC ${aclm_firmware_sources})
target_include_directories(aclm_firmware PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(aclm_firmware
  PUBLIC aclm_planning aclm_control aclm_hal aclm_sim_hal aclm_lcm_types aclm_lcm
         CLI11::CLI11 tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json Eigen3::Eigen
  PRIVATE aclm_warnings)
if(TARGET aclm_hal_can)
  target_link_libraries(aclm_firmware PUBLIC aclm_hal_can)
endif()
target_compile_definitions(aclm_firmware PRIVATE
  ACLM_BUILD_TYPE="${CMAKE_BUILD_TYPE}" ACLM_GIT_REVISION="${aclm_git_rev}")

file(GLOB_RECURSE aclm_command_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/commands/*.cc)
add_executable(aclm src/main.cc ${aclm_command_sources})
target_link_libraries(aclm PRIVATE aclm_firmware aclm_warnings)
set_target_properties(aclm PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

# Configuration files travel next to the binary (the first place the search path looks).
add_custom_target(aclm_config ALL
  COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_CURRENT_SOURCE_DIR}/config
          ${PROJECT_BINARY_DIR}/config
  COMMENT "Copying firmware/config next to the aclm binary")
add_dependencies(aclm aclm_config)
