// Distributed MPC for a team of 3 robot(s), N = 50 and N = 100 (one team size per TU so the
// sizes compile in parallel).
#include "team_mpc_impl.h"

namespace aclm::planning {

template <int R, int N>
std::unique_ptr<TeamPlanner> MakeDistributedPlanner(const TeamSetup& setup) {
  return std::make_unique<TeamMpc<AdmmTeam<R, N>>>(setup, SolverKind::kDistributed);
}
template std::unique_ptr<TeamPlanner> MakeDistributedPlanner<3, 50>(const TeamSetup&);
template std::unique_ptr<TeamPlanner> MakeDistributedPlanner<3, 100>(const TeamSetup&);

}  // namespace aclm::planning
