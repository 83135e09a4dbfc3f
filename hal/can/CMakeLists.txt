# aclm_hal_can: the SocketCAN backend of RobotHal — MIT-Cheetah codec, IMU frame layout, bus
# map and load check, transports (SocketCAN raw socket, AF_UNIX seqpacket test pair), the
# backend with its fault ladder. Linux headers only; no MuJoCo, no LCM (its tests are copied
# into the qemu initramfs).
aclm_library(NAME aclm_hal_can DEPS aclm_hal aclm_base)
