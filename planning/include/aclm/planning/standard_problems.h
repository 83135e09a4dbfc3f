#pragma once
// Standard single-subsystem problems (tests, `aclm bench sqp`): the default two-robot
// cargo-box team on flat ground; robot 0's subproblem with the payload held at its
// reference and a constant consensus target, or the payload alone (R robots' handles on a
// circle) with given wrench targets. Set-up code: allocates (the SQP workspace on the heap).

#include <cmath>
#include <memory>

#include "aclm/planning/reference.h"
#include "aclm/planning/sqp.h"

namespace aclm::planning {

inline Terrain StandardFlatTerrain() { return Terrain(Rect{-6.0, 6.0, -4.0, 4.0}, 0.05); }

// Robot 0 of the default team, a straight 0.3 m/s walk along x (or standing), payload at its
// reference, constant handle wrench target when `al` is set.
template <int N>
struct StandardRobotProblem {
  TeamGeometry team;
  Terrain terrain = StandardFlatTerrain();
  WaypointReference ref;
  GaitSchedule gait;
  RobotOcpModel model;
  std::array<PayloadState, N + 1> payload_x;
  std::array<RobotNodeContext, N + 1> ctx;
  RobotOcpState x_init;
  std::unique_ptr<SqpSolver<RobotProblem, N>> sqp = std::make_unique<SqpSolver<RobotProblem, N>>();

  StandardRobotProblem(GaitType gait_type, double dt, double goal_x, bool al) {
    PayloadPose wp[2];
    wp[0].position = Vec3(0, 0, 0);
    wp[1].position = Vec3(goal_x, 0, 0);
    ReferenceParams rp;
    rp.ramp_time = 0.0;  // the solver tests' problems: constant speed from t = 0
    ref.Set(wp, 2, 0.0, rp);
    GaitParams gp;
    gp.type = gait_type;
    gait = GaitSchedule(gp);
    model.gait = gp;
    model.dt = dt;
    model.terrain = &terrain;
    InitRobotModel(team, 0, &model);
    for (int k = 0; k <= N; ++k) PayloadReferenceAt(team, ref, terrain, k * dt, &payload_x[static_cast<std::size_t>(k)]);
    FillRobotContexts(team, 0, gait, terrain, ref, false, 0.0, dt, N, payload_x.data(), ctx.data());
    for (auto& c : ctx) {
      c.al_active = al;
      c.al_target << 0.0, 0.0, -team.payload.mass * kGravity / team.robots, 0.0, 0.0, 0.0;
    }
    x_init = ctx[0].x_ref;
    for (int k = 0; k <= N; ++k) sqp->x[static_cast<std::size_t>(k)] = ctx[static_cast<std::size_t>(k)].x_ref;
    for (int k = 0; k < N; ++k) {
      sqp->u[static_cast<std::size_t>(k)] = ctx[static_cast<std::size_t>(k)].u_ref;
      problem().Project(k, sqp->x[static_cast<std::size_t>(k)], &sqp->u[static_cast<std::size_t>(k)]);
    }
  }
  RobotProblem problem() const { return RobotProblem(&model, ctx.data(), N, &x_init); }
};

template <int R, int N>
struct StandardPayloadProblem {
  TeamGeometry team;
  Terrain terrain = StandardFlatTerrain();
  WaypointReference ref;
  PayloadOcpModel model;
  std::array<PayloadNodeContext<R>, N + 1> ctx;
  PayloadState x_init;
  std::unique_ptr<SqpSolver<PayloadProblem<R>, N>> sqp = std::make_unique<SqpSolver<PayloadProblem<R>, N>>();

  StandardPayloadProblem(double dt, double goal_x, bool al) {
    team.robots = R;
    for (int i = 0; i < R; ++i) {
      const double a = 2.0 * 3.14159265358979323846 * i / R;
      team.payload.handle_B[static_cast<std::size_t>(i)] = Vec3(0.6 * std::cos(a), 0.6 * std::sin(a), 0.35);
      team.payload.handle_yaw[static_cast<std::size_t>(i)] = a;
      team.formation.robot_offset_P[static_cast<std::size_t>(i)] = Vec3(1.5 * std::cos(a), 1.5 * std::sin(a), 0);
      team.formation.robot_yaw_P[static_cast<std::size_t>(i)] = a + 3.14159265358979323846;
    }
    PayloadPose wp[2];
    wp[1].position = Vec3(goal_x, 0, 0);
    ReferenceParams rp;
    rp.ramp_time = 0.0;  // as the robot problem's
    ref.Set(wp, 2, 0.0, rp);
    model.dt = dt;
    model.terrain = &terrain;
    InitPayloadModel(team, &model);
    FillPayloadContexts<R>(team, ref, terrain, 0.0, dt, N, ctx.data());
    for (int k = 0; k <= N; ++k) {
      auto& c = ctx[static_cast<std::size_t>(k)];
      for (int i = 0; i < R; ++i) {
        RobotOcpState xr;
        RobotReferenceAt(team, i, ref, terrain, k * dt, &xr);
        c.robot_r[static_cast<std::size_t>(i)] = xr.segment<3>(0);
        c.robot_R[static_cast<std::size_t>(i)] = RotationFromZyx(xr.segment<3>(6));
      }
      c.al_active = al;
      c.al_target = c.u_ref;
    }
    x_init = ctx[0].x_ref;
    for (int k = 0; k <= N; ++k) sqp->x[static_cast<std::size_t>(k)] = ctx[static_cast<std::size_t>(k)].x_ref;
    for (int k = 0; k < N; ++k) sqp->u[static_cast<std::size_t>(k)] = ctx[static_cast<std::size_t>(k)].u_ref;
  }
  PayloadProblem<R> problem() const { return PayloadProblem<R>(&model, ctx.data(), N, &x_init); }
};

}  // namespace aclm::planning
