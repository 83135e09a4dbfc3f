// The team supervisor of the runtime (runtime/team_supervisor.h, docs/runtime.md).
#include "aclm/firmware/runtime/team_supervisor.h"

namespace aclm::firmware {

TeamSupervisor::TeamSupervisor(const TeamSupervisorConfig& config, const SupervisorLinks& links) noexcept
    : config_(config), links_(links), safety_(config.robots, config.safety), arbiter_(config.requests) {}

void TeamSupervisor::Step(std::int64_t now_ns) noexcept {
  const int robots = config_.robots;
  std::array<RobotSafetyInputs, hal::kMaxRobots> in{};
  for (int i = 0; i < robots; ++i) {
    base::TripleBuffer<RobotSafetyInputs>& b = *links_.robot[static_cast<std::size_t>(i)].safety_in;
    (void)b.Update();
    in[static_cast<std::size_t>(i)] = b.Read();
  }
  TeamSafetyInputs team;
  const std::int64_t plan_stamp = links_.plan_stamp_ns->load(std::memory_order_acquire);
  team.plan_valid = plan_stamp >= 0;
  team.plan_age = team.plan_valid ? static_cast<double>(now_ns - plan_stamp) * 1e-9 : 1e9;
  team.mpc_consecutive_overruns = links_.mpc_consecutive_overruns->load(std::memory_order_relaxed);
  if (links_.link_silent_robot != nullptr) {
    team.link_silent_robot = links_.link_silent_robot->load(std::memory_order_acquire);
    team.link_silent_s = static_cast<double>(links_.link_silent_ns->load(std::memory_order_relaxed)) * 1e-9;
    team.link_silence_limit = links_.link_silence_limit;
  }
  if (links_.link_degraded_robot != nullptr) {
    team.link_degraded_robot = links_.link_degraded_robot->load(std::memory_order_acquire);
    team.link_miss_share = static_cast<double>(links_.link_miss_permille->load(std::memory_order_relaxed)) * 1e-3;
    team.link_miss_limit = links_.link_miss_limit;
  }

  // Operator requests: the stop sequence, then LCM mode requests, then the autonomous
  // sequencer (boot → passive → damping → stand-up → ready → carry).
  OperatorRequest req = OperatorRequest::kNone;
  if (links_.stop_signal->load(std::memory_order_relaxed) != 0 && stop_requested_ns_ < 0) {
    stop_requested_ns_ = now_ns;
    stopping_.store(true, std::memory_order_release);
  }
  // The LCM request, the latched operator stop (released only locally: SIGUSR1) and the
  // automatic sequencer, which stays off after a fault unless --auto-rearm (operator_requests.h).
  ModeCommand mc;
  const OperatorRequest popped = links_.slots->mode_requests.Pop(&mc) == base::RtStatus::kOk
                                     ? static_cast<OperatorRequest>(mc.request)
                                     : OperatorRequest::kNone;
  const bool stop_flag = links_.slots->stop_requested.exchange(false, std::memory_order_acq_rel);
  const bool release = links_.release_signal->exchange(0, std::memory_order_relaxed) != 0;
  req = arbiter_.Decide(popped, stop_flag, release, safety_);
  if (stop_requested_ns_ >= 0) req = OperatorRequest::kStop;
  // An operator reset also resets the HAL of a robot whose HAL holds the fault (the CAN
  // ladder latches until ResetFault): its wbc thread does it before its next read.
  if (popped == OperatorRequest::kReset && req == OperatorRequest::kReset) {
    for (int i = 0; i < robots; ++i) {
      if (NeedsHalReset(safety_.mode(i), in[static_cast<std::size_t>(i)])) {
        links_.robot[static_cast<std::size_t>(i)].hal_reset_out->store(true, std::memory_order_release);
      }
    }
  }
  team.request = req;
  safety_.Step(now_ns, team, in);
  Transition tr;
  while (safety_.transitions().Pop(&tr) == base::RtStatus::kOk) {
    (void)telemetry_transitions_.Push(tr);
    if (links_.log_transitions) (void)links_.log_transitions->Push(tr);
    if (links_.black_box && tr.to == Mode::kFault && tr.from != Mode::kFault) {
      links_.black_box->Trigger(BlackBoxReason::kFault, tr.robot, tr.t_ns,
                                tr.reason[0] != '\0' ? tr.reason.data() : ToString(tr.why));
    }
  }
  for (int i = 0; i < robots; ++i) {
    links_.robot[static_cast<std::size_t>(i)].mode_out->store(static_cast<std::uint8_t>(safety_.mode(i)),
                                                              std::memory_order_release);
  }
  // RunOptions::stop_on_fault: a fault starts the stop sequence (the rest would be damping).
  if (config_.stop_on_fault && stop_requested_ns_ < 0) {
    for (int i = 0; i < robots; ++i) {
      if (safety_.mode(i) != Mode::kFault) continue;
      stop_requested_ns_ = now_ns;
      stopped_on_fault_ = true;
      stopping_.store(true, std::memory_order_release);
      break;
    }
  }
  // End of the stop sequence: damping long enough, then the loops end.
  if (stop_requested_ns_ >= 0 &&
      now_ns - stop_requested_ns_ >= static_cast<std::int64_t>(config_.shutdown_damping_s * 1e9)) {
    stop_at_ns_.store(now_ns, std::memory_order_release);
  }
}

}  // namespace aclm::firmware
