#pragma once
// Test helper: the team standing at its formation (the references at t = 0) as the robots
// observe it, and their nominal poses (the plan source tests).
#include "aclm/control/reference.h"
#include "aclm/firmware/plan/plan_source.h"
#include "aclm/planning/team_planner.h"

namespace aclm::firmware::testing {

inline void StandingTeam(const planning::TeamSetup& st, int robots, PlanObservation* obs, control::RobotNominal* nominal) {
  obs->robots = robots;
  planning::PayloadState x0;
  planning::PayloadReferenceAt(st.team, st.reference, *st.terrain, 0.0, &x0);
  for (int i = 0; i < robots; ++i) {
    planning::RobotOcpState x;
    planning::RobotReferenceAt(st.team, i, st.reference, *st.terrain, 0.0, &x);
    ObservedRobot& r = obs->robot[static_cast<std::size_t>(i)];
    const planning::Vec3 hand = planning::HandlePosition(st.team.payload, x0, i);
    for (int a = 0; a < 3; ++a) {
      r.p_WCom[static_cast<std::size_t>(a)] = x(a);
      r.ypr[static_cast<std::size_t>(a)] = x(6 + a);
      r.p_WHand[static_cast<std::size_t>(a)] = hand(a);
      for (int f = 0; f < 4; ++f) {
        r.p_WFoot[static_cast<std::size_t>(f)][static_cast<std::size_t>(a)] = x(12 + 3 * f + a) + (a == 2 ? 0.04 : 0.0);
      }
    }
    nominal[i].p_com = x.head<3>();
    nominal[i].p_hand = hand;
  }
}

}  // namespace aclm::firmware::testing
