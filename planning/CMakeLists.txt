# aclm_planning: SRB models, OCP, Riccati SQP, ADMM, gait, references, terrain, the
# kinematic simulator. Eigen and aclm_base only (docs/architecture.md).
aclm_library(NAME aclm_planning DEPS Eigen3::Eigen aclm_base)
