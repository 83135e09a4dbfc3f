// The robot loop (firmware/src/runtime/robot_loop.cc) alone: one robot of one-robot-flat on
// the simulated HAL, its cycle driven by the test (no threads, no supervisor, no MPC): the
// mode is set by hand, the test steps the physics. Every RunRobotCycle runs under the
// allocation guard, and the loop must do its work: stand up, publish its safety inputs and
// observation, log one row per cycle, never send a NaN.
#include "aclm/firmware/runtime/robot_loop.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "aclm/firmware/config/config.h"
#include "aclm/firmware/config/planner_setup.h"
#include "aclm/firmware/config/scene_setup.h"
#include "aclm/testing/alloc_guard.h"

namespace aclm::firmware {
namespace {

namespace est = control::estimation;

std::string SourceDir() {
  const char* s = std::getenv("ACLM_SOURCE_DIR");
  return s ? s : ".";
}

TEST(RobotLoop, StandsUpAndHoldsOnItsOwnWithoutAllocating) {
  const ConfigSearchPath search = ConfigSearchPath::ForThisProcess({SourceDir() + "/firmware/config"});
  const ResolvedScenario scenario = ResolveScenario(search, "one-robot-flat");
  const sim_hal::SceneSpec spec = MakeSceneSpec(scenario, 0.001);
  const std::unique_ptr<planning::Terrain> ground =
      MakePlannerTerrain(scenario.terrain, ScenarioExtent(scenario, 4.0));
  std::string error;
  std::unique_ptr<sim_hal::SimWorld> world = sim_hal::SimWorld::Create(spec, sim_hal::SimParams{}, &error);
  ASSERT_TRUE(world) << error;
  const std::string model_path = ResolveModelPath(scenario.robot);
  auto wbc_model = control::RobotModel::Load(model_path, &error);
  ASSERT_TRUE(wbc_model) << error;
  auto est_model = control::RobotModel::Load(model_path, &error);
  ASSERT_TRUE(est_model) << error;

  TelemetrySlots slots;
  std::atomic<std::int64_t> now_ns{-1};
  RobotLogRing log;
  auto L = std::make_unique<RobotLoop>();
  L->config.index = 0;
  L->config.robots = 1;
  L->config.sim = true;
  L->config.period_ns = static_cast<std::int64_t>(std::llround(world->control_period() * 1e9));
  L->config.sample.mass = wbc_model->total_mass();
  L->config.ground = ground.get();
  BlackBoxRing<WbcRecord> box(BlackBox::CapacityFor(2'000'000));
  L->links = RobotLoopLinks{&slots, &now_ns, &log, &box};
  control::WbcSettings ws;
  ws.control_period = static_cast<double>(L->config.period_ns) * 1e-9;
  est::StateEstimatorParams ep;
  ep.nominal_dt = ws.control_period;
  L->wbc = std::make_unique<control::Wbc>(std::move(wbc_model), ws);
  L->estimator = std::make_unique<est::StateEstimator>(std::move(est_model), ep);
  L->plan = std::make_unique<control::Plan>();
  L->sim_hal = std::make_unique<sim_hal::SimRobotHal>(world.get(), 0);
  L->hal = L->sim_hal.get();
  ASSERT_EQ(L->hal->Activate(), hal::HalStatus::kOk);
  (void)L->hal->Read(&L->state);
  world->CalcRobotTruth(0, &L->truth);
  const sim_hal::RobotPlacement& pl = spec.robots[0];
  ASSERT_EQ(L->estimator->Initialize(L->state, pl.x, pl.y, pl.ground_z + 0.04), est::EstimatorStatus::kOk);
  L->estimate = L->estimator->estimate();
  est::ToBaseState(L->estimate, &L->base);
  L->io->truth_in.Write(L->truth);
  ComputeNominal(L.get());
  StandReference(*L, L->config.sample.mass, L->nominal.p_com, &L->hold);
  L->ref = L->hold;

  // 0.1 s of damping, then stand up (0.5 s ramp) and stay 0.2 s.
  constexpr int kCycles = 400;
  std::int64_t allocations = 0;
  bool stood_up = false;
  for (int k = 0; k < kCycles; ++k) {
    const Mode m = k < 50 ? Mode::kDamping : Mode::kStandUp;
    L->io->mode.store(static_cast<std::uint8_t>(m));
    {
      testing::AllocGuard guard;
      RunRobotCycle(L.get());
      allocations += guard.allocations();
    }
    (void)L->io->safety_out.Update();
    const RobotSafetyInputs& si = L->io->safety_out.Read();
    EXPECT_TRUE(si.finite) << "cycle " << k;
    EXPECT_TRUE(si.hal_active) << "cycle " << k;
    stood_up = stood_up || si.stand_up_done;
    ASSERT_EQ(world->StepControlPeriod(), sim_hal::SimStatus::kOk) << "cycle " << k;
    world->CalcRobotTruth(0, &L->io->truth_in.WriteSlot());
    L->io->truth_in.Publish();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(L->iterations, kCycles);
  EXPECT_TRUE(stood_up);
  EXPECT_EQ(L->summary.nan_commands, 0);
  EXPECT_EQ(L->summary.wbc_fallbacks, 0);
  EXPECT_EQ(L->summary.hal_errors, 0);
  EXPECT_EQ(now_ns.load(), (kCycles - 1) * L->config.period_ns);
  EXPECT_EQ(log.size(), static_cast<std::size_t>(kCycles));
  // The black box holds every cycle (its ring covers 10 s), in order, the last one with this
  // cycle's reading, a finite command and no fault bit.
  std::vector<WbcRecord> recs(box.capacity());
  ASSERT_EQ(box.Snapshot(recs.data()), static_cast<std::size_t>(kCycles));
  for (int k = 0; k < kCycles; ++k) {
    EXPECT_EQ(recs[static_cast<std::size_t>(k)].cycle, k);
    EXPECT_EQ(recs[static_cast<std::size_t>(k)].t_ns, k * L->config.period_ns);
  }
  const WbcRecord& last = recs[kCycles - 1];
  EXPECT_EQ(last.mode, static_cast<std::int32_t>(Mode::kStandUp));
  EXPECT_EQ(last.faults, 0u);
  EXPECT_FLOAT_EQ(last.q[2], static_cast<float>(L->state.joints[2].q));
  EXPECT_FLOAT_EQ(last.cmd_tau[2], static_cast<float>(L->cmd.joints[2].tau_ff));
  EXPECT_NEAR(last.est_p[2], L->estimate.p_WB.z(), 1e-6);
  EXPECT_EQ(recs[0].mode, static_cast<std::int32_t>(Mode::kDamping));
  // Standing: the trunk is up near its nominal height and level, tracked by the estimate.
  world->CalcRobotTruth(0, &L->truth);
  EXPECT_NEAR(L->truth.p_WB[2], L->estimate.p_WB.z(), 0.02);
  EXPECT_GT(L->truth.p_WB[2], 0.35);
  (void)L->io->observed_out.Update();
  EXPECT_EQ(L->io->observed_out.Read().stamp_ns, now_ns.load());
  EXPECT_NEAR(L->io->observed_out.Read().p_WB[2], L->base.p_WB.z(), 1e-12);

  // Its own hold: told to carry, on one plan and then none (no supervisor here to hold the
  // team). The plan has no nodes, so the loop keeps its stand reference either way; what
  // changes is the mode it acts in: ready from the first cycle whose plan is more than
  // own_hold_after_ns older than the state it was made from, until the mode it is told
  // leaves carry.
  const std::int64_t period = L->config.period_ns;
  L->config.own_hold_after_ns = 200'000'000;
  const std::int64_t plan_at = now_ns.load() + period;  // the next cycle's run time
  {
    RobotPlanMsg& pm = L->io->plan_in.WriteSlot();
    pm.stamp_ns = plan_at;
    pm.nodes = 0;
    pm.own_slice = false;
    L->io->plan_in.Publish();
  }
  int held_at = -1;
  allocations = 0;
  const auto cycle = [&](Mode m) {
    L->io->mode.store(static_cast<std::uint8_t>(m));
    {
      testing::AllocGuard guard;
      RunRobotCycle(L.get());
      allocations += guard.allocations();
    }
    ASSERT_EQ(world->StepControlPeriod(), sim_hal::SimStatus::kOk);
    world->CalcRobotTruth(0, &L->io->truth_in.WriteSlot());
    L->io->truth_in.Publish();
  };
  for (int k = 0; k < 150; ++k) {
    cycle(Mode::kCarry);
    if (held_at < 0 && L->own_hold) held_at = k;
  }
  EXPECT_EQ(allocations, 0);
  ASSERT_TRUE(L->have_plan);
  EXPECT_EQ(held_at, 101);  // 101 periods of 2 ms: the first age above 0.2 s
  EXPECT_EQ(L->summary.own_holds, 1);
  EXPECT_EQ(L->own_hold_at_ns.load(), plan_at + 101 * period);
  EXPECT_EQ(L->own_hold_age_ns.load(), 101 * period);
  ASSERT_EQ(box.Snapshot(recs.data()), box.capacity() < 550 ? box.capacity() : static_cast<std::size_t>(550));
  EXPECT_EQ(recs[400 + 100].mode, static_cast<std::int32_t>(Mode::kCarry));
  EXPECT_EQ(recs[400 + 101].mode, static_cast<std::int32_t>(Mode::kReady));
  EXPECT_EQ(recs[549].mode, static_cast<std::int32_t>(Mode::kReady));
  // The mode it is told leaves carry (the supervisor's hold arrives): its own hold ends; told
  // to carry again on the same stale plan, it holds again at once.
  cycle(Mode::kReady);
  EXPECT_FALSE(L->own_hold);
  cycle(Mode::kCarry);
  EXPECT_TRUE(L->own_hold);
  EXPECT_EQ(L->summary.own_holds, 2);
  EXPECT_EQ(L->summary.nan_commands, 0);
  EXPECT_EQ(L->summary.wbc_fallbacks, 0);
  // Team time (a part off the bus): the run time is the HAL's stamp less the origin and the
  // shift its monitor slews; under the allocation guard, one period on less the shift.
  std::atomic<std::int64_t> shift{0};
  L->links.time_shift_ns = &shift;
  const std::int64_t before = now_ns.load();
  shift.store(300'000);  // 0.3 ms: this computer's clock moved ahead of the coordinator's
  cycle(Mode::kReady);
  EXPECT_EQ(now_ns.load(), before + period - 300'000);
  EXPECT_EQ(allocations, 0);
  // The robot still stands.
  world->CalcRobotTruth(0, &L->truth);
  EXPECT_GT(L->truth.p_WB[2], 0.35);
}

}  // namespace
}  // namespace aclm::firmware
