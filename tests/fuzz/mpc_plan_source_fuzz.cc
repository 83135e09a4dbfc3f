// The distributed MPC plan source (firmware/src/plan/mpc_plan_source.cc) on fuzzed
// observations and goals, for the two-robots-flat-box scenario. The source (its workspaces
// and mpc-robot-<i> workers) is made once per process: every input continues from the state
// the previous one left, so a failure is replayed with the inputs before it (libFuzzer keeps
// them) or shows up from the seed corpus alone. Each input is a script of up to 8 solves:
// the standing team with small noise, a NaN in one field, a robot or hand moved far (metres,
// radians), the clock jumping or standing still, and goals inside the command validator's
// bounds (what an accepted ACLM_GOAL can carry).
// Properties: a plan reported kOk is finite (PlanFinite, what the runtime requires to publish);
// an observation with a NaN or Inf anywhere fails ObservationFinite (the runtime's guard: such
// an observation never reaches the source — the source's own checks miss some fields, see
// docs/reliability.md); it recovers: after the script, clean observations of the standing team
// give a kOk plan within 5 solves.
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>

#include "aclm/firmware/plan/mpc_plan_source.h"
#include "fuzz_bytes.h"
#include "fuzz_check.h"

namespace {

using namespace ::aclm::firmware;
namespace planning = ::aclm::planning;
namespace control = ::aclm::control;

using ::aclm::fuzz::Bytes;

struct World {
  std::unique_ptr<PlanSource> source;
  PlanObservation standing;  // the team at its formation, t = 0
  std::unique_ptr<control::Plan> plan = std::make_unique<control::Plan>();
  PayloadPlan payload;
  PlanSolveInfo info;
  double t = 0.0;  // the gait clock, s (only moves forward on clean solves)
};

World& TheWorld() {
  static World* w = [] {
    auto* world = new World;
    const ConfigSearchPath search({ACLM_FUZZ_CONFIG_DIR}, "");
    PlannerScene scene = MakePlannerScene(ResolveScenario(search, "two-robots-flat-box"), planning::SolverKind::kDistributed);
    const planning::TeamSetup st = scene.setup;
    std::array<control::RobotNominal, 2> nominal{};
    PlanObservation& obs = world->standing;
    obs.robots = 2;
    planning::PayloadState x0;
    planning::PayloadReferenceAt(st.team, st.reference, *st.terrain, 0.0, &x0);
    for (int i = 0; i < 2; ++i) {
      planning::RobotOcpState x;
      planning::RobotReferenceAt(st.team, i, st.reference, *st.terrain, 0.0, &x);
      ObservedRobot& r = obs.robot[static_cast<std::size_t>(i)];
      const planning::Vec3 hand = planning::HandlePosition(st.team.payload, x0, i);
      for (int a = 0; a < 3; ++a) {
        const auto k = static_cast<std::size_t>(a);
        r.p_WCom[k] = x(a);
        r.p_WB[k] = x(a);
        r.ypr[k] = x(6 + a);
        r.p_WHand[k] = hand(a);
        for (int f = 0; f < 4; ++f) r.p_WFoot[static_cast<std::size_t>(f)][k] = x(12 + 3 * f + a) + (a == 2 ? 0.04 : 0.0);
      }
      nominal[static_cast<std::size_t>(i)].p_com = x.head<3>();
      nominal[static_cast<std::size_t>(i)].p_hand = hand;
    }
    std::string error;
    world->source = MakeMpcPlanSource(std::move(scene), MpcSourceSettings{}, nominal.data(), 2, &error);
    FUZZ_CHECK(world->source != nullptr, "MakeMpcPlanSource: %s", error.c_str());
    return world;
  }();
  return *w;
}

PlanSourceStatus Solve(World& w, PlanObservation obs, double t) {
  obs.t = t;
  obs.stamp_ns = static_cast<std::int64_t>(t * 1e9);
  const PlanSourceStatus st = w.source->Compute(obs, w.plan.get(), &w.payload, &w.info);
  if (st == PlanSourceStatus::kOk) {
    FUZZ_CHECK(PlanFinite(*w.plan, w.payload), "a plan reported kOk is not finite (t = %.3f)", t);
  }
  return st;
}

double* Field(PlanObservation* obs, std::uint8_t which) {
  ObservedRobot& r = obs->robot[which % 2];
  const auto a = static_cast<std::size_t>((which >> 1) % 3);
  switch ((which >> 3) % 6) {
    case 0: return &r.p_WCom[a];
    case 1: return &r.ypr[a];
    case 2: return &r.v_WCom[a];
    case 3: return &r.p_WHand[a];
    case 4: return &r.p_WFoot[(which >> 5) % 4][a];
    default: return &r.R_WHand[(which >> 4) % 9];
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  World& w = TheWorld();
  Bytes in(data, size);
  for (int step = 0; step < 8 && !in.empty(); ++step) {
    const std::uint8_t op = in.U8();
    PlanObservation obs = w.standing;
    switch ((op & 0x0F) % 6) {  // the high bits are flags of some cases
      case 0:  // the standing team, a little noise
        for (int k = 0; k < 4; ++k) *Field(&obs, in.U8()) += in.Signed(0.02);
        w.t += 0.01;
        (void)Solve(w, obs, w.t);
        break;
      case 1: {  // a NaN or Inf in one field: the runtime's guard keeps it from the source
        const std::uint8_t which = in.U8();
        *Field(&obs, which) = (op & 0x80) ? std::numeric_limits<double>::infinity() : std::nan("");
        FUZZ_CHECK(!ObservationFinite(obs), "ObservationFinite passes a non-finite field %d", which);
        break;
      }
      case 2:  // a robot, a hand or a foot moved far, or tilted
        for (int k = 0; k < 2; ++k) *Field(&obs, in.U8()) += in.Signed(3.0);
        w.t += 0.01;
        (void)Solve(w, obs, w.t);
        break;
      case 3:  // the clock stands still, or jumps ahead
        if (op & 0x40) w.t += in.Unit() * 5.0;
        (void)Solve(w, obs, w.t);
        break;
      case 4: {  // a goal an accepted ACLM_GOAL can carry (CommandLimits' defaults)
        const std::array<double, 3> goal{in.Signed(50.0), in.Signed(50.0), 0.2 + in.Unit() * 1.8};
        (void)w.source->SetGoal(goal, in.Signed(6.28), in.Unit(), w.t);
        w.t += 0.01;
        (void)Solve(w, obs, w.t);
        break;
      }
      default:  // the yaw of both robots turned (unwrapped far from the reference)
        obs.robot[0].ypr[0] += in.Signed(20.0);
        obs.robot[1].ypr[0] += in.Signed(20.0);
        w.t += 0.01;
        (void)Solve(w, obs, w.t);
        break;
    }
  }
  // Recovery from whatever the script did: the standing team, the goal where it started.
  (void)w.source->SetGoal({w.standing.robot[0].p_WHand[0] * 0.5 + w.standing.robot[1].p_WHand[0] * 0.5, 0.0, 0.8}, 0.0,
                          0.0, w.t);
  bool ok = false;
  for (int k = 0; k < 5 && !ok; ++k) {
    w.t += 0.01;
    ok = Solve(w, w.standing, w.t) == PlanSourceStatus::kOk;
  }
  FUZZ_CHECK(ok, "no plan from the standing team within 5 solves after the script (t = %.2f)", w.t);
  return 0;
}
