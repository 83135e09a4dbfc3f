#pragma once
// The run log of the runtime (docs/runtime.md): the per-cycle rows the RT loops hand over
// (one RobotLogRow per robot per control period, one PayloadLogRow per period from the
// stepper, every state-machine transition), merged in cycle order by the main thread into the
// CSV (`--log`), the run statistics (payload tracking against the plan, joint margins), the
// experiment series (RunOptions::record_series) and the printed transition lines.
//
// Hand-offs (named, single producer, single consumer): robot i's `wbc-i` pushes into its
// ring and the stepper into the payload's (RunLogPorts, on the team bus: with the team in
// several processes the producers are in the robots' and the simulator's processes and the
// coordinator's is the consumer); the supervisor into transitions_ring(). The main thread
// is the one consumer and owns everything else here (the FILE, the statistics, the series). Push is RT-safe (no allocation, no lock); Drain allocates (the series) and
// writes with stdio (main thread only).

#include <cstdint>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "aclm/base/spsc_ring.h"
#include "aclm/firmware/runtime/run_series.h"
#include "aclm/firmware/core/safety.h"
#include "aclm/hal/types.h"

namespace aclm::firmware {

inline constexpr std::size_t kLogRingCapacity = 4096;

struct RobotLogRow {
  std::int64_t cycle = 0;
  double t = 0.0;
  std::array<double, 6> truth{};     // x y z roll pitch yaw (sim; NaN on CAN)
  std::array<double, 3> truth_v{};   // trunk origin velocity, world (sim; NaN on CAN)
  std::array<double, 6> estimate{};  // x y z roll pitch yaw
  std::int32_t mode = 0;
  std::int32_t wbc_status = 0;
  std::int32_t est_status = 0;
  double base_err = 0, base_rot_err = 0;
  std::array<double, hal::kFeet> foot_err{};
  double hand_err = 0;
  std::array<double, 3> ref_v{};        // CoM velocity of the WBC's reference (the plan's, sampled at t)
  std::array<double, 6> wrench_plan{};  // f, τ ON the robot (reference)
  std::array<double, 6> wrench_act{};   // achieved (weld, sim)
  std::int64_t overruns = 0;
  std::array<double, 6> payload_plan{};  // x y z yaw pitch roll (planned at t)
  std::array<std::array<double, 3>, hal::kFeet> foot{};  // foot centres, world (the WBC's model)
  std::array<double, hal::kFeet> foot_ref_z{};            // WBC reference foot height
  std::array<std::int8_t, hal::kFeet> stance{};          // WBC reference contact
  std::array<double, hal::kFeet> est_weight{};           // the estimator's stance weight (0..1)
  std::array<std::int8_t, hal::kFeet> touch{};           // the simulator's contact (sim; else -1)
  double joint_margin = 0.0;                              // rad to the nearest joint limit (< 0: beyond)
  std::int32_t margin_joint = -1;                         // which joint
};

struct PayloadLogRow {
  std::int64_t cycle = 0;
  double t = 0.0;
  std::array<double, 6> pose{};  // x y z roll pitch yaw
};

using RobotLogRing = base::SpscRing<RobotLogRow, kLogRingCapacity>;
using PayloadLogRing = base::SpscRing<PayloadLogRow, kLogRingCapacity>;
using TransitionLogRing = base::SpscRing<Transition, 1024>;

// The rows' rings (one producer each, the run log their one consumer).
// RobotLogRow::mode of a robot whose process is gone (no Mode has this value).
inline constexpr std::int32_t kLostRobotMode = -1;

struct RunLogPorts {
  std::array<RobotLogRing, hal::kMaxRobots> robot;  // robot i's wbc-i → the run log
  PayloadLogRing payload;                           // the stepper (sim HAL) → the run log
};

struct RunLogConfig {
  int robots = 0;                // robot rows merged per cycle (0: this run log drains no rows)
  int first_robot = 0;           // they are robots first_robot … first_robot + robots − 1 (robot I's part: I, 1)
  bool payload = false;          // the stepper logs the payload's pose (sim HAL with a payload)
  RunLogPorts* rows = nullptr;   // the rings (team bus); null with robots 0
  bool payload_ring = false;     // the payload's ring is pushed (sim HAL)
  // A team in several processes: robot i's process is gone (TeamBus::robot_lost, kMaxRobots
  // flags; null in one process). Its rows stop; the merge goes on without waiting for them,
  // writing its columns as NaN with the mode "lost" (kLostRobotMode).
  const std::atomic<bool>* lost = nullptr;
  std::string csv;               // --log path; "" → no CSV (the statistics still run)
  bool record_series = false;    // fill the series (needs a CSV)
  std::size_t series_periods = 0;  // reserved up front
  bool quiet = false;            // no printed transition lines
};

// What the rows gave (main-thread owned; read after the last Drain).
struct RunLogStats {
  double payload_track_pos_max = 0.0, payload_track_ang_max = 0.0;  // m, rad (whole rotation) vs the plan
  // m: the same position error in the plan's own frame, the estimate's. The robots' mean
  // estimator position error (estimate − truth) is added to the payload's true position,
  // so the estimator's drift, which the plan inherits, is left out (sim).
  double payload_track_pos_est_frame_max = 0.0;
  double joint_margin_min = std::numeric_limits<double>::infinity();  // rad, over carry rows
};

class RunLog {
 public:
  RunLog() = default;
  RunLog(const RunLog&) = delete;
  RunLog& operator=(const RunLog&) = delete;
  ~RunLog();

