# Registration of tests that need real SocketCAN (docs/vcan.md, "Real CAN under qemu").
#
#   aclm_vcan_test(NAME <name> COMMAND <program> [<arg>...]
#                  [FILES <path>...] [TIMEOUT <s>] [GROUP <group>]
#                  [WORKING_DIRECTORY <dir>] [ENV <KEY=VALUE>...] [ALLOW_SKIP])
#     One command: ctest entry vcan.<name>. Absolute paths of regular files among the
#     arguments are copied into the VM automatically; FILES adds more (files or whole
#     directories, e.g. a config folder, or $<TARGET_FILE:...> of a helper binary).
#
#   aclm_vcan_gtest(TARGET <gtest target> [NAME <name>] [ARGS <arg>...]
#                   [FILES <path>...] [TIMEOUT <s per case>] [GROUP <group>] [ENV ...]
#                   [ALLOW_SKIP])
#     Every case of a GoogleTest binary: ctest entries vcan.<name>.<Suite>.<Case> (cases are
#     listed with --gtest_list_tests at ctest time; each runs as its own process). A case
#     that GTEST_SKIPs is a failure here (AF_CAN, vcan and can-utils exist inside the
#     harness) unless ALLOW_SKIP is given.
#
#   aclm_vcan_finalize()   (once, after the last registration)
#
# Each GROUP (default "vcan") is one boot: the ctest entry vcan.boot.<group> runs all of
# the group's tests in one VM (or natively on a host with vcan) and is the set-up fixture
# of the group's entries, which print their own test's output and verdict. Give a slow
# test its own group to let `ctest -j` run it in a second VM.
#
# Paths, generator expressions included, are resolved at generate time (file(GENERATE)).

set(ACLM_VCAN_HARNESS ${CMAKE_CURRENT_LIST_DIR}/vcan_harness.py)
set(ACLM_VCAN_IFACES 8 CACHE STRING "vcan interfaces (vcan0..vcanN-1) created for the vcan tests")
set(ACLM_VCAN_DEFAULT_TIMEOUT 120 CACHE STRING "default per-test timeout (s) of the vcan tests")

function(_aclm_vcan_json_string out value)
  string(REPLACE "\\" "\\\\" value "${value}")
  string(REPLACE "\"" "\\\"" value "${value}")
  set(${out} "\"${value}\"" PARENT_SCOPE)
endfunction()

function(_aclm_vcan_json_array out)
  set(items "")
  foreach(v IN LISTS ARGN)
    _aclm_vcan_json_string(s "${v}")
    list(APPEND items "${s}")
  endforeach()
  list(JOIN items ", " joined)
  set(${out} "[${joined}]" PARENT_SCOPE)
endfunction()

function(_aclm_vcan_json_env out)
  set(items "")
  foreach(kv IN LISTS ARGN)
    string(FIND "${kv}" "=" eq)
    if(eq LESS 1)
      message(FATAL_ERROR "vcan test ENV entry '${kv}' is not KEY=VALUE")
    endif()
    string(SUBSTRING "${kv}" 0 ${eq} key)
    math(EXPR start "${eq} + 1")
    string(SUBSTRING "${kv}" ${start} -1 value)
    _aclm_vcan_json_string(k "${key}")
    _aclm_vcan_json_string(v "${value}")
    list(APPEND items "${k}: ${v}")
  endforeach()
  list(JOIN items ", " joined)
  set(${out} "{${joined}}" PARENT_SCOPE)
endfunction()

function(_aclm_vcan_add group name kind argv files timeout cwd env allow_skip)
  if(NOT group)
    set(group vcan)
  endif()
  if(NOT group MATCHES "^[A-Za-z0-9_-]+$")
    message(FATAL_ERROR "vcan test group '${group}': letters, digits, '_' and '-' only")
  endif()
  if(NOT timeout)
    set(timeout ${ACLM_VCAN_DEFAULT_TIMEOUT})
  endif()
  if(NOT cwd)
    set(cwd ${CMAKE_CURRENT_BINARY_DIR})
  endif()
  get_property(names GLOBAL PROPERTY ACLM_VCAN_NAMES)
  if(name IN_LIST names)
    message(FATAL_ERROR "vcan test '${name}' registered twice")
  endif()
  set_property(GLOBAL APPEND PROPERTY ACLM_VCAN_NAMES ${name})
  _aclm_vcan_json_string(j_name "${name}")
  _aclm_vcan_json_string(j_kind "${kind}")
  _aclm_vcan_json_array(j_argv ${argv})
  _aclm_vcan_json_array(j_files ${files})
  _aclm_vcan_json_string(j_cwd "${cwd}")
  _aclm_vcan_json_env(j_env ${env})
  if(allow_skip)
    set(j_skip true)
  else()
    set(j_skip false)
  endif()
  set(entry "{\"name\": ${j_name}, \"kind\": ${j_kind}, \"argv\": ${j_argv}, \"files\": ${j_files}, \"timeout\": ${timeout}, \"cwd\": ${j_cwd}, \"env\": ${j_env}, \"allow_skip\": ${j_skip}}")
  get_property(groups GLOBAL PROPERTY ACLM_VCAN_GROUPS)
  if(NOT group IN_LIST groups)
    set_property(GLOBAL APPEND PROPERTY ACLM_VCAN_GROUPS ${group})
  endif()
  # Entries contain no ';' (JSON of paths and words), so a CMake list holds them.
  set_property(GLOBAL APPEND PROPERTY ACLM_VCAN_PLAN_${group} "${entry}")
