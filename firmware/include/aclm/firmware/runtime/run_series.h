#pragma once
// Per-control-period series of a team run on the simulated HAL (team_runtime.h,
// RunOptions::record_series), for `aclm experiment terrains` (docs/results/terrains.md).
// Filled by the runtime's main thread from the rows the RT loops already log (never on an RT
// thread); one entry per control period, in time order. Non-RT: it allocates.

#include <cstdint>
#include <vector>

namespace aclm::firmware {

struct RunSeries {
  std::vector<double> t;                  // s, run time of the period
  // Payload vs its plan at t (the same numbers as RunResult::payload_track_*): position
  // error m, |yaw error| rad. NaN while no plan has arrived or without a payload.
  std::vector<double> track_pos;
  std::vector<double> track_ang;
  // Payload pose (simulator): x, y m and yaw rad. NaN without a payload.
  std::vector<double> payload_x, payload_y, payload_yaw;
  // Smallest margin to a joint limit over the robots in `ready` or `carry`: min over the leg and
  // arm joints (not the gripper, which closes onto its stop by design)
  // of min(q − q_min, q_max − q), rad, with q the HAL reading and the limits the WBC model's
  // (the safety machine faults below −0.1 rad). NaN when no robot is in those modes.
  std::vector<double> joint_margin;
  std::vector<std::int8_t> margin_robot;  // robot of that margin (−1: none)
  std::vector<std::int8_t> margin_joint;  // joint index, hal::kJointNames (−1: none)

  std::size_t size() const { return t.size(); }
  void Reserve(std::size_t n) {
    for (std::vector<double>* v : {&t, &track_pos, &track_ang, &payload_x, &payload_y, &payload_yaw, &joint_margin}) {
      v->reserve(n);
    }
    margin_robot.reserve(n);
    margin_joint.reserve(n);
  }
};

}  // namespace aclm::firmware