  // Opens the CSV (its header written). False with `error` naming the path when it cannot be
  // written.
  bool Open(const RunLogConfig& config, std::string* error);

  TransitionLogRing* transitions_ring() noexcept { return &transitions_ring_; }

  // Main thread: merges every complete cycle (one row per robot, and the payload's) into the
  // CSV, the statistics and the series; prints and keeps the transitions.
  void Drain();
  // The run's last Drain: with the payload's rows (the simulator's), until each has been merged
  // with every live robot's row of its cycle, or `timeout_ns` passes. The simulator's part of a
  // team on the wall clock ends before the robots' parts push their last rows.
  void DrainAll(std::int64_t timeout_ns);
  void DrainTransitions();
  void CloseCsv();
  void Flush();  // the CSV's buffered rows to the file (main thread)

  // 4 MiB: about 8 s of the two-robot CSV (500 rows/s of ~1 kB); see csv_buffer_.
  static constexpr std::size_t kCsvBufferBytes = std::size_t{4} << 20;

  const RunLogStats& stats() const noexcept { return stats_; }
  const std::vector<Transition>& transitions() const noexcept { return transitions_; }
  RunSeries TakeSeries() { return std::move(series_); }

 private:
  void AppendSeries(const std::array<RobotLogRow, hal::kMaxRobots>& rows, const PayloadLogRow& prow,
                    double track_pos, double track_ang);

  RunLogConfig config_;
  TransitionLogRing transitions_ring_;
  // The CSV's stdio buffer (kCsvBufferBytes, allocated in Open): large, so that the main thread
  // writes the rows in a few big blocks and the once-a-second Flush() (team_runtime.cc) is what
  // bounds the rows a killed run loses — not the size of a default 4 KiB buffer.
  std::unique_ptr<char[]> csv_buffer_;
  std::FILE* csv_ = nullptr;
  RunLogStats stats_;
  RunSeries series_;
  std::vector<Transition> transitions_;
};

// The run's plot from its CSV by the plot script installed next to the binary
// (tools/firmware_run_plot.py, Debian's python3-matplotlib). After the loops: not RT.
void WriteRunPlot(const std::string& csv, const std::string& png, bool quiet);

}  // namespace aclm::firmware
