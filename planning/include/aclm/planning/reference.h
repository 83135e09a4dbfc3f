#pragma once
// References from waypoints (payload pose, yaw unwrapped, at the commanded speeds), robot
// CoM poses from formation offsets, nominal feet on the terrain, gravity-sharing forces; and
// the per-node contexts of the robot and payload subproblems built from them, the gait, the
// terrain (normals, foothold regions, adaptive swing apex) and the other side's latest
// trajectory. Setup allocates nothing beyond fixed arrays; Fill* are allocation-free.

#include <array>

#include "aclm/planning/gait.h"
#include "aclm/planning/payload_ocp.h"
#include "aclm/planning/robot_ocp.h"
#include "aclm/planning/terrain.h"

namespace aclm::planning {

struct PayloadPose {
  Vec3 position = Vec3::Zero();  // payload CoM (z is set from the terrain + CoM height)
  double yaw = 0.0;              // unwrapped
};

class WaypointReference {
 public:
  static constexpr int kMaxWaypoints = 16;
  WaypointReference() = default;
  // Waypoints are visited in order from t_start; yaw is unwrapped (consecutive yaws are taken
  // as given, so a path may turn by more than π). Returns false when there are too many.
  bool Set(const PayloadPose* waypoints, int count, double t_start, const ReferenceParams& p);
  // Pose and its rate at time t (holds the last waypoint after the end). The path is the
  // piecewise-linear interpolation at the commanded speeds, traversed with the speed ramps of
  // ReferenceParams::ramp_time at its start and its end (velocity continuous, from rest to rest).
  void Eval(double t, PayloadPose* pose, Vec3* velocity, double* yaw_rate) const;
  // Every waypoint's time moved by dt (a reference prepared at start-up, started later).
  void ShiftTime(double dt) {
    for (int i = 0; i < count_; ++i) t_end_[static_cast<std::size_t>(i)] += dt;
  }
  // Time of arrival at the goal (the last waypoint), ramps included.
  double end_time() const { return t_end_[static_cast<std::size_t>(count_ > 0 ? count_ - 1 : 0)] + ramp_; }
  const PayloadPose& goal() const { return wp_[static_cast<std::size_t>(count_ > 0 ? count_ - 1 : 0)]; }

 private:
  std::array<PayloadPose, kMaxWaypoints> wp_{};
  std::array<double, kMaxWaypoints> t_end_{};  // arrival time at waypoint i at constant speed
  int count_ = 0;
  double ramp_ = 0.0;  // speed ramp at each end [s] (≤ the constant-speed duration)
};

// A reference that waits for a held-up team. With the payload's lag ℓ behind the reference
// along the path's direction, the reference's clock runs at clamp(2 − ℓ/L, 0, 1) between
// updates: on schedule while ℓ ≤ L, slower beyond, stopped from 2L; it starts again as soon
// as the team catches up. Sideways deviation is not lag (a team steering around an obstacle
// is not slowed); a turn in place (no path speed) is never slowed. L = 0: off. Update() moves
// the reference's waypoint times (WaypointReference::ShiftTime); allocation-free.
class ReferenceGovernor {
 public:
  explicit ReferenceGovernor(double lag = 0.0) : lag_(lag) {}
  bool enabled() const { return lag_ > 0.0; }
  double lag() const { return lag_; }
  // At time t with the payload's measured position: delays *ref by the time it must wait
  // since the previous update; returns that delay [s] (0: unchanged).
  double Update(double t, const Vec3& payload_position, WaypointReference* ref);
  double total_delay() const { return total_delay_; }  // s, since construction
  double last_lag() const { return last_lag_; }         // m, at the last update (0 without path speed)

 private:
  double lag_ = 0.0;
  bool have_t_ = false;
  double t_prev_ = 0.0;
  double total_delay_ = 0.0;
  double last_lag_ = 0.0;
};

// Team description for the references.
struct TeamGeometry {
  int robots = 2;
  RobotParams robot{};
  PayloadParams payload{};
  FormationParams formation{};
  // Nominal handle position of robot i in its body frame (for the arm workspace box).
  Vec3 ArmNominal(int i) const;
  // Robot i's nominal CoM relative to the payload CoM, payload frame (x-y offset and the
  // CoM height difference).
  Vec3 RobotOffset(int i) const;
};

// Payload reference state and gravity-sharing input at time t.
void PayloadReferenceAt(const TeamGeometry& team, const WaypointReference& ref, const Terrain& terrain, double t,
                        PayloadState* x_ref);
// Robot i's reference state (feet on the terrain below their nominal positions) at time t.
void RobotReferenceAt(const TeamGeometry& team, int i, const WaypointReference& ref, const Terrain& terrain, double t,
                      RobotOcpState* x_ref);
// Gravity-sharing robot input for a contact mode: stance feet carry the robot's weight
// plus its share of the payload's; the handle pulls the robot down by that share.
void RobotGravityInput(const TeamGeometry& team, ContactMode mode, RobotOcpInput* u_ref);

// Fills ctx[0..n] of robot i for the window starting at t0. payload_x[0..n] is the
// payload's latest trajectory (handle positions and frames come from it).
// x_now (optional): the robot's measured state at t0. A foot whose stance began before t0
// stands where it is measured: its foothold (region, height, normal) is taken there, not at
// the reference. Every other stance phase takes its foothold from the reference foot at the
// phase's touchdown time (one region per phase, never a switch inside it).
void FillRobotContexts(const TeamGeometry& team, int i, const GaitSchedule& gait, const Terrain& terrain,
                       const WaypointReference& ref, bool perceptive, double t0, double dt, int n,
                       const PayloadState* payload_x, RobotNodeContext* ctx, const RobotOcpState* x_now = nullptr);

template <int R>
void FillPayloadContexts(const TeamGeometry& team, const WaypointReference& ref, const Terrain& terrain, double t0,
                         double dt, int n, PayloadNodeContext<R>* ctx) {
  for (int k = 0; k <= n; ++k) {
    PayloadNodeContext<R>& c = ctx[k];
    PayloadReferenceAt(team, ref, terrain, t0 + k * dt, &c.x_ref);
    for (int i = 0; i < R; ++i) {
      c.u_ref.template segment<3>(6 * i) = Vec3(0, 0, team.payload.mass * kGravity / R);
      c.u_ref.template segment<3>(6 * i + 3).setZero();
    }
    // The payload height bounds hold above the ground under the team (the reference's plane),
    // not above a gap's bottom that happens to lie under the payload's centre.
    c.terrain_height = c.x_ref(2) - team.payload.com_height;
  }
}

// Initializes the robot-side constant fields of a model from the team geometry.
void InitRobotModel(const TeamGeometry& team, int i, RobotOcpModel* m);
void InitPayloadModel(const TeamGeometry& team, PayloadOcpModel* m);

}  // namespace aclm::planning
