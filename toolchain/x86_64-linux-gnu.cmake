# Native x86-64 Linux (Debian 12, GCC 12). Generic x86-64-v2 so a binary built on one
# machine runs on every onboard computer of that class; set ACLM_MARCH=native for benches
# on the machine that runs them.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR x86_64)
set(CMAKE_C_COMPILER gcc)
set(CMAKE_CXX_COMPILER g++)
set(ACLM_MARCH "x86-64-v2" CACHE STRING "Value of -march")
set(CMAKE_C_FLAGS_INIT "-march=${ACLM_MARCH}")
set(CMAKE_CXX_FLAGS_INIT "-march=${ACLM_MARCH}")