endfunction()

function(aclm_vcan_test)
  cmake_parse_arguments(ARG "ALLOW_SKIP" "NAME;TIMEOUT;GROUP;WORKING_DIRECTORY" "COMMAND;FILES;ENV" ${ARGN})
  if(NOT ARG_NAME OR NOT ARG_COMMAND)
    message(FATAL_ERROR "aclm_vcan_test needs NAME and COMMAND")
  endif()
  _aclm_vcan_add("${ARG_GROUP}" "${ARG_NAME}" command "${ARG_COMMAND}" "${ARG_FILES}"
                 "${ARG_TIMEOUT}" "${ARG_WORKING_DIRECTORY}" "${ARG_ENV}" "${ARG_ALLOW_SKIP}")
endfunction()

function(aclm_vcan_gtest)
  cmake_parse_arguments(ARG "ALLOW_SKIP" "TARGET;NAME;TIMEOUT;GROUP;WORKING_DIRECTORY" "ARGS;FILES;ENV" ${ARGN})
  if(NOT ARG_TARGET)
    message(FATAL_ERROR "aclm_vcan_gtest needs TARGET")
  endif()
  if(NOT ARG_NAME)
    set(ARG_NAME ${ARG_TARGET})
  endif()
  _aclm_vcan_add("${ARG_GROUP}" "${ARG_NAME}" gtest "$<TARGET_FILE:${ARG_TARGET}>;${ARG_ARGS}"
                 "${ARG_FILES}" "${ARG_TIMEOUT}" "${ARG_WORKING_DIRECTORY}" "${ARG_ENV}"
                 "${ARG_ALLOW_SKIP}")
endfunction()

# Writes one plan per group and hooks the ctest entries in: at ctest time, CTestTestfile
# includes plans/<group>_include.cmake, which asks the harness to list the tests (gtest
# cases included) and write their add_test() lines.
function(aclm_vcan_finalize)
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  get_property(groups GLOBAL PROPERTY ACLM_VCAN_GROUPS)
  _aclm_vcan_json_env(j_env "ACLM_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
                            "ACLM_BINARY_DIR=${PROJECT_BINARY_DIR}")
  foreach(group IN LISTS groups)
    get_property(entries GLOBAL PROPERTY ACLM_VCAN_PLAN_${group})
    list(JOIN entries ",\n  " body)
    set(plan ${CMAKE_CURRENT_BINARY_DIR}/plans/${group}.json)
    file(GENERATE OUTPUT ${plan} CONTENT
      "{\"group\": \"${group}\", \"ifaces\": ${ACLM_VCAN_IFACES}, \"env\": ${j_env},\n \"tests\": [\n  ${body}\n]}\n")
    set(listed ${CMAKE_CURRENT_BINARY_DIR}/plans/${group}_tests.cmake)
    set(include_file ${CMAKE_CURRENT_BINARY_DIR}/plans/${group}_include.cmake)
    file(WRITE ${include_file}
"# Generated by tests/vcan/AclmVcan.cmake: the vcan tests of group '${group}'.
execute_process(
  COMMAND [==[${Python3_EXECUTABLE}]==] [==[${ACLM_VCAN_HARNESS}]==] ctest-include
          --plan [==[${plan}]==] --out [==[${listed}]==]
  RESULT_VARIABLE rc ERROR_VARIABLE err)
if(rc EQUAL 0)
  include([==[${listed}]==])
else()
  message(WARNING \"vcan tests of group ${group} could not be listed: \${err}\")
  add_test(vcan.${group}.list_error [==[${CMAKE_COMMAND}]==] -E false)
  set_tests_properties(vcan.${group}.list_error PROPERTIES LABELS vcan)
endif()
")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${include_file})
  endforeach()
endfunction()
