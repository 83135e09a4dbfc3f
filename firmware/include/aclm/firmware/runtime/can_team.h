#pragma once
// The CAN team set-up of the runtime (docs/runtime.md): every robot's CAN config, its buses
// opened on its own clock, the common start of the team's run time, the safe-stop
// registration and the per-robot counters at the end. Set-up and teardown code: it
// allocates, prints nothing and reports errors as text naming the option and value. The RT
// loops only use the HAL pointers it hands out and AdvanceTo (no allocation, no lock).
//
// One owner: the main thread creates and opens the team before the loops start; after the
// gate opens, robot i's wbc thread owns hal(i) (Read/Write) and the stepper (--clock sim)
// owns the clocks (AdvanceTo); the main thread reads the counters after the join.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "aclm/firmware/runtime/team_runtime.h"
#include "aclm/hal/can/can_backend.h"
#include "aclm/hal/can/can_clock.h"

namespace aclm::firmware {

// File-backed: which CAN configs and interfaces (RunOptions::can_config, can_interfaces).
struct CanTeamConfig {
  std::string can_config = "b1-z1";          // "a" (one for all, renumbered) or "a,b,…"
  std::string can_interfaces;                // every robot's buses in order; "" keeps the files'
  std::vector<std::string> config_dirs;      // searched before the default places
};

// --clock sim over real sockets (hal::can::LockstepCanClock): its start, and how long a wait
// for replies may take in wall time before the simulated time jumps to the bus deadline (a
// missing reply). Generous, because a reply that comes late in wall time is on time in
// simulated time: qemu with one virtual CPU shared by aclm's threads and the emulator process
// needs several ms, and on a loaded 2-core host it stalled past 250 ms (a fresh-clone CI
// run: 3 replies of robot 1 counted missing, then duplicate). This clock serves tests and
// simulation only (a robot runs on the wall clock), so the grace is 1 s. A peer silent for
// `absent_ns` of wall time is treated as absent.
struct CanLockstepSettings {
  std::int64_t start_ns = 1'000'000'000;
  std::int64_t grace_ns = 1'000'000'000;
  std::int64_t absent_ns = 2'000'000'000;
};

// Every robot's CAN config: --can-config "a" (one for all, interfaces renumbered per robot)
// or "a,b,…" (one per robot); --can-interfaces replaces every robot's names in order. No
// interface may serve two robots. False with `error` naming the option on bad input.
bool LoadTeamCanConfigs(const CanTeamConfig& config, int robots, std::vector<hal::can::CanBackendConfig>* out,
                        std::string* error);

// One robot's backend counters (after the exit frames) for the run summary.
CanRobotSummary SummarizeCan(const hal::can::CanRobotHal& h, const hal::can::LockstepCanClock* clock);

class CanTeam {
 public:
  // `configs`: one per robot (LoadTeamCanConfigs). The runtime owns the stop sequence, so
  // every backend's own exit-on-signal is switched off.
  explicit CanTeam(std::vector<hal::can::CanBackendConfig> configs);
  CanTeam(const CanTeam&) = delete;
  CanTeam& operator=(const CanTeam&) = delete;
  ~CanTeam();

  int robots() const noexcept { return static_cast<int>(configs_.size()); }
  const hal::can::CanBackendConfig& config(int i) const { return configs_[static_cast<std::size_t>(i)]; }

  // Opens every robot's buses (lockstep: each on its own LockstepCanClock, else on one
  // monotonic clock), or only robot `only`'s (≥ 0: robot i's process of a team in several;
  // hal(j) and lockstep_clock(j) of every other robot stay nullptr). False with `error`
  // naming the robot; the robots opened before stay open until the team is destroyed.
  bool Open(bool lockstep, const CanLockstepSettings& settings, std::string* error, int only = -1);
  hal::can::CanRobotHal* hal(int i) noexcept { return hals_[static_cast<std::size_t>(i)].get(); }
  const hal::can::CanRobotHal* hal(int i) const noexcept { return hals_[static_cast<std::size_t>(i)].get(); }
  hal::can::LockstepCanClock* lockstep_clock(int i) noexcept { return clocks_[static_cast<std::size_t>(i)].get(); }

  // From now on a failed ACLM_DEMAND damps every motor of the team (undone by the destructor
  // or ReleaseSafeStop, before the backends are destroyed).
  void InstallSafeStop() noexcept;
  void ReleaseSafeStop() noexcept;

  // Lockstep: moves every robot's clock to `t_ns` (HAL time). RT (stepper), no allocation.
  void AdvanceTo(std::int64_t t_ns) noexcept;

  CanRobotSummary Summary(int i) const;

 private:
  std::vector<hal::can::CanBackendConfig> configs_;
  hal::can::MonotonicCanClock wall_clock_;
  std::vector<std::unique_ptr<hal::can::LockstepCanClock>> clocks_;  // lockstep only
  std::vector<std::unique_ptr<hal::can::CanRobotHal>> hals_;
  bool safe_stop_installed_ = false;
};

}  // namespace aclm::firmware
