// The black-box recorder of the runtime (runtime/black_box.h, docs/reliability.md).
#include "aclm/firmware/runtime/black_box.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "aclm/base/demand_recorder.h"

namespace aclm::firmware {

namespace {

// The box a failed ACLM_DEMAND writes (one per process: the runtime's).
std::atomic<BlackBox*> g_demand_box{nullptr};

void RecordOnDemand(const char* expr, const char* what) noexcept {
  BlackBox* box = g_demand_box.exchange(nullptr);
  if (box == nullptr) return;
  char cause[kBlackBoxCauseChars];
  std::snprintf(cause, sizeof(cause), "ACLM_DEMAND failed: %s (%s)", what, expr);
  if (box->DumpNow(BlackBoxReason::kDemand, -1, -1, cause)) {
    static const char kMsg[] = "aclm: black box written: ";
    (void)!::write(STDERR_FILENO, kMsg, sizeof(kMsg) - 1);
    (void)!::write(STDERR_FILENO, box->last_path(), std::strlen(box->last_path()));
    (void)!::write(STDERR_FILENO, "\n", 1);
  }
}

bool WriteAll(int fd, const void* data, std::size_t n) noexcept {
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

}  // namespace

const char* ToString(BlackBoxReason r) noexcept {
  switch (r) {
    case BlackBoxReason::kNone: return "none";
    case BlackBoxReason::kFault: return "fault";
    case BlackBoxReason::kSignal: return "signal";
    case BlackBoxReason::kDemand: return "demand";
    case BlackBoxReason::kExit: return "exit";
    case BlackBoxReason::kRequest: return "request";
  }
  return "unknown";
}

std::size_t BlackBox::CapacityFor(std::int64_t period_ns) noexcept {
  if (period_ns <= 0) period_ns = 1'000'000;
  return static_cast<std::size_t>((kBlackBoxWindowNs + period_ns - 1) / period_ns) + 2;
}

BlackBox::BlackBox(const BlackBoxConfig& config) : config_(config) {
  const std::size_t wcap = CapacityFor(config_.period_ns);
  for (int i = 0; i < config_.robots && i < hal::kMaxRobots; ++i) {
    wbc_[static_cast<std::size_t>(i)] = std::make_unique<BlackBoxRing<WbcRecord>>(wcap);
  }
  if (config_.mpc) mpc_ = std::make_unique<BlackBoxRing<MpcRecord>>(CapacityFor(config_.mpc_period_ns));
}

BlackBoxTrigger BlackBox::pending_trigger() const noexcept {
  BlackBoxTrigger t;
  if (!pending_.load(std::memory_order_acquire)) return t;
  t.reason = static_cast<std::int32_t>(pending_reason_);
  t.robot = pending_robot_;
  t.t_ns = pending_t_ns_;
  std::memcpy(t.cause, pending_cause_.data(), sizeof(t.cause));
  t.cause[kBlackBoxCauseChars - 1] = '\0';
  return t;
}

void BlackBox::Trigger(BlackBoxReason reason, int robot, std::int64_t t_ns, const char* cause) noexcept {
  if (pending_.load(std::memory_order_acquire)) return;
  bool expected = false;
  if (!claiming_.compare_exchange_strong(expected, true, std::memory_order_acq_rel)) return;
  if (!pending_.load(std::memory_order_acquire)) {
    pending_reason_ = reason;
    pending_robot_ = robot;
    pending_t_ns_ = t_ns;
    std::snprintf(pending_cause_.data(), pending_cause_.size(), "%s", cause != nullptr ? cause : "");
    pending_.store(true, std::memory_order_release);
  }
  claiming_.store(false, std::memory_order_release);
}

std::string BlackBox::DumpPending(std::int64_t now_ns, bool force, std::string* error) {
  if (!pending_.load(std::memory_order_acquire)) return "";
  if (!force && now_ns < pending_t_ns_ + kBlackBoxAfterNs) return "";
  const bool ok = DumpNow(pending_reason_, pending_robot_, pending_t_ns_, pending_cause_.data());
  const int err = errno;
  pending_.store(false, std::memory_order_release);
  if (!ok) {
    if (error) *error = std::string("cannot write the black box '") + last_path_.data() + "': " + std::strerror(err);
    return "";
  }
  return last_path_.data();
}

bool BlackBox::DumpNow(BlackBoxReason reason, int robot, std::int64_t t_ns, const char* cause) noexcept {
  if (config_.path.empty()) return false;
  const int k = dumps_.fetch_add(1, std::memory_order_relaxed) + 1;
  if (k > config_.max_dumps) {
    errno = ENOSPC;
    return false;
  }
  std::array<char, 4096> path{};
  if (k == 1) {
    std::snprintf(path.data(), path.size(), "%s", config_.path.c_str());
  } else {
    std::snprintf(path.data(), path.size(), "%s.%d", config_.path.c_str(), k);
  }
  last_path_ = path;
  std::array<char, 4100> tmp{};
  std::snprintf(tmp.data(), tmp.size(), "%s.tmp", path.data());
  BlackBoxHeader h{};
  std::memcpy(h.magic, kBlackBoxMagic, sizeof(h.magic));
  h.robots = config_.robots;
  h.reason = static_cast<std::int32_t>(reason);
  h.robot = robot;
  h.dump = k;
  h.wbc_capacity = config_.robots > 0 ? static_cast<std::int64_t>(wbc_[0]->capacity()) : 0;
  h.mpc_capacity = mpc_ ? static_cast<std::int64_t>(mpc_->capacity()) : 0;
  h.first_robot = config_.first_robot;
  h.part = config_.part;
  h.period_ns = config_.period_ns;
  h.mpc_period_ns = config_.mpc_period_ns;
  h.window_ns = kBlackBoxWindowNs;
  h.trigger_t_ns = t_ns;
  std::snprintf(h.cause, sizeof(h.cause), "%s", cause != nullptr ? cause : "");
  const int fd = ::open(tmp.data(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return false;
  bool ok = WriteAll(fd, &h, sizeof(h));
  for (int i = 0; ok && i < config_.robots; ++i) {
    const BlackBoxRing<WbcRecord>& r = *wbc_[static_cast<std::size_t>(i)];
    ok = WriteAll(fd, r.slots(), r.capacity() * sizeof(BlackBoxSlot<WbcRecord>));
  }
  if (ok && mpc_) ok = WriteAll(fd, mpc_->slots(), mpc_->capacity() * sizeof(BlackBoxSlot<MpcRecord>));
  if (ok) ok = ::fsync(fd) == 0;
  const int err = errno;
  ok = ::close(fd) == 0 && ok;
  if (ok) ok = ::rename(tmp.data(), path.data()) == 0;
  if (!ok) {
    (void)::unlink(tmp.data());
    errno = err != 0 ? err : errno;
  }
  return ok;
}

void BlackBox::InstallDemandRecorder() noexcept {
  g_demand_box.store(this, std::memory_order_release);
  (void)base::SetDemandRecorder(&RecordOnDemand);
  demand_installed_ = true;
}

void BlackBox::ReleaseDemandRecorder() noexcept {
  if (!demand_installed_) return;
  BlackBox* expected = this;
  (void)g_demand_box.compare_exchange_strong(expected, nullptr);
  (void)base::SetDemandRecorder(nullptr);
  demand_installed_ = false;
}

void FillWbcRecord(const hal::RobotState& state, const double* est_p, const double* est_v, const double* est_rpy,
                   const hal::RobotCommand& cmd, WbcRecord* r) noexcept {
  for (int j = 0; j < hal::kJoints; ++j) {
    const auto k = static_cast<std::size_t>(j);
    r->q[k] = static_cast<float>(state.joints[k].q);
    r->dq[k] = static_cast<float>(state.joints[k].dq);
    r->tau[k] = static_cast<float>(state.joints[k].tau_est);
    r->cmd_q[k] = static_cast<float>(cmd.joints[k].q_des);
    r->cmd_dq[k] = static_cast<float>(cmd.joints[k].dq_des);
    r->cmd_kp[k] = static_cast<float>(cmd.joints[k].kp);
    r->cmd_kd[k] = static_cast<float>(cmd.joints[k].kd);
    r->cmd_tau[k] = static_cast<float>(cmd.joints[k].tau_ff);
  }
  for (int a = 0; a < 3; ++a) {
    const auto k = static_cast<std::size_t>(a);
    r->est_p[k] = static_cast<float>(est_p[a]);
    r->est_v[k] = static_cast<float>(est_v[a]);
    r->est_rpy[k] = static_cast<float>(est_rpy[a]);
  }
}

}  // namespace aclm::firmware
