# The Eigen-only libraries (aclm_base, aclm_planning) and their unit tests, cross-compiled
# for aarch64 with Debian's g++-aarch64-linux-gnu, then run under qemu-aarch64-static.
# The cross build is a separate CMake tree under <build>/aarch64, configured with
# ACLM_CROSS_SUBSET=ON, and built as part of the normal build.
include(ExternalProject)
set(aclm_cross_dir ${PROJECT_BINARY_DIR}/aarch64)
find_program(ACLM_QEMU_AARCH64 qemu-aarch64-static REQUIRED)
find_program(ACLM_AARCH64_CXX aarch64-linux-gnu-g++ REQUIRED)
ExternalProject_Add(aclm_aarch64
  SOURCE_DIR ${PROJECT_SOURCE_DIR}
  BINARY_DIR ${aclm_cross_dir}
  CMAKE_ARGS -DCMAKE_TOOLCHAIN_FILE=${PROJECT_SOURCE_DIR}/toolchain/aarch64-linux-gnu.cmake
             -DCMAKE_BUILD_TYPE=Release -DACLM_CROSS_SUBSET=ON -DACLM_BUILD_TESTS=ON
  CMAKE_GENERATOR ${CMAKE_GENERATOR}
  BUILD_ALWAYS ON
  INSTALL_COMMAND ""
  USES_TERMINAL_BUILD ON)

foreach(dir IN LISTS aclm_eigen_only_test_dirs)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_test(NAME aarch64.${dir}_tests
             # LD_LIBRARY_PATH: the cross libc before the host's ld.so.cache (which lists the
             # multiarch arm64 libc once install-deps.sh --arm64 ran: toolchain/aarch64-linux-gnu.cmake).
             COMMAND ${ACLM_QEMU_AARCH64} -L /usr/aarch64-linux-gnu -E LD_LIBRARY_PATH=/usr/aarch64-linux-gnu/lib
                     ${aclm_cross_dir}/tests/${dir}/${dir}_tests --gtest_brief=1)
    set_tests_properties(aarch64.${dir}_tests PROPERTIES LABELS aarch64 TIMEOUT 900)
  endif()
endforeach()
