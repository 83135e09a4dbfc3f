#include "aclm/firmware/core/telemetry.h"

#include <pthread.h>

#include <time.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <string_view>
#include <lcm/lcm-cpp.hpp>

#include <aclmlcm/lcmt_command_ack.hpp>
#include <aclmlcm/lcmt_goal_command.hpp>
#include <aclmlcm/lcmt_fault_counters.hpp>
#include <aclmlcm/lcmt_loop_timing.hpp>
#include <aclmlcm/lcmt_mode_request.hpp>
#include <aclmlcm/lcmt_mode_transition.hpp>
#include <aclmlcm/lcmt_robot_state.hpp>
#include <aclmlcm/lcmt_signed_command.hpp>
#include <aclmlcm/lcmt_team_plan_summary.hpp>

#include "aclm/base/periodic_timer.h"
#include "aclm/base/thread_setup.h"
#include "aclm/firmware/core/lcm_subscription.h"
#include "aclm/firmware/core/signed_command.h"

namespace aclm::firmware {

namespace {
std::int64_t Micros(std::int64_t ns) { return ns / 1000; }
// The controller's wall clock in µs (CLOCK_REALTIME), what a sender's utime is compared with.
std::int64_t WallMicros() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000 + ts.tv_nsec / 1000;
}
CommandLimits WithTeamSize(CommandLimits limits, int robots) {
  limits.robots = robots;
  return limits;
}
}  // namespace

// Raw-buffer handlers, so a message that fails to decode is counted and answered instead of
// silently dropped by LCM's typed dispatch.
struct TelemetryService::Handler {
  TelemetryService* self = nullptr;
  // Goal, mode request, signed command; destroyed before lcm_sub_ (declared after it).
  std::array<std::unique_ptr<LcmSubscription<LcmBytes>>, 3> subscriptions;

  void Ack(std::int64_t command_seq, std::int8_t type, const ValidationResult& r) {
    aclmlcm::lcmt_command_ack ack{};
    ack.utime = Micros(base::MonotonicNowNs());
    ack.seq = ++self->ack_seq_;
    ack.command_seq = command_seq;
    ack.command_type = type;
    ack.accepted = r.ok();
    (r.ok() ? self->counters_.acks_accepted : self->counters_.acks_refused).fetch_add(1);
    ack.reason = static_cast<std::int8_t>(r.refusal);
    std::size_t n = std::strlen(r.text);
    if (n >= sizeof(ack.text)) n = sizeof(ack.text) - 1;
    for (std::size_t i = 0; i < n; ++i) ack.text[i] = static_cast<std::int8_t>(r.text[i]);
    if (self->lcm_sub_->publish(kChannelAck, &ack) == 0) {
      self->counters_.published.fetch_add(1);
    } else {
      self->counters_.publish_failures.fetch_add(1);
    }
  }

  void Refuse(std::int8_t type, std::int64_t seq, CommandRefusal code, const char* why) {
    ValidationResult r;
    r.refusal = code;
    std::snprintf(r.text, sizeof(r.text), "%s", why);
    self->counters_.commands_refused.fetch_add(1);
    Ack(seq, type, r);
  }

  void OnGoal(const LcmBytes& rbuf) {
    self->counters_.commands_received.fetch_add(1);
    aclmlcm::lcmt_goal_command msg;
    if (msg.decode(rbuf.data, 0, static_cast<int>(rbuf.size)) < 0) {
      self->counters_.decode_failures.fetch_add(1);
      Refuse(1, -1, CommandRefusal::kDecodeFailed, "goal message does not decode as lcmt_goal_command");
      return;
    }
    GoalCommand g;
    g.utime = msg.utime;
    g.seq = msg.seq;
    for (int i = 0; i < 3; ++i) g.position[i] = msg.position[i];
    g.yaw = msg.yaw;
    g.max_speed = msg.max_speed;
    if (self->config_.require_signed) {
      Refuse(1, g.seq, CommandRefusal::kUnauthenticated,
             "goal without a MAC: send it signed (aclm command goal) or run with --insecure-commands");
      return;
    }
    HandleGoal(g, false);
  }

