#include "aclm/firmware/plan/plan_run.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "aclm/base/periodic_timer.h"
#include "aclm/planning/kinematic_sim.h"

namespace aclm::firmware {
namespace {

using planning::kFeet;
using planning::RobotDims;

double Wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

void Append(std::string* h, const std::string& s) {
  if (!h->empty()) h->push_back(',');
  *h += s;
}

// roll, pitch, yaw of θ = [yaw, pitch, roll] (ZYX).
void PrintPose(std::FILE* f, const double* r, const double* theta) {
  std::fprintf(f, ",%.6f,%.6f,%.6f,%.6f,%.6f,%.6f", r[0], r[1], r[2], theta[2], theta[1], theta[0]);
}

}  // namespace

std::string PlanCsvHeader(int robots) {
  std::string h;
  for (const char* c : {"t", "solve_index", "p0_x", "p0_y", "p0_z", "p0_roll", "p0_pitch", "p0_yaw", "v0_x", "v0_y",
                        "v0_z", "l0_x", "l0_y", "l0_z"})
    Append(&h, c);
  const char* xyz[] = {"x", "y", "z"};
  for (int i = 1; i <= robots; ++i) {
    const std::string r = "r" + std::to_string(i);
    for (const char* c : {"_x", "_y", "_z", "_roll", "_pitch", "_yaw"}) Append(&h, r + c);
    for (const char* a : xyz) Append(&h, "fh" + std::to_string(i) + "_" + a);
    for (const char* a : xyz) Append(&h, "th" + std::to_string(i) + "_" + a);
    for (const char* a : xyz) Append(&h, "fbar" + std::to_string(i) + "_" + a);
    for (const char* a : xyz) Append(&h, "tbar" + std::to_string(i) + "_" + a);
    for (int j = 1; j <= kFeet; ++j) {
      const std::string ij = std::to_string(i) + std::to_string(j);
      for (const char* a : xyz) Append(&h, "foot" + ij + "_" + a);
      for (const char* a : xyz) Append(&h, "f" + ij + "_" + a);
      Append(&h, "contact" + ij);
    }
  }
  for (const char* c : {"residual", "admm_iters", "solve_ms", "critical_path_ms", "ref_x", "ref_y", "ref_z",
                        "residual_paper", "residual_rss", "residual_peak_node", "residual_peak"})
    Append(&h, c);
  return h;
}

PlanRunResult RunPlan(const PlannerScene& scene, const PlanRunOptions& o) {
  std::string error;
  auto planner = planning::MakeTeamPlanner(scene.setup, &error);
  if (!planner) throw ConfigError("planner: " + error);
  const planning::TeamSetup& st = scene.setup;
  const int R = st.team.robots;
  planning::KinematicSim::Settings sim_settings;
  sim_settings.perceptive = st.constraints.perceptive;
  planning::KinematicSim sim(st.team, st.terrain, st.gait, st.reference, sim_settings);
  sim.ResetToReference(0.0);
  if (o.start_reference != nullptr) {
    planning::KinematicSim start(st.team, st.terrain, st.gait, *o.start_reference, sim_settings);
    sim.mutable_payload() = start.payload();
    for (int i = 0; i < R; ++i) sim.mutable_robot(i) = start.robot(i);
  }
  if (o.seed != 0) {
    std::mt19937_64 rng(o.seed);
    std::uniform_real_distribution<double> u(-o.start_perturbation, o.start_perturbation);
    planning::PayloadState& x0 = sim.mutable_payload();
    x0(0) += u(rng);
    x0(1) += u(rng);
    x0(6) += u(rng);
    for (int i = 0; i < R; ++i) {
      planning::RobotOcpState& x = sim.mutable_robot(i);
      const double dx = u(rng), dy = u(rng);
      x(0) += dx;
      x(1) += dy;
      x(6) += u(rng);
      for (int j = 0; j < kFeet; ++j) {  // feet move with the trunk
        x(RobotDims::kP + 3 * j) += dx;
        x(RobotDims::kP + 3 * j + 1) += dy;
      }
    }
  }
  PlanRunResult res;
  res.robots = R;
  res.tolerance = st.admm.tolerance;
  const double duration = o.duration >= 0.0 ? o.duration : scene.duration;
  const double period = scene.mpc_period;
  const int steps_per_period = std::max(1, static_cast<int>(std::lround(period / 1e-3)));
  const double h = period / steps_per_period;
  const int periods = static_cast<int>(std::ceil(duration / period - 1e-9));
  res.solve_t.reserve(static_cast<std::size_t>(periods));
  res.wall_ms.reserve(static_cast<std::size_t>(periods));
  res.critical_path_ms.reserve(static_cast<std::size_t>(periods));
  res.contexts_ms.reserve(static_cast<std::size_t>(periods));
  res.residual.reserve(static_cast<std::size_t>(periods));
  res.residual_paper.reserve(static_cast<std::size_t>(periods));
  res.residual_rss.reserve(static_cast<std::size_t>(periods));
  res.admm_iterations.reserve(static_cast<std::size_t>(periods));
  res.riccati_gflops.reserve(static_cast<std::size_t>(periods));
  if (o.log != nullptr) std::fprintf(o.log, "%s\n", PlanCsvHeader(R).c_str());
  planning::TeamMeasurement m;
  std::array<planning::RobotOcpInput, planning::kMaxRobots> next{};
  int solve_index = -1;
  double next_progress = 1.0;
  for (int p = 0; p < periods; ++p) {
    m.t = sim.time();
    m.payload = sim.payload();
    for (int i = 0; i < R; ++i) m.robot[static_cast<std::size_t>(i)] = sim.robot(i);
    const planning::AdmmStatus status = planner->Solve(m);
    ++solve_index;
    const planning::TeamPlanStats& ps = planner->stats();
    const planning::AdmmStats& as = ps.admm;
    res.solve_t.push_back(m.t);
    res.wall_ms.push_back(static_cast<double>(ps.wall_ns) * 1e-6);
    res.critical_path_ms.push_back(static_cast<double>(ps.critical_path_ns) * 1e-6);
    res.contexts_ms.push_back(static_cast<double>(ps.contexts_ns) * 1e-6);
    res.residual.push_back(as.residual);
    res.residual_paper.push_back(as.residual_paper);
    res.residual_rss.push_back(as.residual_root_sum_squares);
    res.admm_iterations.push_back(as.iterations);
    if (status == planning::AdmmStatus::kSubproblemFailed) ++res.failures;
    const planning::RiccatiReport rr = planner->RobotRiccati();
    if (rr.ns > 0) res.riccati_gflops.push_back(rr.flops / static_cast<double>(rr.ns));
    res.riccati_mflop = rr.flops * 1e-6;
    for (int i = 0; i < R; ++i) next[static_cast<std::size_t>(i)] = planner->RobotU(i, 0);
    double latency = o.wall_clock ? static_cast<double>(ps.wall_ns) * 1e-9 : scene.latency;
    if (latency > period) {
      ++res.overruns;
      latency = period;
    }
    const int latency_steps = static_cast<int>(std::lround(latency / h));
    for (int s = 0; s < steps_per_period; ++s) {
      if (s == latency_steps) {
        for (int i = 0; i < R; ++i) sim.HoldInput(i, next[static_cast<std::size_t>(i)]);
      }
      sim.Advance(h);
      // Tracking of the payload's reference.
      planning::PayloadState ref;
      planning::PayloadReferenceAt(st.team, st.reference, *st.terrain, sim.time(), &ref);
      res.max_tracking_error =
          std::max(res.max_tracking_error, (sim.payload().segment<3>(0) - ref.segment<3>(0)).norm());
      if (o.log != nullptr) {
        std::FILE* f = o.log;
        const planning::PayloadState& x0 = sim.payload();
        std::fprintf(f, "%.4f,%d", sim.time(), solve_index);
        PrintPose(f, x0.data(), x0.data() + 6);
        std::fprintf(f, ",%.6f,%.6f,%.6f,%.6f,%.6f,%.6f", x0(3), x0(4), x0(5), x0(9), x0(10), x0(11));
        for (int i = 0; i < R; ++i) {
          const planning::RobotOcpState& x = sim.robot(i);
          const planning::RobotOcpInput& u = sim.applied(i);
          PrintPose(f, x.data(), x.data() + RobotDims::kTheta);
          for (int a = 0; a < 6; ++a) std::fprintf(f, ",%.5f", u(RobotDims::kFh + a));
          const planning::TeamPlanner::Wrench wb = planner->PayloadWrench(i, 0);
          for (int a = 0; a < 6; ++a) std::fprintf(f, ",%.5f", wb(a));
          const planning::ContactMode planned = planner->RobotMode(i, 0);
          for (int j = 0; j < kFeet; ++j) {
            const int ip = RobotDims::kP + 3 * j, iff = RobotDims::kF + 3 * j;
            std::fprintf(f, ",%.5f,%.5f,%.5f,%.4f,%.4f,%.4f,%d", x(ip), x(ip + 1), x(ip + 2), u(iff), u(iff + 1),
                         u(iff + 2), planning::InStance(planned, j) ? 1 : 0);
          }
        }
        std::fprintf(f, ",%.6e,%d,%.4f,%.4f,%.6f,%.6f,%.6f,%.6e,%.6e,%d,%.6e\n", as.residual, as.iterations,
                     static_cast<double>(ps.wall_ns) * 1e-6, static_cast<double>(ps.critical_path_ns) * 1e-6,
                     ref(0), ref(1), ref(2), as.residual_paper, as.residual_root_sum_squares, as.residual_peak_node,
                     as.residual_peak);
      }
    }
    if (o.progress && sim.time() + 1e-9 >= next_progress) {
      next_progress += 1.0;
      const planning::PayloadState& x0 = sim.payload();
      std::printf("t = %5.1f s  payload (%6.3f, %6.3f, %5.3f) m yaw %6.1f deg  residual %.2e  solve %.2f ms "
                  "(critical path %.2f ms)\n",
                  sim.time(), x0(0), x0(1), x0(2), x0(6) * 180.0 / 3.14159265358979323846, as.residual,
                  static_cast<double>(ps.wall_ns) * 1e-6, static_cast<double>(ps.critical_path_ns) * 1e-6);
      std::fflush(stdout);
    }
  }
  const planning::PayloadState& x0 = sim.payload();
  res.goal_position_error = (x0.segment<3>(0) - scene.goal.position).norm();
  res.goal_yaw_error = std::abs(Wrap(x0(6) - scene.goal.yaw));
  res.solves = solve_index + 1;
  return res;
}

ResolvedScenario FindScenario(const ConfigSearchPath& search, int robots, const std::string& terrain) {
  std::vector<ResolvedScenario> found;
  for (const std::string& name : search.List("scenarios")) {
    ResolvedScenario s = ResolveScenario(search, name);
    if (s.scenario.robots == robots && s.scenario.terrain == terrain && !s.payload.name.empty())
      found.push_back(std::move(s));
  }
  if (found.empty()) {
    throw ConfigError("no scenario with " + std::to_string(robots) + " robots on terrain '" + terrain +
                      "' (aclm plan --list-scenarios)");
  }
  for (ResolvedScenario& s : found)
    if (s.scenario.name.find("-" + terrain + "-") != std::string::npos) return s;
  return found.front();
}

double ResidualWithinTolerance(const PlanRunResult& r, const std::vector<double>& residual, double skip_s) {
  int n = 0, ok = 0;
  for (std::size_t k = 0; k < residual.size() && k < r.solve_t.size(); ++k) {
    if (r.solve_t[k] < skip_s) continue;
    ++n;
    ok += residual[k] < r.tolerance ? 1 : 0;
  }
  return n > 0 ? static_cast<double>(ok) / n : 0.0;
}

double ResidualWithinTolerance(const PlanRunResult& r, double skip_s) {
  return ResidualWithinTolerance(r, r.residual, skip_s);
}

}  // namespace aclm::firmware
