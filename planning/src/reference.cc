#include "aclm/planning/reference.h"

#include <algorithm>
#include <cmath>

namespace aclm::planning {

bool WaypointReference::Set(const PayloadPose* waypoints, int count, double t_start, const ReferenceParams& p) {
  if (count < 1 || count > kMaxWaypoints) return false;
  count_ = count;
  double t = t_start;
  for (int i = 0; i < count; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    wp_[ui] = waypoints[i];
    if (i > 0) {
      const PayloadPose& a = wp_[ui - 1];
      const double dist = (wp_[ui].position - a.position).head<2>().norm();
      const double dyaw = std::abs(wp_[ui].yaw - a.yaw);
      t += std::max({dist / p.linear_speed, dyaw / p.angular_speed, 1e-6});
    }
    t_end_[ui] = t;
  }
  ramp_ = count > 1 ? std::clamp(p.ramp_time, 0.0, t - t_start) : 0.0;
  return true;
}

namespace {

// Piecewise-linear interpolation of the waypoints at their arrival times.
template <class Poses, class Times>
void EvalLinear(const Poses& wp, const Times& t_end, int count, double t, PayloadPose* pose, Vec3* velocity,
                double* yaw_rate) {
  *velocity = Vec3::Zero();
  *yaw_rate = 0.0;
  if (count == 0) {
    *pose = PayloadPose{};
    return;
  }
  if (t <= t_end[0] || count == 1) {
    *pose = wp[0];
    if (t > t_end[0]) *pose = wp[static_cast<std::size_t>(count - 1)];
    return;
  }
  for (int i = 1; i < count; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    if (t <= t_end[ui]) {
      const double T = t_end[ui] - t_end[ui - 1];
      const double s = (t - t_end[ui - 1]) / T;
      pose->position = wp[ui - 1].position + s * (wp[ui].position - wp[ui - 1].position);
      pose->yaw = wp[ui - 1].yaw + s * (wp[ui].yaw - wp[ui - 1].yaw);
      *velocity = (wp[ui].position - wp[ui - 1].position) / T;
      velocity->z() = 0.0;
      *yaw_rate = (wp[ui].yaw - wp[ui - 1].yaw) / T;
      return;
    }
  }
  *pose = wp[static_cast<std::size_t>(count - 1)];
}

}  // namespace

void WaypointReference::Eval(double t, PayloadPose* pose, Vec3* velocity, double* yaw_rate) const {
  if (ramp_ <= 0.0) {
    EvalLinear(wp_, t_end_, count_, t, pose, velocity, yaw_rate);
    return;
  }
  // Time warp u -> τ(u) of the constant-speed schedule: dτ/du rises linearly from 0 to 1 over
  // the first ramp_, stays 1, and falls linearly to 0 over the last ramp_ of the D = T + ramp_
  // seconds (T the constant-speed duration). τ is C¹, so the velocity is continuous.
  const double t0 = t_end_[0];
  const double T = t_end_[static_cast<std::size_t>(count_ - 1)] - t0;
  const double tr = ramp_;
  const double D = T + tr;
  const double u = t - t0;
  double tau = T;
  double rate = 0.0;
  if (u <= 0.0) {
    tau = 0.0;
  } else if (u < tr) {
    tau = u * u / (2.0 * tr);
    rate = u / tr;
  } else if (u < D - tr) {
    tau = u - tr / 2.0;
    rate = 1.0;
  } else if (u < D) {
    tau = T - (D - u) * (D - u) / (2.0 * tr);
    rate = (D - u) / tr;
  }
  EvalLinear(wp_, t_end_, count_, t0 + tau, pose, velocity, yaw_rate);
  *velocity *= rate;
  *yaw_rate *= rate;
}

double ReferenceGovernor::Update(double t, const Vec3& payload_position, WaypointReference* ref) {
  if (!(lag_ > 0.0)) return 0.0;
  double delay = 0.0;
  if (have_t_ && t > t_prev_) {
    PayloadPose pose;
    Vec3 vel;
    double yaw_rate = 0.0;
    ref->Eval(t, &pose, &vel, &yaw_rate);
    const double speed = vel.head<2>().norm();
    last_lag_ = 0.0;
    if (speed > 1e-6) {
      last_lag_ = (pose.position - payload_position).head<2>().dot(vel.head<2>()) / speed;
      const double rate = std::clamp(2.0 - last_lag_ / lag_, 0.0, 1.0);
      delay = (t - t_prev_) * (1.0 - rate);
      if (delay > 0.0) {
        ref->ShiftTime(delay);
        total_delay_ += delay;
      }
    }
  }
  t_prev_ = t;
  have_t_ = true;
  return delay;
}

Vec3 TeamGeometry::RobotOffset(int i) const {
  const Vec3 o = formation.robot_offset_P[static_cast<std::size_t>(i)];
  return Vec3(o.x(), o.y(), robot.com_height - payload.com_height);
}

Vec3 TeamGeometry::ArmNominal(int i) const {
  const Vec3 rel = payload.handle_B[static_cast<std::size_t>(i)] - RobotOffset(i);
  return RotZ(formation.robot_yaw_P[static_cast<std::size_t>(i)]).transpose() * rel;
}

namespace {

// The payload reference tilts with the ground under the team, inside the payload's tilt bound
// (ConstraintParams::payload_tilt_max, 0.2 rad in the authors' configuration).
constexpr double kPayloadReferenceTiltMax = 0.15;  // rad

// The ground under a robot standing at CoM x-y `r` with yaw `yaw`: the mean support height
// under its four nominal feet.
double RobotGround(const TeamGeometry& team, const Terrain& terrain, const Vec3& r, double yaw) {
  const Mat3 rz = RotZ(yaw);
  double h = 0.0;
  for (int j = 0; j < kFeet; ++j) {
    const Vec3 p = r + rz * team.robot.nominal_foot_B[static_cast<std::size_t>(j)];
    h += terrain.SupportHeight(p.x(), p.y()) / kFeet;
  }
  return h;
}

}  // namespace

void PayloadReferenceAt(const TeamGeometry& team, const WaypointReference& ref, const Terrain& terrain, double t,
                        PayloadState* x_ref) {
  PayloadPose pose;
  Vec3 vel;
  double yaw_rate;
  ref.Eval(t, &pose, &vel, &yaw_rate);
  // Height and tilt from the ground under the robots (least-squares plane through their
  // ground heights in the payload's yaw frame): on a slope or a step every robot keeps its
  // nominal hand height above its own ground, instead of the front robot reaching down to a
  // level payload. A robot line (two robots) fixes the slope along it only.
  const Mat3 rz = RotZ(pose.yaw);
  const int n = std::max(1, team.robots);
  double sx = 0, sy = 0, sh = 0, sxx = 0, syy = 0, sxy = 0, sxh = 0, syh = 0;
  for (int i = 0; i < n; ++i) {
    const Vec3 off = team.RobotOffset(i);
    const Vec3 r = pose.position + rz * Vec3(off.x(), off.y(), 0.0);
    const double h = RobotGround(team, terrain, r, pose.yaw + team.formation.robot_yaw_P[static_cast<std::size_t>(i)]);
    sx += off.x(); sy += off.y(); sh += h;
    sxx += off.x() * off.x(); syy += off.y() * off.y(); sxy += off.x() * off.y();
    sxh += off.x() * h; syh += off.y() * h;
  }
  const double mx = sx / n, my = sy / n, mh = sh / n;
  const double cxx = sxx / n - mx * mx, cyy = syy / n - my * my, cxy = sxy / n - mx * my;
  const double cxh = sxh / n - mx * mh, cyh = syh / n - my * mh;
  double gx = 0.0, gy = 0.0;  // dh/dx, dh/dy in the payload's yaw frame
  constexpr double kSpread = 1e-4;  // m²: robots spread along an axis to see its slope
  const double det = cxx * cyy - cxy * cxy;
  if (cxx > kSpread && cyy > kSpread && det > kSpread * kSpread) {
    gx = (cyy * cxh - cxy * cyh) / det;
    gy = (cxx * cyh - cxy * cxh) / det;
  } else if (cxx > kSpread) {
    gx = cxh / cxx;
  } else if (cyy > kSpread) {
    gy = cyh / cyy;
  }
  // Ground height at the payload's x-y from the plane (mean robot offset mx, my).
  const double h0 = mh - gx * mx - gy * my;
  const double pitch = std::clamp(-std::atan(gx), -kPayloadReferenceTiltMax, kPayloadReferenceTiltMax);
  const double roll = std::clamp(std::atan(gy), -kPayloadReferenceTiltMax, kPayloadReferenceTiltMax);
  x_ref->setZero();
  x_ref->segment<3>(0) = Vec3(pose.position.x(), pose.position.y(), h0 + team.payload.com_height);
  x_ref->segment<3>(3) = vel;
  (*x_ref)(6) = pose.yaw;
  (*x_ref)(7) = pitch;
  (*x_ref)(8) = roll;
}

void RobotReferenceAt(const TeamGeometry& team, int i, const WaypointReference& ref, const Terrain& terrain, double t,
                      RobotOcpState* x_ref) {
  PayloadPose pose;
  Vec3 vel;
  double yaw_rate;
  ref.Eval(t, &pose, &vel, &yaw_rate);
  const Mat3 rz = RotZ(pose.yaw);
  const Vec3 off = team.RobotOffset(i);
  Vec3 r = pose.position + rz * Vec3(off.x(), off.y(), 0.0);
  const double yaw_i = pose.yaw + team.formation.robot_yaw_P[static_cast<std::size_t>(i)];
  // The CoM at its nominal height above the ground under its feet (a gap under the CoM is
  // not a reason to crouch).
  r.z() = RobotGround(team, terrain, r, yaw_i) + team.robot.com_height;
  x_ref->setZero();
  x_ref->segment<3>(RobotDims::kR) = r;
  x_ref->segment<3>(RobotDims::kV) = vel + Vec3(0, 0, yaw_rate).cross(rz * Vec3(off.x(), off.y(), 0.0));
  (*x_ref)(RobotDims::kV + 2) = 0.0;
  (*x_ref)(RobotDims::kTheta) = yaw_i;
  const Mat3 rzi = RotZ(yaw_i);
  for (int j = 0; j < kFeet; ++j) {
    Vec3 p = r + rzi * team.robot.nominal_foot_B[static_cast<std::size_t>(j)];
    p.z() = terrain.Height(p.x(), p.y());
    x_ref->segment<3>(RobotDims::kP + 3 * j) = p;
  }
}

void RobotGravityInput(const TeamGeometry& team, ContactMode mode, RobotOcpInput* u_ref) {
  u_ref->setZero();
  const double share = team.payload.mass * kGravity / team.robots;
  const int n = StanceCount(mode);
  for (int j = 0; j < kFeet; ++j) {
    if (InStance(mode, j) && n > 0) (*u_ref)(RobotDims::kF + 3 * j + 2) = (team.robot.mass * kGravity + share) / n;
  }
  (*u_ref)(RobotDims::kFh + 2) = -share;
}

void FillRobotContexts(const TeamGeometry& team, int i, const GaitSchedule& gait, const Terrain& terrain,
                       const WaypointReference& ref, bool perceptive, double t0, double dt, int n,
                       const PayloadState* payload_x, RobotNodeContext* ctx, const RobotOcpState* x_now) {
  const GaitParams& gp = gait.params();
  for (int k = 0; k <= n; ++k) {
    RobotNodeContext& c = ctx[k];
    const double t = t0 + k * dt;
    c.t = t;
    c.mode = gait.NodeMode(t, dt);
    BuildRobotInputMap(c.mode, &c.map);
    RobotReferenceAt(team, i, ref, terrain, t, &c.x_ref);
    RobotGravityInput(team, c.mode, &c.u_ref);
    const PayloadState& x0 = payload_x[k];
    c.p_handle = HandlePosition(team.payload, x0, i);
    c.R_handle = HandleFrame(team.payload, x0, i);
    c.r0 = x0.segment<3>(0);
    c.R0 = RotationFromZyx(x0.segment<3>(6));
    for (int j = 0; j < kFeet; ++j) {
      const auto uj = static_cast<std::size_t>(j);
      c.region[uj] = -1;
      const SwingPhase sw = gait.SnappedSwingAt(j, t, dt, t0);
      // Foothold of the current (stance) or next (swing) contact: one point per stance
      // phase. (The reference foot at the node's own time slides forward with the reference
      // CoM through a stance; at a gap its nearest region flipped mid-stance and the barriers
      // of both sides pulled the one foothold into the gap: docs/terrain-physics.md.) A
      // contact that began before t0 is where the foot was measured.
      const double t_td = sw.swing ? sw.touchdown : gait.SnappedStanceTouchdown(j, t, dt, t0);
      Vec2 foothold;
      if (!sw.swing && x_now != nullptr && t_td <= t0 + 1e-9) {
        foothold = x_now->segment<2>(RobotDims::kP + 3 * j);
      } else {
        RobotOcpState xr_td;
        // The reference foot at the middle of that stance (trot: stance = cycle − swing),
        // not at its touch-down: the foot stands still while the reference slides on with
        // the CoM, so the stance's cost is least there, and the foot box's stroke is spent
        // half ahead of the hip and half behind it. From the touch-down point the region
        // choice and the foot box held the feet behind a gap's near edge and the team
        // behind its reference (docs/terrain-physics.md, cause 14).
        const double t_mid = gp.type == GaitType::kTrot ? t_td + 0.5 * (gp.cycle - gp.swing_duration) : t_td;
        RobotReferenceAt(team, i, ref, terrain, t_mid, &xr_td);
        foothold = xr_td.segment<2>(RobotDims::kP + 3 * j);
      }
      double z_td = terrain.Height(foothold.x(), foothold.y());
      c.foot_normal[uj] = terrain.Normal(foothold.x(), foothold.y());
      if (perceptive && terrain.region_count() > 0) {
        const int reg = terrain.NearestRegion(foothold);
        c.region[uj] = reg;
        if (reg >= 0) {
          const ConvexRegion& cr = terrain.region(reg);
          const Vec2 q = cr.Project(foothold);
          z_td = cr.HeightAt(q.x(), q.y());
          c.foot_normal[uj] = cr.normal;
        }
      }
      if (sw.swing) {
        RobotOcpState xr_lo;
        RobotReferenceAt(team, i, ref, terrain, sw.liftoff, &xr_lo);
        const Vec2 lo = xr_lo.segment<2>(RobotDims::kP + 3 * j);
        SwingProfile prof;
        prof.t0 = sw.liftoff;
        prof.t1 = sw.touchdown;
        // Lift-off from where the previous contact was planned: its region's plane in the
        // perceptive mode (the raw map would put a foot that stood at a gap's edge into it).
        prof.z0 = terrain.Height(lo.x(), lo.y());
        if (perceptive && terrain.region_count() > 0) {
          const int reg_lo = terrain.NearestRegion(lo);
          if (reg_lo >= 0) {
            const ConvexRegion& cr = terrain.region(reg_lo);
            const Vec2 q = cr.Project(lo);
            prof.z0 = cr.HeightAt(q.x(), q.y());
          }
        }
        prof.z1 = z_td;
        prof.z_apex = std::max(terrain.MaxHeightAlong(lo, foothold), std::max(prof.z0, prof.z1)) + gp.swing_clearance;
        prof.v_liftoff = gp.liftoff_velocity;
        prof.v_touchdown = gp.touchdown_velocity;
        prof.Eval(t, &c.swing.z[uj], &c.swing.vz[uj]);
      } else {
        c.swing.z[uj] = z_td;
        c.swing.vz[uj] = 0.0;
      }
    }
  }
}

void InitRobotModel(const TeamGeometry& team, int i, RobotOcpModel* m) {
  m->robot = team.robot;
  m->arm_nominal_B = team.ArmNominal(i);
  const Vec3 off = team.RobotOffset(i);
  m->formation_offset_P = Vec3(off.x(), off.y(), 0.0);
}

void InitPayloadModel(const TeamGeometry& team, PayloadOcpModel* m) {
  m->payload = team.payload;
  for (int i = 0; i < team.robots; ++i) {
    m->arm_nominal_B[static_cast<std::size_t>(i)] = team.ArmNominal(i);
    const Vec3 off = team.RobotOffset(i);
    m->formation_offset_P[static_cast<std::size_t>(i)] = Vec3(off.x(), off.y(), 0.0);
  }
}

}  // namespace aclm::planning