  void HandleGoal(const GoalCommand& g, bool authenticated) {
    const double now = static_cast<double>(base::MonotonicNowNs()) * 1e-9;
    const int goal_state = self->slots_->goal_state.load(std::memory_order_acquire);
    if (goal_state != TelemetrySlots::kGoalsReady) {
      // Validated or not, nothing would act on it: say so instead of "accepted".
      Refuse(1, g.seq, CommandRefusal::kIgnored,
             goal_state == TelemetrySlots::kGoalsUnsupported
                 ? "the plan source does not follow goals (--planner reference)"
                 : "no plan computed yet: send the goal again once ACLM_PLAN is published");
      return;
    }
    const ValidationResult r = self->validator_.ValidateGoal(
        g, now, WallMicros(), self->payload_yaw_.load(std::memory_order_relaxed), authenticated);
    if (r.ok() && self->slots_->goals.Push(g) != base::RtStatus::kOk) {
      self->validator_.Unaccept(true);  // dropped: its seq may be sent again
      Refuse(1, g.seq, CommandRefusal::kQueueFull, "goal queue full: dropped, send it again");
      return;
    }
    if (!r.ok()) self->counters_.commands_refused.fetch_add(1);
    Ack(g.seq, 1, r);
  }

  void OnModeRequest(const LcmBytes& rbuf) {
    self->counters_.commands_received.fetch_add(1);
    aclmlcm::lcmt_mode_request msg;
    if (msg.decode(rbuf.data, 0, static_cast<int>(rbuf.size)) < 0) {
      self->counters_.decode_failures.fetch_add(1);
      Refuse(2, -1, CommandRefusal::kDecodeFailed, "mode request does not decode as lcmt_mode_request");
      return;
    }
    ModeCommand m{msg.utime, msg.seq, msg.robot, msg.request};
    if (self->config_.require_signed && m.request != static_cast<int>(OperatorRequest::kStop)) {
      Refuse(2, m.seq, CommandRefusal::kUnauthenticated,
             "mode request without a MAC: only a stop is accepted unsigned (aclm command, or --insecure-commands)");
      return;
    }
    HandleMode(m, false);
  }

  void HandleMode(const ModeCommand& m, bool authenticated) {
    const double now = static_cast<double>(base::MonotonicNowNs()) * 1e-9;
    const ValidationResult r = self->validator_.ValidateMode(m, now, WallMicros(), authenticated);
    if (!r.ok()) {
      self->counters_.commands_refused.fetch_add(1);
      Ack(m.seq, 2, r);
      return;
    }
    if (m.request == static_cast<int>(OperatorRequest::kBlackBox)) {
      self->slots_->black_box_requested.store(true, std::memory_order_release);
      Ack(m.seq, 2, r);
      return;
    }
    const bool stop = m.request == static_cast<int>(OperatorRequest::kStop);
    if (stop) self->slots_->stop_requested.store(true, std::memory_order_release);
    if (self->slots_->mode_requests.Push(m) != base::RtStatus::kOk && !stop) {
      self->validator_.Unaccept(false);  // dropped: it must not be acked "accepted"
      Refuse(2, m.seq, CommandRefusal::kQueueFull, "mode request queue full: dropped, send it again");
      return;
    }
    Ack(m.seq, 2, r);
  }

