// aclm bench wbc [--json FILE] [--cycles N] [--warmup N] [--dump-problems FILE --dump-from C
//                 --dump-count K]
// Times one WBC cycle of a robot trotting in place in the MuJoCo scene "one-robot-flat",
// closed loop (the simulator steps between cycles, untimed). Rows (DESIGN.md format, µs,
// thread CPU time per stage): wbc_model (MuJoCo kinematics/dynamics/J̇v), wbc_build (task
// stack + τ recovery and residual check), wbc_hqp (the HQP solve), wbc_ik (IK + command),
// wbc_total (the four; its wall time in the numbers wall_median/p90/p99/max). `allocations`:
// the largest count of heap operations in one timed cycle, counted by the test suite's
// allocation guard hooks linked into the binary (tests/support; absent without them).
// --dump-problems writes the HQP problems of cycles C .. C+K−1 (warm-up included in the
// count) as an HQP sequence (docs/wbc.md "Replay format"), after the timed part of each cycle,
// for `aclm bench hqp --sequence` and the replay test.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "aclm/base/periodic_timer.h"
#include "aclm/control/plan.h"
#include "aclm/control/reference.h"
#include "aclm/control/wbc.h"
#include "aclm/firmware/core/bench_report.h"
#include "aclm/firmware/cli/command_registry.h"
#include "aclm/firmware/runtime/ground_truth.h"
#include "aclm/firmware/runtime/wbc_problem_recorder.h"
#include "aclm/sim_hal/scene_builder.h"
#include "aclm/sim_hal/sim_robot_hal.h"
#include "aclm/sim_hal/sim_world.h"
#include "heap_operations.h"

