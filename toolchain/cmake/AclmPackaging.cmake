# CPack: a Debian package of the install layout (AclmInstall.cmake), `cpack --config
# build/release/CPackConfig.cmake` or `cmake --build --preset release --target package`
# (docs/deployment.md). Shared-library dependencies come from dpkg-shlibdeps; what the
# binary runs rather than links (ip, python3 for plots, java for lcm-spy) is listed here.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME aclm)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "ACLM maintainers <aclm@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "Distributed MPC and whole-body control for quadruped manipulators carrying a payload")
set(CPACK_PACKAGE_DESCRIPTION
    "The aclm controller (SocketCAN and MuJoCo HALs), its motor-driver emulator, the scene tool,
the configuration tree, LCM type definitions and a Java jar of them for lcm-spy, and the
systemd units that start the controller on a robot computer.")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "iproute2")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS
    "python3, python3-matplotlib, liblcm-bin, liblcm-java, libjchart2d-java, can-utils")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${PROJECT_SOURCE_DIR}/toolchain/packaging/debian/conffiles
    ${PROJECT_SOURCE_DIR}/toolchain/packaging/debian/postinst
    ${PROJECT_SOURCE_DIR}/toolchain/packaging/debian/prerm
    ${PROJECT_SOURCE_DIR}/toolchain/packaging/debian/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
# The arm64 tree (the `arm64` preset): CPack would name the host's architecture; dpkg-shlibdeps
# resolves the arm64 libraries through multiarch (/usr/lib/aarch64-linux-gnu is in ld.so.conf
# once libc6:arm64 is installed) and LCM in the sysroot, whose DEBIAN/shlibs (liblcm1's own,
# toolchain/arm64-sysroot.sh) gives the dependency on liblcm1.
if(CMAKE_SYSTEM_PROCESSOR STREQUAL "aarch64")
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE arm64)
  if(ACLM_ARM64_SYSROOT)
    set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS_PRIVATE_DIRS ${ACLM_ARM64_SYSROOT}/usr/lib/aarch64-linux-gnu)
  endif()
endif()
set(CPACK_OUTPUT_FILE_PREFIX ${PROJECT_BINARY_DIR}/packages)
include(CPack)
