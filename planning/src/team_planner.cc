#include "aclm/planning/team_planner.h"

#include "team_mpc_impl.h"

namespace aclm::planning {
namespace {

template <int R>
std::unique_ptr<TeamPlanner> MakeDistributedN(const TeamSetup& s) {
  return s.nodes == 50 ? MakeDistributedPlanner<R, 50>(s) : MakeDistributedPlanner<R, 100>(s);
}

}  // namespace

bool PlannerSizeSupported(SolverKind solver, int robots, int nodes) {
  if (nodes != 50 && nodes != 100) return false;
  if (solver == SolverKind::kCentralized) return nodes == 100 && robots >= 2 && robots <= 4;
  return robots == 1 || robots == 2 || robots == 3 || robots == 4 || robots == 8;
}

std::string PlannerSizesText() {
  return "distributed: N = 50 or 100 nodes, 1, 2, 3, 4 or 8 robots; centralized: N = 100, 2, 3 or 4 robots";
}

std::unique_ptr<TeamPlanner> MakeTeamPlanner(const TeamSetup& setup, std::string* error) {
  if (setup.terrain == nullptr) {
    *error = "no terrain";
    return nullptr;
  }
  if (!(setup.dt > 0.0)) {
    *error = "node spacing dt must be > 0";
    return nullptr;
  }
  const int r = setup.team.robots;
  if (!PlannerSizeSupported(setup.solver, r, setup.nodes)) {
    *error = std::string(ToString(setup.solver)) + " planner for " + std::to_string(r) + " robot(s) and N = " +
             std::to_string(setup.nodes) + " is not compiled (" + PlannerSizesText() + ")";
    return nullptr;
  }
  if (setup.solver == SolverKind::kCentralized) {
    switch (r) {
      case 2: return MakeCentralizedPlanner<2, 100>(setup);
      case 3: return MakeCentralizedPlanner<3, 100>(setup);
      case 4: return MakeCentralizedPlanner<4, 100>(setup);
      default: break;
    }
  }
  switch (r) {
    case 1: return MakeDistributedN<1>(setup);
    case 2: return MakeDistributedN<2>(setup);
    case 3: return MakeDistributedN<3>(setup);
    case 4: return MakeDistributedN<4>(setup);
    case 8: return MakeDistributedN<8>(setup);
    default: break;
  }
  *error = "unsupported team size";
  return nullptr;
}

}  // namespace aclm::planning