namespace {

using namespace aclm;

struct Options {
  std::string json;
  int cycles = 3000;
  int warmup = 1000;
  std::string dump;
  int dump_from = 1000;
  int dump_count = 100;
};

using aclm::firmware::BaseFromTruth;

int RunBenchWbc(const Options& o) {
  if (!firmware::RequireReleaseBuild("wbc")) return 2;
  sim_hal::SceneSpec spec;
  if (!sim_hal::MakeBuiltinScene("one-robot-flat", &spec)) {
    std::fprintf(stderr, "aclm bench wbc: scene 'one-robot-flat' missing\n");
    return 1;
  }
  std::string error;
  auto world = sim_hal::SimWorld::Create(spec, sim_hal::SimParams{}, &error);
  if (!world) {
    std::fprintf(stderr, "aclm bench wbc: %s\n", error.c_str());
    return 1;
  }
  auto model = control::RobotModel::Load(
      spec.robot_model_path.empty() ? sim_hal::DefaultRobotModelPath() : spec.robot_model_path, &error);
  if (!model) {
    std::fprintf(stderr, "aclm bench wbc: %s\n", error.c_str());
    return 1;
  }
  const double mass = model->total_mass();
  auto wbc = std::make_unique<control::Wbc>(std::move(model), control::WbcSettings{});
  sim_hal::SimRobotHal hal(world.get(), 0);
  if (hal.Activate() != hal::HalStatus::kOk) return 1;
  hal::RobotState state;
  hal::RobotCommand cmd;
  sim_hal::RobotTruth truth;
  (void)hal.Read(&state);
  world->CalcRobotTruth(0, &truth);
  control::BaseState base = BaseFromTruth(truth);
  if (wbc->UpdateModel(state, base) != control::ModelStatus::kOk) return 1;
  control::RobotNominal nominal;
  {
    const control::RobotKinematics& k = wbc->kinematics();
    nominal.p_com = k.p_com;
    nominal.yaw = control::RotationToYawPitchRoll(k.R_trunk)(0);
    for (int f = 0; f < hal::kFeet; ++f) nominal.p_foot[static_cast<std::size_t>(f)] = k.p_foot[static_cast<std::size_t>(f)];
    nominal.p_hand = k.p_hand;
    nominal.R_hand = k.R_hand;
    nominal.q_gripper = state.joints[hal::kGripperJoint].q;
  }
  control::SimpleReferenceSettings rs;
  rs.mass = mass;
  rs.enable_walk = false;
  rs.stand_up_s = 0.2;
  rs.stand_s = 0.2;
  rs.trot_in_place_s = 1e6;  // trot for the whole bench
  control::SimpleReference reference;
  reference.Init(rs, &nominal, 1);
  auto plan = std::make_unique<control::Plan>();
  control::PlanSampleSettings sample;
  sample.mass = mass;
  control::WbcReference ref;

  const int total = o.warmup + o.cycles;
  std::vector<double> t_model, t_build, t_hqp, t_ik, t_total;
  t_model.reserve(static_cast<std::size_t>(o.cycles));
  t_build.reserve(static_cast<std::size_t>(o.cycles));
  t_hqp.reserve(static_cast<std::size_t>(o.cycles));
  t_ik.reserve(static_cast<std::size_t>(o.cycles));
  t_total.reserve(static_cast<std::size_t>(o.cycles));
  std::int64_t failures = 0, stance_changes = 0;
  int previous_stance = -1;
  std::vector<double> wall_total;
  wall_total.reserve(static_cast<std::size_t>(o.cycles));
  std::int64_t allocs = 0;
  nlohmann::ordered_json dumped = nlohmann::ordered_json::array();
#if defined(ACLM_HAVE_ALLOC_COUNTER)
  aclm::testing::CountThisThread(true);
#endif
  for (int c = 0; c < total; ++c) {
    const double t = world->time();
    (void)hal.Read(&state);
    world->CalcRobotTruth(0, &truth);
    base = BaseFromTruth(truth);
    if (c % 10 == 0) {
      const control::RobotKinematics& k = wbc->kinematics();
      reference.SetMeasured(0, t, k.p_com, k.v_com, k.p_foot);
      reference.Fill(t, world->time_ns(), plan.get());
    }
    (void)control::SampleRobotPlan(*plan, 0, t, sample, &ref);
    const std::int64_t heap0 = firmware::ThreadHeapOperations();
    const std::int64_t wall0 = base::MonotonicNowNs();
    const std::int64_t a = base::ThreadCpuNowNs();
    const bool model_ok = wbc->UpdateModel(state, base) == control::ModelStatus::kOk;
    const std::int64_t b = base::ThreadCpuNowNs();
    const bool built = model_ok && wbc->BuildProblem(ref);
    const std::int64_t c1 = base::ThreadCpuNowNs();
    const bool solved = built && wbc->SolveProblem() == control::HqpStatus::kOk;
    const std::int64_t d = base::ThreadCpuNowNs();
    const bool recovered = solved && wbc->RecoverTorques();
    const std::int64_t e = base::ThreadCpuNowNs();
    if (recovered) wbc->Synthesize(ref, &cmd);
    const std::int64_t f = base::ThreadCpuNowNs();
    const std::int64_t wall1 = base::MonotonicNowNs();
    if (c >= o.warmup) allocs = std::max(allocs, firmware::ThreadHeapOperations() - heap0);
    if (!recovered) ++failures;
    int mask = 0;
    for (int ft = 0; ft < hal::kFeet; ++ft) mask |= ref.stance[static_cast<std::size_t>(ft)] ? (1 << ft) : 0;
    if (mask != previous_stance) ++stance_changes;
    if (!o.dump.empty() && c >= o.dump_from && c < o.dump_from + o.dump_count && built) {
      // The WBC drops its warm start when the stance set changes; the first dumped problem
      // starts cold as well (its history is not in the file).
      std::vector<int> level_iterations;
      for (int k = 0; k < wbc->problem().levels; ++k) {
        level_iterations.push_back(wbc->solution().level[static_cast<std::size_t>(k)].iterations);
      }
      dumped.push_back({{"cold", mask != previous_stance || dumped.empty()},
                        {"wbc_iterations", level_iterations},
                        {"wbc_hqp_us", static_cast<double>(d - c1) * 1e-3},
                        {"problem", firmware::HqpProblemJson(wbc->problem())}});
    }
    previous_stance = mask;
    if (c >= o.warmup) {
      t_model.push_back(static_cast<double>(b - a) * 1e-3);
      t_build.push_back(static_cast<double>((c1 - b) + (e - d)) * 1e-3);
      t_hqp.push_back(static_cast<double>(d - c1) * 1e-3);
      t_ik.push_back(static_cast<double>(f - e) * 1e-3);
      t_total.push_back(static_cast<double>(f - a) * 1e-3);
      wall_total.push_back(static_cast<double>(wall1 - wall0) * 1e-3);
    }
    (void)hal.Write(cmd);
    if (world->StepControlPeriod() != sim_hal::SimStatus::kOk) {
      std::fprintf(stderr, "aclm bench wbc: simulator fault at t = %.2f s\n", world->time());
      return 1;
    }
    if (truth.p_WB[2] < 0.25) {
      std::fprintf(stderr, "aclm bench wbc: the robot fell at t = %.2f s\n", world->time());
      return 1;
    }
  }
#if defined(ACLM_HAVE_ALLOC_COUNTER)
  aclm::testing::CountThisThread(false);
  const bool counted = aclm::testing::HooksInstalled();
#else
  const bool counted = false;
#endif

  firmware::BenchMeta meta;
  meta.robots = 1;
  meta.dt = world->control_period();
  meta.clock = "sim";
  meta.extra["scene"] = "one-robot-flat, trot in place";
  meta.extra["hqp_vars"] = std::to_string(wbc->diagnostics().num_vars) + " (trot), 43 (4 stance)";
  firmware::BenchReport report(meta);
  auto add = [&](const char* name, std::vector<double>& v) -> firmware::BenchResult& {
    firmware::BenchResult r;
    r.name = name;
    r.unit = "us";
    r.stats = firmware::Summarize(v);
    if (counted) r.allocations = allocs;
    r.tags["solver"] = "aclm-hqp";
    r.tags["metric"] = "thread_cpu";
    r.numbers["failed_cycles"] = static_cast<double>(failures);
    return report.Add(std::move(r));
  };
  add("wbc_model", t_model);
  add("wbc_build", t_build);
  add("wbc_hqp", t_hqp);
  add("wbc_ik", t_ik);
  firmware::BenchResult& total_row = add("wbc_total", t_total);
  const firmware::Summary wall = firmware::Summarize(wall_total);
  total_row.numbers["wall_median"] = wall.median;
  total_row.numbers["wall_p90"] = wall.p90;
  total_row.numbers["wall_p99"] = wall.p99;
  total_row.numbers["wall_max"] = wall.max;
  report.PrintTable();
  std::printf("failed cycles (fallback): %lld of %d; stance switches: %lld\n",
              static_cast<long long>(failures), o.cycles, static_cast<long long>(stance_changes));
  if (!o.json.empty()) report.WriteJson(o.json);
  if (!o.dump.empty()) {
    std::ofstream out(o.dump);
    if (!out) {
      std::fprintf(stderr, "aclm bench wbc: cannot write --dump-problems '%s'\n", o.dump.c_str());
      return 1;
    }
    out << nlohmann::ordered_json{{"sequence", dumped}}.dump() << "\n";
    std::printf("aclm bench wbc: %zu HQP problems written to %s\n", dumped.size(), o.dump.c_str());
  }
  return 0;
}

aclm::firmware::RunFn SetupBenchWbc(CLI::App& cmd) {
  auto o = std::make_shared<Options>();
  cmd.add_option("--json", o->json, "write results (DESIGN.md format)");
  cmd.add_option("--cycles", o->cycles, "timed WBC cycles")->capture_default_str();
  cmd.add_option("--warmup", o->warmup, "untimed cycles first (stand-up, first steps)")->capture_default_str();
  cmd.add_option("--dump-problems", o->dump, "write the HQP problems of some cycles as a sequence (docs/wbc.md)");
  cmd.add_option("--dump-from", o->dump_from, "first dumped cycle (warm-up included)")->capture_default_str();
  cmd.add_option("--dump-count", o->dump_count, "number of dumped cycles")->capture_default_str();
  return [o] { return RunBenchWbc(*o); };
}

ACLM_REGISTER_COMMAND("bench", "wbc", "Time one WBC cycle of a trotting robot (model, HQP, IK)",
                      SetupBenchWbc);

}  // namespace
