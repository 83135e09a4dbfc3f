// Every team size and horizon the product uses must compile (R = 4: nx = 108, nu = 72):
// explicit instantiations of the centralized workspace (a separate file: they are the
// slowest part of planning_tests to compile).
#include "aclm/planning/centralized.h"

namespace aclm::planning {
template class CentralTeam<2, 100>;
template class CentralTeam<3, 100>;
template class CentralTeam<4, 100>;
template class CentralTeam<2, 50>;
template class CentralTeam<3, 50>;
template class CentralTeam<4, 50>;
}  // namespace aclm::planning