  // ACLM_SIGNED_COMMAND: a stop inside is a stop (from anyone, MAC or not); anything else
  // is acted on only when CommandAuthenticator accepts the envelope.
  void OnSigned(const LcmBytes& rbuf) {
    self->counters_.commands_received.fetch_add(1);
    aclmlcm::lcmt_signed_command msg;
    if (msg.decode(rbuf.data, 0, static_cast<int>(rbuf.size)) < 0) {
      self->counters_.decode_failures.fetch_add(1);
      Refuse(2, -1, CommandRefusal::kDecodeFailed, "signed command does not decode as lcmt_signed_command");
      return;
    }
    SignedCommand c;
    FromLcm(msg, &c);
    GoalCommand g;
    ModeCommand m;
    const bool is_goal = c.kind == kSignedGoal && DecodeSignedGoal(c, &g);
    const bool is_mode = !is_goal && c.kind == kSignedMode && DecodeSignedMode(c, &m);
    const std::int8_t type = c.kind == kSignedGoal ? 1 : 2;
    if (!is_goal && !is_mode) {
      self->counters_.decode_failures.fetch_add(1);
      Refuse(type, c.seq, CommandRefusal::kDecodeFailed,
             "signed command: payload is not its kind's message, or its utime/seq differ from the envelope's");
      return;
    }
    if (is_mode && m.request == static_cast<int>(OperatorRequest::kStop)) {
      HandleMode(m, true);  // a stop is never refused for its MAC
      return;
    }
    if (!self->auth_) {
      self->counters_.auth_failures.fetch_add(1);
      Refuse(type, c.seq, CommandRefusal::kBadMac, "signed command, but this controller has no key ([commands] key_file)");
      return;
    }
    const ValidationResult a = self->auth_->Authenticate(c, WallMicros());
    if (!a.ok()) {
      self->counters_.auth_failures.fetch_add(1);
      self->counters_.commands_refused.fetch_add(1);
      Ack(c.seq, type, a);
      return;
    }
    if (is_goal) {
      HandleGoal(g, true);
    } else {
      HandleMode(m, true);
    }
  }
};

TelemetryService::TelemetryService(const TelemetryServiceOptions& options, TelemetrySlots* slots)
    : config_(options), slots_(slots), validator_(WithTeamSize(options.limits, options.robots)) {}

TelemetryService::~TelemetryService() { Stop(); }

bool TelemetryService::Start(std::string* error) {
  if (!Open(error)) return false;
  running_.store(true);
  telemetry_thread_ = std::thread([this] { TelemetryLoop(); });
  if (lcm_sub_) command_thread_ = std::thread([this] { CommandLoop(); });
  return true;
}

bool TelemetryService::HandleCommandBytes(const char* channel, const void* data, std::uint32_t size) {
  if (!handler_) return false;
  LcmBytes b;
  b.data = data;
  b.size = size;
  b.channel = channel;
  const std::string_view c(channel);
  if (c == kChannelGoal) {
    handler_->OnGoal(b);
  } else if (c == kChannelModeRequest) {
    handler_->OnModeRequest(b);
  } else if (c == kChannelSignedCommand) {
    handler_->OnSigned(b);
  } else {
    return false;
  }
  return true;
}

bool TelemetryService::Open(std::string* error) {
  if (handler_) return true;
  if (config_.publish_only) {
    if (lcm_pub_) return true;
    lcm_pub_ = std::make_unique<lcm::LCM>(config_.telemetry.lcm_url);
    if (!lcm_pub_->good()) {
      *error = "cannot open LCM provider '" + config_.telemetry.lcm_url + "' (aclm doctor checks the route)";
      lcm_pub_.reset();
      return false;
    }
    return true;
  }
  if (!config_.commands.key_file.empty()) {
    auth_ = std::make_unique<CommandAuthenticator>();
    const std::string seq_file = config_.commands.sequence_file.empty() ? config_.commands.key_file + ".seq" : config_.commands.sequence_file;
    if (!auth_->Open(config_.commands.key_file, seq_file, CommandAuthSettings{config_.commands.window_s}, error)) {
      auth_.reset();
      return false;
    }
  }
  lcm_pub_ = std::make_unique<lcm::LCM>(config_.telemetry.lcm_url);
  lcm_sub_ = std::make_unique<lcm::LCM>(config_.telemetry.lcm_url);
  if (!lcm_pub_->good() || !lcm_sub_->good()) {
    *error = "cannot open LCM provider '" + config_.telemetry.lcm_url + "' (aclm doctor checks the route)";
    lcm_pub_.reset();
    lcm_sub_.reset();
    return false;
  }
  handler_ = std::make_unique<Handler>();
  Handler* h = handler_.get();
  h->self = this;
  h->subscriptions[0] = std::make_unique<LcmSubscription<LcmBytes>>(*lcm_sub_, kChannelGoal, &Handler::OnGoal, h);
  h->subscriptions[1] =
      std::make_unique<LcmSubscription<LcmBytes>>(*lcm_sub_, kChannelModeRequest, &Handler::OnModeRequest, h);
  h->subscriptions[2] =
      std::make_unique<LcmSubscription<LcmBytes>>(*lcm_sub_, kChannelSignedCommand, &Handler::OnSigned, h);
  for (const auto& sub : h->subscriptions) {
    if (!sub->ok()) {
      *error = "cannot subscribe to the command channels on '" + config_.telemetry.lcm_url + "'";
      handler_.reset();
      lcm_pub_.reset();
      lcm_sub_.reset();
      return false;
    }
  }
  return true;
}

