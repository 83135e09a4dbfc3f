#pragma once
// The CBF obstacle term (docs/planning.md, "CBF obstacles"), one definition for the robot and
// payload OCPs and for reports. A body is covered by up to kMaxCollisionSpheres spheres of one
// radius r_body, sphere s centred at p = r + R_z(ψ) o_s (o_s: offset from the CoM in the body
// frame, turned by the yaw ψ only: pitch and roll are bounded to 0.3 / 0.2 rad). Per obstacle
// of radius r_o and sphere,
//   h = ‖d‖² − (r_o + r_body)²,  d = p − c (x-y only for a vertical cylinder),
//   b = ∇h·ẋ + α h ≈ 2 d·ṙ + α h  ≥ 0,
// with the sphere centre's velocity taken as the CoM's (the yaw rate's share, ω × R o, is left
// out: the robots turn at ≤ 0.3 rad/s, ≤ 0.1 m/s at the offsets used). Allocation-free.

#include <cmath>
#include <tuple>

#include "aclm/planning/params.h"
#include "aclm/planning/terrain.h"

namespace aclm::planning {

inline constexpr int kMaxCollisionSpheres = 4;
static_assert(std::tuple_size_v<decltype(RobotParams::collision_offset_B)> == kMaxCollisionSpheres &&
              std::tuple_size_v<decltype(PayloadParams::collision_offset_B)> == kMaxCollisionSpheres);

struct CbfRow {
  double b = 0.0;     // barrier argument
  Vec3 db_dr{};       // ∂b/∂r (CoM position)
  Vec3 db_dv{};       // ∂b/∂ṙ
  double db_dyaw = 0.0;
};

// b and its gradient for one sphere (offset o_B) and one obstacle.
inline CbfRow CalcCbf(const Obstacle& ob, const Vec3& r, const Vec3& v, double yaw, const Vec3& o_B,
                      double body_radius, double alpha) noexcept {
  const double cy = std::cos(yaw), sy = std::sin(yaw);
  const Vec3 ro(cy * o_B.x() - sy * o_B.y(), sy * o_B.x() + cy * o_B.y(), o_B.z());
  const Vec3 dro(-sy * o_B.x() - cy * o_B.y(), cy * o_B.x() - sy * o_B.y(), 0.0);  // ∂(R_z o)/∂ψ
  Vec3 d = r + ro - ob.center, vv = v;
  if (ob.kind == ObstacleKind::kCylinder) {
    d.z() = 0.0;
    vv.z() = 0.0;
  }
  const double rad = ob.radius + body_radius;
  CbfRow row;
  row.b = 2.0 * d.dot(vv) + alpha * (d.squaredNorm() - rad * rad);
  row.db_dr = 2.0 * vv + 2.0 * alpha * d;
  if (ob.kind == ObstacleKind::kCylinder) row.db_dr.z() = 0.0;
  row.db_dv = 2.0 * d;
  row.db_dyaw = row.db_dr.dot(dro);
  return row;
}

// The value alone for a sphere at the CoM (reports).
inline double CbfArgument(const Obstacle& ob, const Vec3& r, const Vec3& v, double body_radius, double alpha) noexcept {
  return CalcCbf(ob, r, v, 0.0, Vec3::Zero(), body_radius, alpha).b;
}

}  // namespace aclm::planning
