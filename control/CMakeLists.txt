# aclm_control: the whole-body controller (kinematics/dynamics via MuJoCo model functions,
# HQP, tasks, IK, joint commands, state estimation). Sees only hal/'s types.
aclm_library(NAME aclm_control DEPS Eigen3::Eigen aclm_hal mujoco::mujoco)
