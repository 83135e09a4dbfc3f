// aclm run-wbc --hal sim --scenario NAME [--duration S] [--clock sim|wall] [--log FILE.csv]
//              [--render FILE.png] [--motion auto|stand|trot|walk]
// Runs the team on the MuJoCo HAL with the simple reference source (control/reference.h)
// feeding each robot's WBC through the plan hand-off, until the distributed MPC is
// connected. One loop thread: per control period every robot reads its HAL, samples the
// plan, runs its WBC and writes its command, then the stepper advances the scene one
// period (--clock sim: as fast as it computes, deterministic; --clock wall: paced by an
// absolute-time periodic wait, overruns counted). The floating-base state comes from the
// simulator's ground truth (no state estimator yet; docs/wbc.md). Start-up allocates; the
// loop does not (except the CSV writer's buffered fprintf when --log is given).
#include <time.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "aclm/base/periodic_timer.h"
#include "aclm/control/plan.h"
#include "aclm/control/reference.h"
#include "aclm/control/wbc.h"
#include "aclm/firmware/cli/command_registry.h"
#include "aclm/firmware/runtime/ground_truth.h"
#include "aclm/sim_hal/render.h"
#include "aclm/sim_hal/scene_builder.h"
#include "aclm/sim_hal/scene_spec.h"
#include "aclm/sim_hal/sim_robot_hal.h"
#include "aclm/sim_hal/sim_world.h"

