// The run log of the runtime (runtime/run_log.h, docs/runtime.md).
#include "aclm/firmware/runtime/run_log.h"

#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>

#include "aclm/base/periodic_timer.h"
#include "aclm/firmware/runtime/pose.h"
#include "aclm/firmware/experiment/tool_script.h"

namespace aclm::firmware {

namespace {

void WriteCsvHeader(std::FILE* f, int first, int robots, bool payload) {
  std::fprintf(f, "t");
  for (int i = first; i < first + robots; ++i) {
    std::fprintf(f,
                 ",r%d_true_x,r%d_true_y,r%d_true_z,r%d_true_roll,r%d_true_pitch,r%d_true_yaw"
                 ",r%d_true_vx,r%d_true_vy,r%d_true_vz"
                 ",r%d_est_x,r%d_est_y,r%d_est_z,r%d_est_roll,r%d_est_pitch,r%d_est_yaw"
                 ",r%d_mode,r%d_wbc_status,r%d_est_status,r%d_base_err,r%d_base_rot_err",
                 i, i, i, i, i, i, i, i, i, i, i, i, i, i, i, i, i, i, i, i);
    for (int f2 = 0; f2 < hal::kFeet; ++f2) std::fprintf(f, ",r%d_foot%d_err", i, f2);
    std::fprintf(f, ",r%d_hand_err,r%d_ref_vx,r%d_ref_vy,r%d_ref_vz", i, i, i, i);
    std::fprintf(f,
                 ",r%d_f_plan_x,r%d_f_plan_y,r%d_f_plan_z,r%d_tau_plan_x,r%d_tau_plan_y"
                 ",r%d_tau_plan_z,r%d_f_act_x,r%d_f_act_y,r%d_f_act_z,r%d_tau_act_x,r%d_tau_act_y"
                 ",r%d_tau_act_z,r%d_overruns",
                 i, i, i, i, i, i, i, i, i, i, i, i, i);
    for (int f2 = 0; f2 < hal::kFeet; ++f2) {
      std::fprintf(f, ",r%d_foot%d_x,r%d_foot%d_y,r%d_foot%d_z,r%d_foot%d_ref_z,r%d_foot%d_stance", i, f2, i, f2, i,
                   f2, i, f2, i, f2);
      std::fprintf(f, ",r%d_foot%d_est_weight,r%d_foot%d_touch", i, f2, i, f2);
    }
    std::fprintf(f, ",r%d_joint_margin,r%d_margin_joint", i, i);
  }
  std::fprintf(f, ",payload_plan_x,payload_plan_y,payload_plan_z,payload_plan_yaw,payload_plan_pitch,payload_plan_roll");
  if (payload) std::fprintf(f, ",payload_x,payload_y,payload_z,payload_roll,payload_pitch,payload_yaw");
  std::fprintf(f, "\n");
}

}  // namespace

RunLog::~RunLog() { CloseCsv(); }

bool RunLog::Open(const RunLogConfig& config, std::string* error) {
  config_ = config;
  // The per-cycle rows feed the run's statistics (payload tracking vs plan) with or without
  // a CSV log.
  if (config_.rows == nullptr) config_.robots = 0;
  if (config_.first_robot < 0 || config_.first_robot + config_.robots > hal::kMaxRobots) {
    *error = "run log: robots " + std::to_string(config_.first_robot) + "+" + std::to_string(config_.robots) +
             " outside the team's " + std::to_string(hal::kMaxRobots);
    return false;
  }
  if (config_.record_series) series_.Reserve(config_.series_periods);
  if (!config_.csv.empty()) {
    csv_ = std::fopen(config_.csv.c_str(), "w");
    if (!csv_) {
      *error = "--log '" + config_.csv + "' cannot be written: " + std::strerror(errno);
      return false;
    }
    csv_buffer_ = std::make_unique<char[]>(kCsvBufferBytes);
    (void)std::setvbuf(csv_, csv_buffer_.get(), _IOFBF, kCsvBufferBytes);
    WriteCsvHeader(csv_, config_.first_robot, config_.robots, config_.payload);
  }
  return true;
}

void RunLog::CloseCsv() {
  if (csv_) std::fclose(csv_);
  csv_ = nullptr;
}

void RunLog::Flush() {
  if (csv_) std::fflush(csv_);
}

namespace {
// The row of a robot whose process is gone, for the cycle of `live` (another robot's row):
// every value NaN (the step codes −1), its mode kLostRobotMode; the cycle, its time and the
// payload's plan (the cycle's, not the robot's) from `live`.
void LostRow(const RobotLogRow& live, RobotLogRow* out) noexcept {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  RobotLogRow r;
  r.cycle = live.cycle;
  r.t = live.t;
  r.payload_plan = live.payload_plan;
  r.truth.fill(nan);
  r.truth_v.fill(nan);
  r.estimate.fill(nan);
  r.mode = kLostRobotMode;
  r.wbc_status = r.est_status = -1;
  r.base_err = r.base_rot_err = r.hand_err = r.joint_margin = nan;
  r.foot_err.fill(nan);
  r.ref_v.fill(nan);
  r.wrench_plan.fill(nan);
  r.wrench_act.fill(nan);
  r.overruns = -1;
  for (auto& f : r.foot) f.fill(nan);
  r.foot_ref_z.fill(nan);
  r.est_weight.fill(nan);
  r.stance.fill(-1);
  r.touch.fill(-1);
  r.margin_joint = -1;
  *out = r;
}
}  // namespace

void RunLog::Drain() {
  // Merge one row per robot (and the payload's) per cycle, in cycle order.
  if (config_.robots <= 0) return;
  RunLogPorts& in = *config_.rows;
  const bool payload_rows = config_.payload && config_.payload_ring;
  // Row k of a cycle is robot first_robot + k's.
  const auto ring = [&](int k) -> RobotLogRing& { return in.robot[static_cast<std::size_t>(config_.first_robot + k)]; };
  const auto lost = [&](int k) {
    return config_.lost != nullptr &&
           config_.lost[static_cast<std::size_t>(config_.first_robot + k)].load(std::memory_order_acquire);
  };
  for (;;) {
    // Every robot's row of the next cycle; a robot whose process is gone has none once its
    // last rows are merged, and is not waited for.
    std::array<bool, hal::kMaxRobots> has{};
    int ref = -1;  // the first robot with a row: the cycle's time and the payload's plan
    bool missing = false;
    for (int i = 0; i < config_.robots; ++i) {
      const auto ii = static_cast<std::size_t>(i);
      has[ii] = ring(i).size() > 0;
      if (has[ii] && ref < 0) ref = i;
      if (!has[ii] && !lost(i)) missing = true;
    }
    if (missing || ref < 0) break;
    if (payload_rows && in.payload.size() == 0) break;
    std::array<RobotLogRow, hal::kMaxRobots> rows{};
    for (int i = 0; i < config_.robots; ++i) {
      if (has[static_cast<std::size_t>(i)]) (void)ring(i).Pop(&rows[static_cast<std::size_t>(i)]);
    }
    for (int i = 0; i < config_.robots; ++i) {
      if (!has[static_cast<std::size_t>(i)]) LostRow(rows[static_cast<std::size_t>(ref)], &rows[static_cast<std::size_t>(i)]);
    }
    PayloadLogRow prow;
    if (payload_rows) (void)in.payload.Pop(&prow);
    // Payload tracking error against the plan (position, yaw).
    double track_pos = std::nan(""), track_ang = std::nan("");
    if (config_.payload && std::isfinite(rows[0].payload_plan[0])) {
      const double dx = prow.pose[0] - rows[0].payload_plan[0];
      const double dy = prow.pose[1] - rows[0].payload_plan[1];
      const double dz = prow.pose[2] - rows[0].payload_plan[2];
      track_pos = std::sqrt(dx * dx + dy * dy + dz * dz);
      // The whole rotation between the planned and the simulated orientation (yaw, pitch and
      // roll: on a slope the payload tilts).
      const std::array<double, 6>& q = rows[0].payload_plan;
      const Eigen::Matrix3d R_plan = control::YawPitchRollToRotation(Eigen::Vector3d(q[3], q[4], q[5]));
      const Eigen::Matrix3d R_sim = control::YawPitchRollToRotation(Eigen::Vector3d(prow.pose[5], prow.pose[4], prow.pose[3]));
      track_ang = control::RotationLog(R_plan.transpose() * R_sim).norm();
      stats_.payload_track_pos_max = std::max(stats_.payload_track_pos_max, track_pos);
      double drift[3] = {0.0, 0.0, 0.0};
      bool drift_finite = true;
      int live = 0;  // the robots whose processes still run
      for (int i = 0; i < config_.robots; ++i) live += rows[static_cast<std::size_t>(i)].mode != kLostRobotMode ? 1 : 0;
      for (int i = 0; i < config_.robots; ++i) {
        const RobotLogRow& r = rows[static_cast<std::size_t>(i)];
        if (r.mode == kLostRobotMode) continue;
        for (int a = 0; a < 3; ++a) {
          const double e = r.estimate[static_cast<std::size_t>(a)] - r.truth[static_cast<std::size_t>(a)];
          drift_finite = drift_finite && std::isfinite(e);
          drift[a] += e / live;
        }
      }
      if (drift_finite) {
        const double ex = dx + drift[0], ey = dy + drift[1], ez = dz + drift[2];
        stats_.payload_track_pos_est_frame_max =
            std::max(stats_.payload_track_pos_est_frame_max, std::sqrt(ex * ex + ey * ey + ez * ez));
      }
      stats_.payload_track_ang_max = std::max(stats_.payload_track_ang_max, track_ang);
    }
    for (int i = 0; i < config_.robots; ++i) {
      const RobotLogRow& r = rows[static_cast<std::size_t>(i)];
      if (r.mode == static_cast<std::int32_t>(Mode::kCarry)) stats_.joint_margin_min = std::min(stats_.joint_margin_min, r.joint_margin);
    }
    if (!csv_) continue;
    std::fprintf(csv_, "%.4f", rows[0].t);
    for (int i = 0; i < config_.robots; ++i) {
      const RobotLogRow& r = rows[static_cast<std::size_t>(i)];
      for (double v : r.truth) std::fprintf(csv_, ",%.5f", v);
      for (double v : r.truth_v) std::fprintf(csv_, ",%.5f", v);
      for (double v : r.estimate) std::fprintf(csv_, ",%.5f", v);
      std::fprintf(csv_, ",%s,%d,%d,%.5f,%.5f", r.mode == kLostRobotMode ? "lost" : ToString(static_cast<Mode>(r.mode)),
                   r.wbc_status,
                   r.est_status, r.base_err, r.base_rot_err);
      for (double v : r.foot_err) std::fprintf(csv_, ",%.5f", v);
      std::fprintf(csv_, ",%.5f", r.hand_err);
      for (double v : r.ref_v) std::fprintf(csv_, ",%.5f", v);
      for (double v : r.wrench_plan) std::fprintf(csv_, ",%.3f", v);
      for (double v : r.wrench_act) std::fprintf(csv_, ",%.3f", v);
      std::fprintf(csv_, ",%lld", static_cast<long long>(r.overruns));
      for (int f2 = 0; f2 < hal::kFeet; ++f2) {
        const auto fi = static_cast<std::size_t>(f2);
        std::fprintf(csv_, ",%.5f,%.5f,%.5f,%.5f,%d,%.2f,%d", r.foot[fi][0], r.foot[fi][1], r.foot[fi][2],
                     r.foot_ref_z[fi], static_cast<int>(r.stance[fi]), r.est_weight[fi],
                     static_cast<int>(r.touch[fi]));
      }
      std::fprintf(csv_, ",%.4f,%d", r.joint_margin, r.margin_joint);
    }
    for (double v : rows[0].payload_plan) std::fprintf(csv_, ",%.5f", v);
    if (config_.payload) {
      for (double v : prow.pose) std::fprintf(csv_, ",%.5f", v);
    }
    std::fprintf(csv_, "\n");
    if (config_.record_series) AppendSeries(rows, prow, track_pos, track_ang);
  }
}

void RunLog::DrainAll(std::int64_t timeout_ns) {
  const std::int64_t until = base::MonotonicNowNs() + timeout_ns;
  for (;;) {
    Drain();
    const bool waits = config_.robots > 0 && config_.payload && config_.payload_ring && config_.rows->payload.size() > 0;
    if (!waits || base::MonotonicNowNs() >= until) return;
    const timespec ts{0, 2'000'000};
    nanosleep(&ts, nullptr);
  }
}

// One period of RunResult::series from the merged log rows (main thread, after the CSV row).
void RunLog::AppendSeries(const std::array<RobotLogRow, hal::kMaxRobots>& rows, const PayloadLogRow& prow,
                               double track_pos, double track_ang) {
  RunSeries& s = series_;
  s.t.push_back(rows[0].t);
  s.track_pos.push_back(track_pos);
  s.track_ang.push_back(track_ang);
  const double nan = std::nan("");
  s.payload_x.push_back(config_.payload ? prow.pose[0] : nan);
  s.payload_y.push_back(config_.payload ? prow.pose[1] : nan);
  s.payload_yaw.push_back(config_.payload ? prow.pose[5] : nan);
  double margin = nan;
  std::int8_t robot = -1, joint = -1;
  for (int i = 0; i < config_.robots; ++i) {
    const RobotLogRow& r = rows[static_cast<std::size_t>(i)];
    const Mode m = static_cast<Mode>(r.mode);
    if (m != Mode::kReady && m != Mode::kCarry) continue;
    if (r.margin_joint < 0 || !(std::isnan(margin) || r.joint_margin < margin)) continue;
    margin = r.joint_margin;
    robot = static_cast<std::int8_t>(config_.first_robot + i);
    joint = static_cast<std::int8_t>(r.margin_joint);
  }
  s.joint_margin.push_back(margin);
  s.margin_robot.push_back(robot);
  s.margin_joint.push_back(joint);
}

void RunLog::DrainTransitions() {
  Transition tr;
  while (transitions_ring_.Pop(&tr) == base::RtStatus::kOk) {
    transitions_.push_back(tr);
    if (!config_.quiet) {
      std::printf("  [%8.3f s] robot %d: %s -> %s (%s)\n", static_cast<double>(tr.t_ns) * 1e-9, tr.robot,
                  ToString(tr.from), ToString(tr.to), tr.reason[0] != '\0' ? tr.reason.data() : ToString(tr.why));
    }
  }
}

// The run's plot from its CSV by the plot script installed next to the binary
// (tools/firmware_run_plot.py, Debian's python3-matplotlib). After the loops: not RT.
void WriteRunPlot(const std::string& csv, const std::string& png, bool quiet) {
  std::string error;
  if (!RunToolScript("firmware_run_plot.py", {csv, png}, &error)) {
    std::fprintf(stderr, "aclm: --plot: %s (plot skipped)\n", error.c_str());
    return;
  }
  if (!quiet) std::printf("aclm: plotted %s\n", png.c_str());
}

}  // namespace aclm::firmware
