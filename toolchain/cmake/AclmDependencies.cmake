# Every dependency is a Debian 12 package (toolchain/install-deps.sh installs them).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)

if(NOT ACLM_CROSS_SUBSET)
  find_package(mujoco 2.2.2 REQUIRED)
  find_package(CLI11 REQUIRED)
  find_package(tomlplusplus REQUIRED)
  find_package(nlohmann_json 3.11 REQUIRED)

  # LCM 1.3 ships no CMake config and its pkg-config file needs glib: find it directly.
  find_path(LCM_INCLUDE_DIR lcm/lcm-cpp.hpp REQUIRED)
  find_library(LCM_LIBRARY lcm REQUIRED)
  find_program(LCM_GEN lcm-gen REQUIRED)
  add_library(aclm_lcm INTERFACE)
  target_include_directories(aclm_lcm SYSTEM INTERFACE ${LCM_INCLUDE_DIR})
  target_link_libraries(aclm_lcm INTERFACE ${LCM_LIBRARY})

  # libsodium (libsodium-dev): crypto_auth of operator commands (command_auth.h).
  find_path(SODIUM_INCLUDE_DIR sodium.h REQUIRED)
  find_library(SODIUM_LIBRARY sodium REQUIRED)
  add_library(aclm_sodium INTERFACE)
  target_include_directories(aclm_sodium SYSTEM INTERFACE ${SODIUM_INCLUDE_DIR})
  target_link_libraries(aclm_sodium INTERFACE ${SODIUM_LIBRARY})
endif()

if(ACLM_BUILD_TESTS)
  if(ACLM_CROSS_SUBSET)
    # No aarch64 libgtest in Debian's amd64 world: build GoogleTest from the sources that
    # libgtest-dev ships.
    set(INSTALL_GTEST OFF CACHE BOOL "" FORCE)
    set(BUILD_GMOCK OFF CACHE BOOL "" FORCE)
    add_subdirectory(/usr/src/googletest ${CMAKE_BINARY_DIR}/googletest EXCLUDE_FROM_ALL)
    # (googletest's own CMake defines the GTest:: aliases.)
  else()
    find_package(GTest REQUIRED)
    find_package(benchmark REQUIRED)
    find_package(PkgConfig REQUIRED)
    pkg_check_modules(IPOPT IMPORTED_TARGET ipopt)
  endif()
  include(GoogleTest)
endif()
