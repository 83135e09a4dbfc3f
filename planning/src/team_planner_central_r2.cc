// The centralized baseline for a team of 2 robots at N = 100 (one team size per TU: the
// stacked dense workspace is the slowest code in the project to compile).
#include "aclm/planning/centralized.h"
#include "team_mpc_impl.h"

namespace aclm::planning {

template <int R, int N>
std::unique_ptr<TeamPlanner> MakeCentralizedPlanner(const TeamSetup& setup) {
  return std::make_unique<TeamMpc<CentralTeam<R, N>>>(setup, SolverKind::kCentralized);
}
template std::unique_ptr<TeamPlanner> MakeCentralizedPlanner<2, 100>(const TeamSetup&);

}  // namespace aclm::planning
