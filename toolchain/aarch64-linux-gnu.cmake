# Cross build for aarch64 onboard computers (Debian's g++-aarch64-linux-gnu).
# Binaries run here under qemu-aarch64-static -L /usr/aarch64-linux-gnu.
# armv8-a (NEON is part of the base ISA) so one binary runs on every Jetson-class board;
# set ACLM_MARCH (e.g. armv8.2-a) for a specific one.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(ACLM_MARCH "armv8-a" CACHE STRING "Value of -march")
set(CMAKE_C_FLAGS_INIT "-march=${ACLM_MARCH}")
set(CMAKE_CXX_FLAGS_INIT "-march=${ACLM_MARCH}")
set(CMAKE_FIND_ROOT_PATH /usr/aarch64-linux-gnu)
# Eigen is header-only and architecture independent: take the host's headers.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)
# LD_LIBRARY_PATH: the cross libraries before the host's /etc/ld.so.cache, which qemu's -L
# falls back to. Once Debian's multiarch arm64 libc is installed (install-deps.sh --arm64) that
# cache lists /usr/lib/aarch64-linux-gnu, the cross loader then loaded the multiarch libc.so.6
# (2.36-9+deb12u15 under the 2.36-8cross1 loader) and the death tests' fork hung (seen:
# aarch64.base_tests timed out at 900 s; with this it passes 41/41 in 1.4 s).
set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64-static;-L;/usr/aarch64-linux-gnu;-E;LD_LIBRARY_PATH=/usr/aarch64-linux-gnu/lib)
