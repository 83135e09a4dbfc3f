// aclm-sim-scene: builds a built-in scene, writes its MJCF (opens in MuJoCo's viewer:
// `simulate FILE.xml`, keyframe "init"), renders it to PNG and times the physics step.
//
//   aclm-sim-scene --scene two-robots-flat-box [--xml OUT.xml] [--png OUT.png]
//                  [--settle S] [--time-steps N]
// --settle holds every robot's initial posture with joint PD for S seconds first.
// --time-steps reports the median and p99 wall time of one control period (2 physics steps)
// over N periods, measured with CLOCK_MONOTONIC (a tool, not a pass/fail test).
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include "aclm/sim_hal/render.h"
#include "aclm/sim_hal/sim_robot_hal.h"
#include "aclm/sim_hal/sim_world.h"

namespace {

std::int64_t NowNs() {
  timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1000000000 + t.tv_nsec;
}

int Usage() {
  std::fprintf(stderr,
               "usage: aclm-sim-scene --scene NAME [--xml OUT.xml] [--png OUT.png] "
               "[--settle S] [--time-steps N]\nscenes:");
  for (const std::string& n : aclm::sim_hal::BuiltinSceneNames()) std::fprintf(stderr, " %s", n.c_str());
  std::fprintf(stderr, "\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace aclm;
  std::string scene = "two-robots-flat-box", xml_out, png_out;
  double settle = 0.0;
  int time_steps = 0;
  for (int a = 1; a < argc; ++a) {
    const std::string k = argv[a];
    if (a + 1 >= argc) return Usage();
    const char* v = argv[++a];
    if (k == "--scene") scene = v;
    else if (k == "--xml") xml_out = v;
    else if (k == "--png") png_out = v;
    else if (k == "--settle") settle = std::atof(v);
    else if (k == "--time-steps") time_steps = std::atoi(v);
    else return Usage();
  }
  sim_hal::SceneSpec spec;
  if (!sim_hal::MakeBuiltinScene(scene, &spec)) {
    std::fprintf(stderr, "unknown scene '%s'\n", scene.c_str());
    return Usage();
  }
  std::string error;
  std::unique_ptr<sim_hal::SimWorld> w = sim_hal::SimWorld::Create(spec, {}, &error);
  if (!w) {
    std::fprintf(stderr, "%s\n", error.c_str());
    return 1;
  }
  std::printf("scene %s: %d robot(s), nq %d, nv %d, nu %d, nconmax %d, njmax %d, hand error %.2g m\n",
              scene.c_str(), w->robots(), w->model()->nq, w->model()->nv, w->model()->nu,
              w->model()->nconmax, w->model()->njmax, w->initial_hand_error());
  if (!xml_out.empty()) {
    if (!w->WriteSceneXml(xml_out, &error)) {
      std::fprintf(stderr, "%s\n", error.c_str());
      return 1;
    }
    std::printf("wrote %s\n", xml_out.c_str());
  }
  std::vector<sim_hal::SimRobotHal> hals;
  std::vector<hal::RobotCommand> cmds;
  for (int i = 0; i < w->robots(); ++i) {
    hals.emplace_back(w.get(), i);
    (void)hals.back().Activate();
    hal::RobotState s;
    (void)hals.back().Read(&s);
    hal::RobotCommand c;
    for (int j = 0; j < hal::kJoints; ++j) {
      const bool leg = j < hal::kLegJoints;
      c.joints[static_cast<size_t>(j)] = {s.joints[static_cast<size_t>(j)].q, 0.0,
                                          leg ? 600.0 : 300.0, leg ? 10.0 : 5.0, 0.0};
    }
    cmds.push_back(c);
  }
  auto period = [&] {
    for (size_t i = 0; i < hals.size(); ++i) (void)hals[i].Write(cmds[i]);
    return w->StepControlPeriod();
  };
  const int settle_periods = static_cast<int>(settle / w->control_period());
  for (int k = 0; k < settle_periods; ++k) {
    if (period() != sim_hal::SimStatus::kOk) {
      std::fprintf(stderr, "fault while settling: %s\n", sim_hal::ToString(w->last_fault()));
      return 1;
    }
  }
  if (time_steps > 0) {
    std::vector<double> us;
    us.reserve(static_cast<size_t>(time_steps));
    for (int k = 0; k < time_steps; ++k) {
      const std::int64_t t0 = NowNs();
      (void)period();
      us.push_back(1e-3 * static_cast<double>(NowNs() - t0));
    }
    std::sort(us.begin(), us.end());
    std::printf("control period (%d physics steps + HAL I/O), %d robot(s): median %.1f us, p99 %.1f us, max %.1f us over %d\n",
                w->params().control_decimation, w->robots(), us[us.size() / 2],
                us[static_cast<size_t>(0.99 * static_cast<double>(us.size() - 1))], us.back(), time_steps);
  }
  if (!png_out.empty()) {
    sim_hal::RenderOptions opt;
    if (!sim_hal::RenderToPng(w->model(), w->data(), opt, png_out, &error)) {
      std::fprintf(stderr, "%s\n", error.c_str());
      return 1;
    }
    std::printf("wrote %s\n", png_out.c_str());
  }
  return 0;
}
