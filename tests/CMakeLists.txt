# Test tiers (labels): unit (fast), sim (closed loop on MuJoCo), vcan (real kernel CAN under
# qemu), bench (smoke runs of the benches, Release only), aarch64 (cross-built unit tests
# under qemu-aarch64-static), arm64 (the whole project cross-built for Debian arm64, the
# `arm64` preset: tests/arm64/). Each folder mirrors a source folder.
include(AclmTesting)

add_subdirectory(support)

# The whole project cross-built (the `arm64` preset): only the tiers that make sense under
# qemu-aarch64-static, registered by tests/arm64/.
if(ACLM_QEMU_TIER AND NOT ACLM_CROSS_SUBSET)
  set(aclm_arm64_test_dirs base planning hal control estimation sim_hal firmware)
  foreach(dir IN LISTS aclm_arm64_test_dirs)
    add_subdirectory(${dir})
  endforeach()
  add_subdirectory(arm64)
  return()
endif()

# Eigen-only folders: also built by the aarch64 cross subset.
set(aclm_eigen_only_test_dirs base planning)
foreach(dir IN LISTS aclm_eigen_only_test_dirs)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

if(NOT ACLM_CROSS_SUBSET)
  foreach(dir IN ITEMS hal control estimation sim_hal firmware runtime sim vcan bench fuzz packaging)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
      add_subdirectory(${dir})
    endif()
  endforeach()
  if(ACLM_CROSS_AARCH64_TESTS)
    include(${CMAKE_CURRENT_SOURCE_DIR}/aarch64.cmake)
  endif()
endif()
