# Cross build of the whole project for Debian arm64 (the `arm64` preset): Debian's
# g++-aarch64-linux-gnu against Debian's own arm64 libraries, installed beside the amd64 ones
# by multiarch (`toolchain/install-deps.sh --arm64`: libmujoco-dev:arm64, libsodium-dev:arm64,
# ... in /usr/lib/aarch64-linux-gnu), and LCM from the sysroot folder that
# toolchain/arm64-sysroot.sh unpacks (liblcm-dev:arm64 cannot be co-installed).
# Architecture-independent headers (Eigen, CLI11, nlohmann-json, toml++) and the build-time
# programs (lcm-gen, javac, python3) are the host's.
# The Eigen-only subset inside the release build keeps toolchain/aarch64-linux-gnu.cmake.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
# Search <prefix>/lib/aarch64-linux-gnu, never the host's x86_64-linux-gnu.
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)
set(ACLM_MARCH "armv8-a" CACHE STRING "Value of -march")
set(CMAKE_C_FLAGS_INIT "-march=${ACLM_MARCH}")
set(CMAKE_CXX_FLAGS_INIT "-march=${ACLM_MARCH}")

# LCM's sysroot: <source>/build/arm64/sysroot unless ACLM_ARM64_SYSROOT says otherwise (the
# same default as toolchain/arm64-sysroot.sh). Searched before /usr, so its lcm/ headers and
# liblcm.so win over the amd64 liblcm-dev's headers in /usr/include.
if(NOT ACLM_ARM64_SYSROOT)
  if(DEFINED ENV{ACLM_ARM64_SYSROOT})
    set(ACLM_ARM64_SYSROOT "$ENV{ACLM_ARM64_SYSROOT}")
  else()
    get_filename_component(ACLM_ARM64_SYSROOT "${CMAKE_CURRENT_LIST_DIR}/../build/arm64/sysroot" ABSOLUTE)
  endif()
endif()
set(ACLM_ARM64_SYSROOT "${ACLM_ARM64_SYSROOT}" CACHE PATH "Folder holding Debian's arm64 LCM (toolchain/arm64-sysroot.sh)")
if(NOT EXISTS "${ACLM_ARM64_SYSROOT}/usr/include/lcm/lcm-cpp.hpp")
  message(FATAL_ERROR "arm64: no LCM in ${ACLM_ARM64_SYSROOT} (ACLM_ARM64_SYSROOT): run "
                      "toolchain/arm64-sysroot.sh (or toolchain/install-deps.sh --arm64, as root, "
                      "for the arm64 libraries too)")
endif()
list(PREPEND CMAKE_SYSTEM_PREFIX_PATH "${ACLM_ARM64_SYSROOT}/usr")
# try_compile projects read this file again: pass the sysroot on.
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES ACLM_ARM64_SYSROOT)

# pkg-config (Ipopt for the oracle test) must not hand out the host's amd64 .pc files.
set(ENV{PKG_CONFIG_LIBDIR}
    "${ACLM_ARM64_SYSROOT}/usr/lib/aarch64-linux-gnu/pkgconfig:/usr/lib/aarch64-linux-gnu/pkgconfig:/usr/share/pkgconfig")

# Test binaries run under user-mode qemu. libc6:arm64 (multiarch) provides
# /lib/ld-linux-aarch64.so.1, so no -L prefix is needed: a binary loads exactly the arm64
# libraries that the package's Depends name. liblcm.so.1 is found through the build tree's
# RUNPATH (the sysroot's folder).
set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64-static)