namespace {

using namespace aclm;

struct RunOptions {
  std::string hal = "sim";
  std::string scenario = "one-robot-flat";
  double duration = 0.0;  // 0: the reference program's length
  std::string clock = "sim";
  std::string log;
  std::string render;
  std::string motion = "auto";
  bool quiet = false;
};

struct RobotLoop {
  std::unique_ptr<control::Wbc> wbc;
  std::unique_ptr<sim_hal::SimRobotHal> hal;
  hal::RobotState state;
  hal::RobotCommand cmd;
  control::WbcReference ref;
  control::BaseState base;
  sim_hal::RobotTruth truth;
  std::int64_t faults = 0;
  double max_hqp_us = 0.0, sum_hqp_us = 0.0, sum_total_us = 0.0;
  bool fallen = false;
  double fall_time = -1.0;
};

using aclm::firmware::BaseFromTruth;

void WriteHeader(std::FILE* f, int robots, bool payload) {
  std::fprintf(f, "t,speed_cmd");
  for (int i = 0; i < robots; ++i) {
    std::fprintf(f,
                 ",r%d_x,r%d_y,r%d_z,r%d_roll,r%d_pitch,r%d_yaw,r%d_vx,r%d_vy,r%d_com_x,"
                 "r%d_base_err,r%d_base_rot_err",
                 i, i, i, i, i, i, i, i, i, i, i);
    for (int ft = 0; ft < hal::kFeet; ++ft) std::fprintf(f, ",r%d_foot%d_err,r%d_foot%d_z,r%d_foot%d_stance", i, ft, i, ft, i, ft);
    std::fprintf(f,
                 ",r%d_hand_err,r%d_f_plan_x,r%d_f_plan_y,r%d_f_plan_z,r%d_tau_plan_x,r%d_tau_plan_y,"
                 "r%d_tau_plan_z,r%d_f_act_x,r%d_f_act_y,r%d_f_act_z,r%d_tau_act_x,r%d_tau_act_y,"
                 "r%d_tau_act_z,r%d_wbc_status,r%d_hqp_status,r%d_hqp_iter,r%d_eom_residual,r%d_hqp_us",
                 i, i, i, i, i, i, i, i, i, i, i, i, i, i, i, i, i, i);
  }
  if (payload) std::fprintf(f, ",payload_x,payload_y,payload_z,payload_roll,payload_pitch,payload_yaw");
  std::fprintf(f, "\n");
}

int RunSim(const RunOptions& o) {
  if (o.hal != "sim") {
    std::fprintf(stderr, "aclm run-wbc: --hal %s is not supported yet (only 'sim')\n", o.hal.c_str());
    return 2;
  }
  if (o.clock != "sim" && o.clock != "wall") {
    std::fprintf(stderr, "aclm run-wbc: --clock must be 'sim' or 'wall', got '%s'\n", o.clock.c_str());
    return 2;
  }
  sim_hal::SceneSpec spec;
  if (!sim_hal::MakeBuiltinScene(o.scenario, &spec)) {
    std::fprintf(stderr, "aclm run-wbc: unknown --scenario '%s'; built-in scenarios:", o.scenario.c_str());
    for (const std::string& n : sim_hal::BuiltinSceneNames()) std::fprintf(stderr, " %s", n.c_str());
    std::fprintf(stderr, "\n");
    return 2;
  }
  sim_hal::SimParams params;
  std::string error;
  std::unique_ptr<sim_hal::SimWorld> world = sim_hal::SimWorld::Create(spec, params, &error);
  if (!world) {
    std::fprintf(stderr, "aclm run-wbc: scene '%s': %s\n", o.scenario.c_str(), error.c_str());
    return 1;
  }
  const int robots = world->robots();
  const bool payload = spec.payload.kind != sim_hal::PayloadKind::kNone && spec.payload.handles.size() > 0;
  const std::string model_path =
      spec.robot_model_path.empty() ? sim_hal::DefaultRobotModelPath() : spec.robot_model_path;

  std::vector<RobotLoop> loops(static_cast<std::size_t>(robots));
  std::vector<control::RobotNominal> nominal(static_cast<std::size_t>(robots));
  control::WbcSettings wbc_settings;
  double robot_mass = 0.0;
  for (int i = 0; i < robots; ++i) {
    RobotLoop& L = loops[static_cast<std::size_t>(i)];
    auto model = control::RobotModel::Load(model_path, &error);
    if (!model) {
      std::fprintf(stderr, "aclm run-wbc: %s\n", error.c_str());
      return 1;
    }
    robot_mass = model->total_mass();
    L.wbc = std::make_unique<control::Wbc>(std::move(model), wbc_settings);
    L.hal = std::make_unique<sim_hal::SimRobotHal>(world.get(), i);
    if (L.hal->Activate() != hal::HalStatus::kOk) {
      std::fprintf(stderr, "aclm run-wbc: robot %d: HAL activation failed\n", i);
      return 1;
    }
    (void)L.hal->Read(&L.state);
    world->CalcRobotTruth(i, &L.truth);
    L.base = BaseFromTruth(L.truth);
    if (L.wbc->UpdateModel(L.state, L.base) != control::ModelStatus::kOk) {
      std::fprintf(stderr, "aclm run-wbc: robot %d: non-finite initial state\n", i);
      return 1;
    }
    const control::RobotKinematics& k = L.wbc->kinematics();
    control::RobotNominal& n = nominal[static_cast<std::size_t>(i)];
    n.p_com = k.p_com;
    n.yaw = control::RotationToYawPitchRoll(k.R_trunk)(0);
    for (int f = 0; f < hal::kFeet; ++f) n.p_foot[static_cast<std::size_t>(f)] = k.p_foot[static_cast<std::size_t>(f)];
    n.p_hand = k.p_hand;
    n.R_hand = k.R_hand;
    n.q_gripper = L.state.joints[hal::kGripperJoint].q;
  }

  control::SimpleReferenceSettings rs;
  rs.mass = robot_mass;
  rs.payload_share = payload ? spec.payload.mass * 9.81 / robots : 0.0;
  if (o.motion == "stand") {
    rs.enable_trot = false;
  } else if (o.motion == "trot") {
    rs.enable_walk = false;
    rs.trot_in_place_s = 10.0;
  } else if (o.motion == "walk") {
    rs.trot_in_place_s = 1.0;
  } else if (o.motion != "auto") {
    std::fprintf(stderr, "aclm run-wbc: --motion must be auto, stand, trot or walk, got '%s'\n", o.motion.c_str());
    return 2;
  }
  if (payload && o.motion == "auto") rs.trot_in_place_s = 1.0;
  control::SimpleReference reference;
  reference.Init(rs, nominal.data(), robots);
  auto plan = std::make_unique<control::Plan>();
  control::PlanSampleSettings sample;
  sample.mass = robot_mass;

  const double period = world->control_period();
  const double duration = o.duration > 0.0 ? o.duration : reference.program_end();
  const std::int64_t cycles = static_cast<std::int64_t>(std::llround(duration / period));
  const int plan_decimation = 10;  // plan refresh at 50 Hz (500 Hz WBC)

  std::FILE* log = nullptr;
  if (!o.log.empty()) {
    log = std::fopen(o.log.c_str(), "w");
    if (!log) {
      std::fprintf(stderr, "aclm run-wbc: cannot write --log '%s'\n", o.log.c_str());
      return 1;
    }
    WriteHeader(log, robots, payload);
  }
  if (!o.quiet) {
    std::printf("aclm run-wbc: scenario %s, %d robot(s), %.1f s at %.0f Hz, clock %s\n",
                o.scenario.c_str(), robots, duration, 1.0 / period, o.clock.c_str());
  }

  std::int64_t overruns = 0;
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  const long period_ns = static_cast<long>(std::llround(period * 1e9));
  sim_hal::SimStatus sim_status = sim_hal::SimStatus::kOk;
  bool any_fall = false;
  std::int64_t done = 0;
  for (std::int64_t c = 0; c < cycles; ++c) {
    const double t = world->time();
    if (c % plan_decimation == 0) {
      for (int i = 0; i < robots; ++i) {
        const control::RobotKinematics& k = loops[static_cast<std::size_t>(i)].wbc->kinematics();
        reference.SetMeasured(i, t, k.p_com, k.v_com, k.p_foot);
      }
      reference.Fill(t, world->time_ns(), plan.get());
    }
    for (int i = 0; i < robots; ++i) {
      RobotLoop& L = loops[static_cast<std::size_t>(i)];
      (void)L.hal->Read(&L.state);
      world->CalcRobotTruth(i, &L.truth);
      L.base = BaseFromTruth(L.truth);
      (void)control::SampleRobotPlan(*plan, i, t, sample, &L.ref);
      const control::WbcStatus ws = L.wbc->Step(L.state, L.base, L.ref, &L.cmd);
      if (ws != control::WbcStatus::kOk) ++L.faults;
      (void)L.hal->Write(L.cmd);
      const control::WbcDiagnostics& d = L.wbc->diagnostics();
      const double hqp_us = static_cast<double>(d.hqp_ns) * 1e-3;
      L.max_hqp_us = std::max(L.max_hqp_us, hqp_us);
      L.sum_hqp_us += hqp_us;
      L.sum_total_us += static_cast<double>(d.total_ns) * 1e-3;
      const Eigen::Vector3d ypr = control::RotationToYawPitchRoll(control::QuatToRotation(L.truth.quat_WB));
      if (!L.fallen && (L.truth.p_WB[2] < 0.25 || std::abs(ypr(1)) > 0.8 || std::abs(ypr(2)) > 0.8)) {
        L.fallen = true;
        L.fall_time = t;
        any_fall = true;
      }
    }
    if (log) {
      std::fprintf(log, "%.4f,%.4f", world->time(), reference.Speed(world->time()));
      for (int i = 0; i < robots; ++i) {
        const RobotLoop& L = loops[static_cast<std::size_t>(i)];
        const control::WbcDiagnostics& d = L.wbc->diagnostics();
        const control::RobotKinematics& k = L.wbc->kinematics();
        const Eigen::Vector3d ypr = control::RotationToYawPitchRoll(control::QuatToRotation(L.truth.quat_WB));
        std::fprintf(log, ",%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f", L.truth.p_WB[0],
                     L.truth.p_WB[1], L.truth.p_WB[2], ypr(2), ypr(1), ypr(0), L.truth.v_WB[0],
                     L.truth.v_WB[1], L.truth.p_WCom[0], d.base_pos_error, d.base_rot_error);
        for (int f = 0; f < hal::kFeet; ++f) {
          std::fprintf(log, ",%.5f,%.5f,%d", d.foot_error[static_cast<std::size_t>(f)],
                       k.p_foot[static_cast<std::size_t>(f)].z(),
                       L.ref.stance[static_cast<std::size_t>(f)] ? 1 : 0);
        }
        std::fprintf(log, ",%.5f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%d,%d,%d,%.3e,%.2f",
                     d.hand_pos_error, L.ref.f_hand.x(), L.ref.f_hand.y(), L.ref.f_hand.z(),
                     L.ref.tau_hand.x(), L.ref.tau_hand.y(), L.ref.tau_hand.z(), L.truth.f_handle_W[0],
                     L.truth.f_handle_W[1], L.truth.f_handle_W[2], L.truth.tau_handle_W[0],
                     L.truth.tau_handle_W[1], L.truth.tau_handle_W[2], static_cast<int>(d.status),
                     static_cast<int>(d.hqp_status), d.hqp_iterations, d.eom_residual,
                     static_cast<double>(d.hqp_ns) * 1e-3);
      }
      if (payload) {
        sim_hal::PayloadTruth pt;
        world->CalcPayloadTruth(&pt);
        const Eigen::Vector3d ypr = control::RotationToYawPitchRoll(control::QuatToRotation(pt.quat_W0));
        std::fprintf(log, ",%.5f,%.5f,%.5f,%.5f,%.5f,%.5f", pt.p_W0[0], pt.p_W0[1], pt.p_W0[2], ypr(2), ypr(1), ypr(0));
      }
      std::fprintf(log, "\n");
    }
    sim_status = world->StepControlPeriod();
    ++done;
    if (sim_status != sim_hal::SimStatus::kOk) break;
    if (any_fall) break;
    if (o.clock == "wall") {
      next.tv_nsec += period_ns;
      while (next.tv_nsec >= 1000000000L) {
        next.tv_nsec -= 1000000000L;
        ++next.tv_sec;
      }
      timespec now{};
      clock_gettime(CLOCK_MONOTONIC, &now);
      if (now.tv_sec > next.tv_sec || (now.tv_sec == next.tv_sec && now.tv_nsec > next.tv_nsec)) {
        ++overruns;
        next = now;  // never catch up in bursts
      } else {
        clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
      }
    }
    if (!o.quiet && c > 0 && c % 1000 == 0) {
      std::printf("  t = %5.1f s", world->time());
      for (int i = 0; i < robots; ++i) {
        const RobotLoop& L = loops[static_cast<std::size_t>(i)];
        std::printf("  r%d x %.2f z %.2f", i, L.truth.p_WB[0], L.truth.p_WB[2]);
      }
      std::printf("\n");
    }
  }
  if (log) std::fclose(log);

  if (!o.render.empty()) {
    sim_hal::RenderOptions ro;
    if (!sim_hal::RenderToPng(world->model(), world->data(), ro, o.render, &error)) {
      std::fprintf(stderr, "aclm run-wbc: --render: %s\n", error.c_str());
    }
  }
  int rc = 0;
  std::printf("aclm run-wbc: %.2f s simulated (%lld cycles)%s\n", static_cast<double>(done) * period,
              static_cast<long long>(done),
              sim_status != sim_hal::SimStatus::kOk ? ", stopped by a simulator fault" : "");
  if (sim_status != sim_hal::SimStatus::kOk) {
    std::printf("  simulator: %s\n", sim_hal::ToString(sim_status));
    rc = 1;
  }
  for (int i = 0; i < robots; ++i) {
    const RobotLoop& L = loops[static_cast<std::size_t>(i)];
    const double n = static_cast<double>(std::max<std::int64_t>(done, 1));
    std::printf("  robot %d: trunk at (%.3f, %.3f, %.3f), WBC fallbacks %lld, HQP mean %.1f us max %.1f us, "
                "WBC cycle mean %.1f us%s\n",
                i, L.truth.p_WB[0], L.truth.p_WB[1], L.truth.p_WB[2], static_cast<long long>(L.faults),
                L.sum_hqp_us / n, L.max_hqp_us, L.sum_total_us / n, L.fallen ? ", FELL" : "");
    if (L.fallen) {
      std::printf("    fell at t = %.2f s\n", L.fall_time);
      rc = 1;
    }
  }
  if (payload) {
    sim_hal::PayloadTruth pt;
    world->CalcPayloadTruth(&pt);
    std::printf("  payload at (%.3f, %.3f, %.3f)\n", pt.p_W0[0], pt.p_W0[1], pt.p_W0[2]);
  }
  if (o.clock == "wall") std::printf("  overruns: %lld\n", static_cast<long long>(overruns));
  return rc;
}

aclm::firmware::RunFn SetupRun(CLI::App& cmd) {
  auto o = std::make_shared<RunOptions>();
  cmd.add_option("--hal", o->hal, "HAL backend: sim (MuJoCo)")->capture_default_str();
  cmd.add_option("--scenario", o->scenario, "built-in scenario name")->capture_default_str();
  cmd.add_option("--duration", o->duration, "simulated seconds (default: the reference program)");
  cmd.add_option("--clock", o->clock, "sim (lockstep, deterministic) or wall")->capture_default_str();
  cmd.add_option("--log", o->log, "CSV log, one row per WBC cycle");
  cmd.add_option("--render", o->render, "PNG of the final state");
  cmd.add_option("--motion", o->motion, "auto | stand | trot | walk")->capture_default_str();
  cmd.add_flag("--quiet", o->quiet, "no progress lines");
  return [o] { return RunSim(*o); };
}

// The single-loop WBC bring-up runner (one thread, built-in scenes). `aclm run` is the team
// runtime (run_team.cc).
ACLM_REGISTER_COMMAND("", "run-wbc",
                      "Single-loop WBC bring-up on the sim HAL with the simple reference source",
                      SetupRun);

}  // namespace
