#pragma once
// The distributed MPC as the runtime's plan source (docs/firmware.md "Plan source"): from the
// WBC threads' observations — each robot's combined CoM, its velocity, attitude and feet,
// and the payload's pose from the hands through the rigid grasp — one TeamPlanner solve
// (ADMM over the payload and the robots on the mpc-robot-<i> workers), then the plan: every
// robot's SRB state and input per node, its planned contacts, and the hand target = the
// handle of the planned payload pose. Compute() is the mpc thread's RT entry point: no
// allocation, lock or throw.

#include <memory>

#include "aclm/control/reference.h"
#include "aclm/firmware/plan/plan_source.h"
#include "aclm/firmware/plan/remote_robots.h"
#include "aclm/firmware/config/planner_setup.h"

namespace aclm::firmware {

class UdpLink;

struct MpcSourceSettings {
  double foot_radius = 0.04;     // m: the WBC's foot points are sphere centres, the planner's on the ground
  double trot_in_place_s = 1.0;  // the reference leaves the start this long after the first solve
  // The team in several processes (remote_robots.h): the robots whose subproblems run in
  // their own processes (the coordinator tells them each window and takes their slices), and
  // the link the ADMM messages travel over (it must outlive the source). Null: every robot
  // here, the scenario's [link].
  // After every solve the link's degraded-link guard is asked (UdpLink::DegradedRobot).
  RemoteRobots* remote = nullptr;
  UdpLink* link = nullptr;
};

// Start-up: `scene` is moved in (it owns the terrain); `robots` are the nominal poses
// measured before the run (hand orientation at the grasp). Returns nullptr and sets *error
// when the planner cannot be built for this team.
std::unique_ptr<PlanSource> MakeMpcPlanSource(PlannerScene scene, const MpcSourceSettings& settings,
                                              const control::RobotNominal* robots, int count, std::string* error);

}  // namespace aclm::firmware
