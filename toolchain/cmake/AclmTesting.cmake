# aclm_gtest(NAME <binary> SOURCES <files...> [LIBS <targets...>] [LABELS <labels...>]
#            [TIMEOUT <s>])
# One GoogleTest binary; every TEST becomes its own ctest entry "<binary>.<Suite>.<Test>".
# Every test binary links the allocation guard (it replaces malloc for the whole binary).
function(aclm_gtest)
  cmake_parse_arguments(ARG "" "NAME;TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LIBS} aclm_alloc_guard GTest::gtest_main aclm_warnings)
  if(ACLM_QEMU_TIER AND NOT ACLM_CROSS_SUBSET)
    # The arm64 tree runs whole binaries under qemu, the ones tests/arm64/ chooses.
    return()
  endif()
  gtest_discover_tests(${ARG_NAME}
    TEST_PREFIX "${ARG_NAME}."
    DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT ${ARG_TIMEOUT}
               ENVIRONMENT "ACLM_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endfunction()

# True in builds whose timing numbers mean something (bench smoke tests register only here).
if(CMAKE_BUILD_TYPE STREQUAL "Release")
  set(ACLM_RELEASE_BUILD TRUE)
else()
  set(ACLM_RELEASE_BUILD FALSE)
endif()
