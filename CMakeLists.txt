cmake_minimum_required(VERSION 3.25)
project(aclm VERSION 0.1.0 LANGUAGES C CXX)

# ACLM: ADMM-based distributed MPC for collaborative loco-manipulation.
# Layout and dependency direction: docs/architecture.md.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# ACLM_CROSS_SUBSET: build only the Eigen-only libraries and their unit tests
# (used for the aarch64 cross build that runs under qemu-aarch64-static).
option(ACLM_CROSS_SUBSET "Build only the Eigen-only libraries and their tests" OFF)
option(ACLM_BUILD_TESTS "Build the test suite" ON)
option(ACLM_CROSS_AARCH64_TESTS "Cross-build the Eigen-only tests for aarch64 and run them under qemu" ON)
# ACLM_QEMU_TIER: a whole cross build (the `arm64` preset) whose tests run under
# CMAKE_CROSSCOMPILING_EMULATOR: only the tier of tests/arm64/ is registered.
option(ACLM_QEMU_TIER "Register only the tests that make sense under the cross emulator (tests/arm64)" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/toolchain/cmake)
include(AclmFlags)
include(AclmDependencies)
include(AclmLibrary)

enable_testing()

# Folders, bottom of the dependency graph first.
add_subdirectory(hal)
add_subdirectory(planning)
if(NOT ACLM_CROSS_SUBSET)
  add_subdirectory(control)
  add_subdirectory(sim_hal)
  add_subdirectory(firmware)
  include(AclmInstall)    # cmake --install: FHS layout (docs/deployment.md)
  include(AclmPackaging)  # cpack: the .deb
endif()
if(ACLM_BUILD_TESTS)
  add_subdirectory(tests)
endif()
