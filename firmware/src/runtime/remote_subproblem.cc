// The robots' subproblems in their own processes (runtime/remote_subproblem.h).
#include "aclm/firmware/runtime/remote_subproblem.h"

#include <algorithm>

#include "aclm/base/periodic_timer.h"
#include "aclm/firmware/runtime/lockstep.h"

namespace aclm::firmware {

void BusRemoteRobots::OpenWindow(int i, const RobotWindow& w) noexcept {
  SubproblemPorts& p = bus_->subproblem[static_cast<std::size_t>(i)];
  if (heard_ns_[static_cast<std::size_t>(i)] == 0) heard_ns_[static_cast<std::size_t>(i)] = w.stamp_ns;
  window_ns_ = w.stamp_ns;
  p.window.Write(w);
  p.window_event.Signal();
}

bool BusRemoteRobots::TakeReceipt(int i, std::int64_t solve, int iteration, RobotSliceReceipt* out) noexcept {
  SubproblemPorts& p = bus_->subproblem[static_cast<std::size_t>(i)];
  const std::int64_t until = base::MonotonicNowNs() + static_cast<std::int64_t>(timeout_s_ * 1e9);
  for (;;) {
    const std::uint32_t seen = p.receipt_event.generation();
    (void)p.receipt.Update();
    const RobotSliceReceipt& r = p.receipt.Read();
    if (r.solve == solve && r.iteration == iteration) {
      if (!r.finite) return false;
      *out = r;
      heard_ns_[static_cast<std::size_t>(i)] = window_ns_;
      return true;
    }
    if (Lost(this, i)) {  // gone: not waited for
      ++slices_missed_;
      return false;
    }
    // In slices of 20 ms: a robot that is lost meanwhile is not waited for.
    const timespec dl = LockstepDeadline(std::min(0.02, timeout_s_));
    if (p.receipt_event.WaitForChange(seen, &dl) == base::RtStatus::kTimeout &&
        (Lost(this, i) || base::MonotonicNowNs() >= until)) {
      ++slices_missed_;
      return false;
    }
  }
}

int BusRemoteRobots::SilentRobot(std::int64_t now_ns, double* silent_s) const noexcept {
  int worst = -1;
  double worst_s = 0.0;
  for (int i = 0; i < robots_; ++i) {
    const std::int64_t heard = heard_ns_[static_cast<std::size_t>(i)];
    if (heard == 0) continue;  // no window yet
    const double s = static_cast<double>(now_ns - heard) * 1e-9;
    if (s > silence_after_s_ && s > worst_s) {
      worst = i;
      worst_s = s;
    }
  }
  if (silent_s != nullptr) *silent_s = worst_s;
  return worst;
}

void RunRemoteSubproblem(RemoteSubproblemLoop* L) noexcept {
  const int i = L->robot;
  SubproblemPorts& p = L->bus->subproblem[static_cast<std::size_t>(i)];
  RobotSide& side = *L->side;
  std::uint32_t seen = L->window_seen;
  std::int64_t last_ns = base::MonotonicNowNs();
  const auto idle_ns = static_cast<std::int64_t>(L->idle_timeout_s * 1e9);
  while (!L->stop->load(std::memory_order_acquire) && !L->abort->load(std::memory_order_acquire)) {
    if (L->run_over->load(std::memory_order_acquire) && base::MonotonicNowNs() - last_ns > idle_ns) break;
    // A window opens (the coordinator's period, in lockstep): open it, send the warm start.
    if (p.window_event.generation() != seen) {
      seen = p.window_event.generation();
      (void)p.window.Update();
      const RobotWindow& w = p.window.Read();
      side.OpenWindow(i, w);
      L->link->Send(planning::LinkDirection::kToCoordinator, planning::IterateStamp{w.solve, -1, i}, side.Iterate(i),
                    side.iterate_values());
      ++L->windows;
      last_ns = base::MonotonicNowNs();
    }
    // A coupling: the answer, the slice (published before the iterate goes out, so that the
    // coordinator finds it once it has the iterate).
    planning::IterateStamp s;
    bool lost = false;
    if (!L->link->WaitCoupling(0.001, &s, side.CouplingIn(i), side.coupling_values(), &lost)) continue;
    last_ns = base::MonotonicNowNs();
    // A lost coupling is answered against the latest one received, shifted (admm_robot.h).
    if (lost) ++L->lost;
    if (!side.Answer(i, s, lost ? nullptr : side.CouplingIn(i))) {
      ++L->stale;
      continue;
    }
    // The slice stays here (robot i's wbc thread takes it when the coordinator's plan names
    // it); the coordinator gets its receipt.
    control::RobotPlan& slice = L->slices->Reserve();
    const bool finite = side.Slice(i, &slice) && RobotPlanFinite(slice, side.message_nodes());
    L->slices->Publish(s.solve, s.iteration);
    RobotSliceReceipt& r = p.receipt.WriteSlot();
    r.solve = s.solve;
    r.iteration = s.iteration;
    r.finite = finite;
    r.cbf_min = finite ? side.SliceCbfMinimum(i, slice) : 0.0;
    p.receipt.Publish();
    p.receipt_event.Signal();
    L->link->Send(planning::LinkDirection::kToCoordinator, s, side.Iterate(i), side.iterate_values());
    ++L->answers;
  }
}

}  // namespace aclm::firmware