void TelemetryService::Stop() {
  if (!running_.exchange(false)) return;
  if (telemetry_thread_.joinable()) telemetry_thread_.join();
  if (command_thread_.joinable()) command_thread_.join();
}

void TelemetryService::TelemetryLoop() {
  (void)base::ApplyToCurrentThread({"telemetry", -1, false, 0});
  base::PeriodicTimer timer(static_cast<std::int64_t>(1e9 / config_.telemetry.rate_hz));
  timer.Start();
  while (running_.load()) {
    PublishOnce(base::MonotonicNowNs());
    (void)timer.WaitNext();
  }
  PublishOnce(base::MonotonicNowNs());  // final flush (e.g. the shutdown transitions)
}

void TelemetryService::CommandLoop() {
  (void)base::ApplyToCurrentThread({"command", -1, false, 0});
  while (running_.load()) lcm_sub_->handleTimeout(50);
}

void TelemetryService::PublishOnce(std::int64_t now_ns) {
  auto publish = [this](const std::string& channel, const auto& msg) {
    if (lcm_pub_ && lcm_pub_->publish(channel, &msg) == 0) {
      counters_.published.fetch_add(1, std::memory_order_relaxed);
    } else {
      counters_.publish_failures.fetch_add(1, std::memory_order_relaxed);
    }
  };
  for (int i = 0; i < config_.robots; ++i) {
    auto& slot = slots_->robot[static_cast<std::size_t>(i)];
    if (!slot.Update()) continue;
    const RobotTelemetry& r = slot.Read();
    aclmlcm::lcmt_robot_state m{};
    m.utime = Micros(r.t_ns);
    m.seq = ++robot_seq_[static_cast<std::size_t>(i)];
    m.robot = static_cast<std::int8_t>(i);
    m.mode = static_cast<std::int8_t>(r.mode);
    for (int j = 0; j < hal::kJoints; ++j) {
      const hal::JointState& js = r.state.joints[static_cast<std::size_t>(j)];
      m.q[j] = js.q;
      m.dq[j] = js.dq;
      m.tau_est[j] = js.tau_est;
      m.joint_status[j] = static_cast<std::int32_t>(js.status);
    }
    for (int k = 0; k < 3; ++k) {
      m.base_position[k] = r.base_position[static_cast<std::size_t>(k)];
      m.base_rpy[k] = r.base_rpy[static_cast<std::size_t>(k)];
      m.base_velocity[k] = r.base_velocity[static_cast<std::size_t>(k)];
      m.base_omega[k] = r.base_omega[static_cast<std::size_t>(k)];
    }
    for (int f = 0; f < hal::kFeet; ++f) m.contact[f] = r.contact[static_cast<std::size_t>(f)];
    publish(kChannelRobotState + std::to_string(i), m);
  }
  if (slots_->plan.Update()) {
    const PlanTelemetry& p = slots_->plan.Read();
    aclmlcm::lcmt_team_plan_summary m{};
    m.utime = Micros(p.t_ns);
    m.seq = ++plan_seq_;
    m.plan_t0_utime = Micros(p.plan_t0_ns);
    m.state_utime = Micros(p.state_ns);
    m.solve_index = p.solve_index;
    m.robots = p.robots;
    m.admm_iterations = p.admm_iterations;
    m.sqp_iterations = p.sqp_iterations;
    m.status = p.status;
    m.residual = p.residual;
    m.solve_ms = p.solve_ms;
    m.critical_path_ms = p.critical_path_ms;
    for (int k = 0; k < 3; ++k) {
      m.payload_position[k] = p.payload_position[static_cast<std::size_t>(k)];
      m.payload_rpy[k] = p.payload_rpy[static_cast<std::size_t>(k)];
      m.goal_position[k] = p.goal_position[static_cast<std::size_t>(k)];
    }
    m.goal_yaw = p.goal_yaw;
    publish(kChannelPlan, m);
  }
  for (int l = 0; l < config_.loops; ++l) {
    auto& slot = slots_->loop[static_cast<std::size_t>(l)];
    if (!slot.Update()) continue;
    const LoopTelemetry& t = slot.Read();
    aclmlcm::lcmt_loop_timing m{};
    m.utime = Micros(t.t_ns);
    m.seq = ++loop_seq_[static_cast<std::size_t>(l)];
    m.loop_id = static_cast<std::int8_t>(l);
    m.iterations = t.iterations;
    m.overruns = t.overruns;
    m.period_us = t.period_us;
    m.wake_latency_us_max = t.wake_latency_us_max;
    m.compute_us_last = t.compute_us_last;
    m.compute_us_max = t.compute_us_max;
    publish(kChannelTiming + std::to_string(l), m);
  }
  // Every slot: the can-i counters (fault_counters.h) lie past the timed loops.
  for (int l = 0; l < kMaxLoops; ++l) {
    auto& slot = slots_->faults[static_cast<std::size_t>(l)];
    if (!slot.Update()) continue;
    const FaultTelemetry& f = slot.Read();
    aclmlcm::lcmt_fault_counters m{};
    static_assert(sizeof(m.number) / sizeof(m.number[0]) == kMaxFaultKinds, "lcmt_fault_counters: 16 kinds");
    static_assert(sizeof(m.last_cause) == kFaultCauseChars, "lcmt_fault_counters.last_cause = kFaultCauseChars");
    m.utime = Micros(f.t_ns);
    m.seq = ++fault_seq_[static_cast<std::size_t>(l)];
    m.loop_id = static_cast<std::int8_t>(l);
    m.kinds = f.kinds;
    for (int k = 0; k < kMaxFaultKinds; ++k) {
      const auto i = static_cast<std::size_t>(k);
      m.number[k] = f.number[i];
      m.last_utime[k] = f.last_t_ns[i] >= 0 ? Micros(f.last_t_ns[i]) : -1;
      m.last_info[k] = f.last_info[i];
    }
    m.last_cause_utime = f.last_cause_t_ns >= 0 ? Micros(f.last_cause_t_ns) : -1;
    for (std::size_t c = 0; c + 1 < f.last_cause.size() && f.last_cause[c] != '\0'; ++c) {
      m.last_cause[c] = static_cast<std::int8_t>(f.last_cause[c]);
    }
    publish(kChannelFaults + std::to_string(l), m);
  }
  if (slots_->transitions != nullptr) {
    Transition tr;
    while (slots_->transitions->Pop(&tr) == base::RtStatus::kOk) {
      aclmlcm::lcmt_mode_transition m{};
      m.utime = Micros(tr.t_ns);
      m.seq = ++transition_seq_;
      m.robot = tr.robot;
      m.from_mode = static_cast<std::int8_t>(tr.from);
      m.to_mode = static_cast<std::int8_t>(tr.to);
      m.trigger = static_cast<std::int8_t>(tr.why);
      static_assert(sizeof(m.reason) == sizeof(tr.reason), "lcmt_mode_transition.reason = kReasonChars");
      for (std::size_t c = 0; c + 1 < tr.reason.size() && tr.reason[c] != '\0'; ++c) {
        m.reason[c] = static_cast<std::int8_t>(tr.reason[c]);
      }
      publish(kChannelTransition, m);
    }
  }
  (void)now_ns;
}

}  // namespace aclm::firmware
