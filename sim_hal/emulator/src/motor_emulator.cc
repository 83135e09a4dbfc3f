#include "aclm/sim_hal/motor_emulator.h"

#include <linux/can/error.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "aclm/base/check.h"
#include "aclm/hal/can/imu_frame.h"

namespace aclm::sim_hal {

using hcan::MotorReply;
using hcan::SpecialFrame;
using hcan::TransportStatus;

MotorEmulator::MotorEmulator(const EmulatorConfig& config, hcan::CanTransport* const* transports,
                             int transport_count, const hcan::MotorCodec& codec)
    : config_(config), codec_(codec) {
  std::string why;
  ACLM_DEMAND(hcan::ValidateBusMap(config_.map, &why), "emulator bus map invalid");
  ACLM_DEMAND(transport_count == static_cast<int>(config_.map.buses.size()), "one transport per bus");
  bus_count_ = transport_count;
  motor_count_ = static_cast<int>(config_.map.motors.size());
  for (int b = 0; b < bus_count_; ++b) transport_[static_cast<std::size_t>(b)] = transports[b];
  for (auto& row : motor_of_id_) row.fill(-1);
  std::array<int, hal::kJoints> seen{};
  for (int m = 0; m < motor_count_; ++m) {
    const hcan::MotorConfig& mc = config_.map.motors[static_cast<std::size_t>(m)];
    motor_of_id_[static_cast<std::size_t>(mc.bus)][mc.can_id] = static_cast<std::int8_t>(m);
    range_[static_cast<std::size_t>(m)] = config_.map.models[static_cast<std::size_t>(mc.model)].range;
    second_of_dual_[static_cast<std::size_t>(m)] = seen[static_cast<std::size_t>(mc.joint)]++ > 0;
  }
  for (int j = 0; j < hal::kJoints; ++j) q_[static_cast<std::size_t>(j)] = config_.joints[static_cast<std::size_t>(j)].q0;
  rng_ = config_.faults.seed == 0 ? 0x9E3779B97F4A7C15ull : config_.faults.seed;
}

double MotorEmulator::MotorQ(int m) const noexcept {
  const hcan::MotorConfig& mc = config_.map.motors[static_cast<std::size_t>(m)];
  double q = mc.direction * q_[static_cast<std::size_t>(mc.joint)] + mc.offset - motor_[static_cast<std::size_t>(m)].zero;
  if (second_of_dual_[static_cast<std::size_t>(m)]) q += config_.faults.dual_skew_rad;
  return q;
}

double MotorEmulator::MotorDq(int m) const noexcept {
  const hcan::MotorConfig& mc = config_.map.motors[static_cast<std::size_t>(m)];
  return mc.direction * dq_[static_cast<std::size_t>(mc.joint)];
}

bool MotorEmulator::Drop() noexcept {
  if (config_.faults.drop_fraction <= 0.0) return false;
  // xorshift64*: deterministic for a seed.
  rng_ ^= rng_ >> 12;
  rng_ ^= rng_ << 25;
  rng_ ^= rng_ >> 27;
  const std::uint64_t r = rng_ * 2685821657736338717ull;
  const double u = static_cast<double>(r >> 11) * (1.0 / 9007199254740992.0);
  return u < config_.faults.drop_fraction;
}

bool MotorEmulator::Silent(int bus, std::int64_t now_ns) const noexcept {
  const BusQueue& q = queue_[static_cast<std::size_t>(bus)];
  if (q.off_until_ns >= 0 && now_ns < q.off_until_ns) return true;
  return config_.faults.silent && (config_.faults.silent_bus < 0 || config_.faults.silent_bus == bus);
}

void MotorEmulator::Step(std::int64_t now_ns) noexcept {
  if (sim_ns_ < 0) {
    sim_ns_ = now_ns;
    return;
  }
  const double dt = static_cast<double>(config_.physics_dt_ns) * 1e-9;
  while (sim_ns_ + config_.physics_dt_ns <= now_ns) {
    sim_ns_ += config_.physics_dt_ns;
    std::array<double, hal::kJoints> tau{};
    for (int m = 0; m < motor_count_; ++m) {
      EmulatedMotor& mo = motor_[static_cast<std::size_t>(m)];
      const hcan::MotorConfig& mc = config_.map.motors[static_cast<std::size_t>(m)];
      if (mo.motor_mode && sim_ns_ - mo.last_rx_ns > config_.watchdog_ns) {
        mo.motor_mode = false;
        ++mo.watchdog_trips;
      }
      double t = 0.0;
      if (mo.motor_mode) {
        const hcan::MotorRange& r = range_[static_cast<std::size_t>(m)];
        t = mo.cmd.kp * (mo.cmd.q_des - MotorQ(m)) + mo.cmd.kd * (mo.cmd.dq_des - MotorDq(m)) + mo.cmd.tau_ff;
        t = std::clamp(t, r.t_min, r.t_max);
      }
      mo.tau = t;
      tau[static_cast<std::size_t>(mc.joint)] += mc.direction * t;
    }
    std::array<bool, hal::kJoints> servoed{};
    if (config_.position_servo) {
      for (int m = 0; m < motor_count_; ++m) {
        const EmulatedMotor& mo = motor_[static_cast<std::size_t>(m)];
        const hcan::MotorConfig& mc = config_.map.motors[static_cast<std::size_t>(m)];
        const auto j = static_cast<std::size_t>(mc.joint);
        if (!mo.motor_mode || mo.cmd.kp <= 0.0 || servoed[j]) continue;
        // Inverse of MotorQ / MotorDq for this motor (direction is ±1).
        q_[j] = (mo.cmd.q_des + mo.zero - mc.offset) * mc.direction;
        dq_[j] = mo.cmd.dq_des * mc.direction;
        servoed[j] = true;
      }
    }
    for (int j = 0; j < hal::kJoints; ++j) {
      if (servoed[static_cast<std::size_t>(j)]) continue;
      const EmulatedJoint& ej = config_.joints[static_cast<std::size_t>(j)];
      double& v = dq_[static_cast<std::size_t>(j)];
      // Semi-implicit Euler; the viscous term implicitly (stable for any friction).
      v = (v + dt * tau[static_cast<std::size_t>(j)] / ej.inertia) / (1.0 + dt * ej.friction / ej.inertia);
      // Coulomb friction: takes at most dt·stiction/I off |v| per step and never reverses it.
      const double dv = dt * ej.stiction / ej.inertia;
      v = std::abs(v) <= dv ? 0.0 : v - std::copysign(dv, v);
      q_[static_cast<std::size_t>(j)] += dt * v;
    }
  }
}

void MotorEmulator::SendNow(int bus, const can_frame& f) noexcept {
  if (transport_[static_cast<std::size_t>(bus)]->Send(f) != TransportStatus::kOk) ++counters_.tx_failures;
}

void MotorEmulator::Reply(int bus, const can_frame& f, std::int64_t now_ns) noexcept {
  BusQueue& q = queue_[static_cast<std::size_t>(bus)];
  if (config_.faults.delay_ns <= 0 && q.size == 0) {
    SendNow(bus, f);
  } else if (q.size < kQueue) {
    Pending& p = q.items[static_cast<std::size_t>((q.head + q.size) % kQueue)];
    p.due_ns = now_ns + config_.faults.delay_ns;
    p.frame = f;
    ++q.size;
  } else {
    ++counters_.delayed_overflow;
  }
  if (config_.faults.garbage_every > 0 && ++q.replies % static_cast<std::uint64_t>(config_.faults.garbage_every) == 0) {
    const std::uint32_t reply_id = config_.map.buses[static_cast<std::size_t>(bus)].reply_id;
    can_frame g{};
    switch (q.garbage_kind++ % 4) {
      case 0:  // right id, wrong length
        g.can_id = reply_id;
        g.can_dlc = 3;
        g.data[0] = f.data[0];
        break;
      case 1:  // right id and length, a motor id nobody has
        g.can_id = reply_id;
        g.can_dlc = hcan::kReplyBytes;
        g.data[0] = 0xEE;
        break;
      case 2:  // an id nobody uses
        g.can_id = 0x7EE;
        g.can_dlc = 8;
        for (int i = 0; i < 8; ++i) g.data[i] = static_cast<std::uint8_t>(0xA5 ^ i);
        break;
      default:  // a remote frame
        g.can_id = reply_id | CAN_RTR_FLAG;
        g.can_dlc = 0;
        break;
    }
    SendNow(bus, g);
    ++counters_.garbage_sent;
  }
}

void MotorEmulator::HandleFrame(int bus, const can_frame& f, std::int64_t now_ns) noexcept {
  ++counters_.rx_frames;
  if ((f.can_id & (CAN_ERR_FLAG | CAN_RTR_FLAG | CAN_EFF_FLAG)) != 0) {
    ++counters_.unknown_id;
    return;
  }
  const std::uint32_t id = f.can_id & CAN_SFF_MASK;
  const hcan::ImuConfig& imu = config_.map.imu;
  if (imu.enabled && bus == imu.bus && id == imu.request_id) {
    ++counters_.imu_requests;
    hal::ImuState s = config_.imu;
    s.seq = imu_seq_++;
    if (Silent(bus, now_ns) || Drop()) return;
    for (int part = 0; part < hcan::kImuReplyFrames; ++part) {
      can_frame r{};
      r.can_id = imu.reply_base_id + static_cast<std::uint32_t>(part);
      r.can_dlc = hcan::kImuReplyBytes;
      hcan::EncodeImuPart(static_cast<hcan::ImuPart>(part), s, r.data);
      Reply(bus, r, now_ns);
    }
    ++counters_.imu_replies;
    return;
  }
  const int m = id <= 0xFF ? motor_of_id_[static_cast<std::size_t>(bus)][id] : -1;
  if (m < 0) {
    ++counters_.unknown_id;
    return;
  }
  EmulatedMotor& mo = motor_[static_cast<std::size_t>(m)];
  ++mo.rx_frames;
  if (f.can_dlc != codec_.command_length()) {
    ++mo.wrong_length;
    return;
  }
  mo.last_rx_ns = now_ns;
  SpecialFrame which;
  if (codec_.IsSpecial(f.data, f.can_dlc, &which)) {
    switch (which) {
      case SpecialFrame::kEnterMotorMode:
        mo.motor_mode = true;
        mo.cmd = hal::JointCommand{};
        ++mo.enters;
        break;
      case SpecialFrame::kExitMotorMode:
        mo.motor_mode = false;
        ++mo.exits;
        break;
      case SpecialFrame::kSetZero:
        mo.zero += MotorQ(m);
        ++mo.zeros;
        break;
    }
  } else {
    hal::JointCommand c;
    if (codec_.DecodeCommand(range_[static_cast<std::size_t>(m)], f.data, f.can_dlc, &c) == hcan::CodecStatus::kOk) {
      mo.cmd = c;
      ++mo.commands;
      if (config_.position_servo && mo.motor_mode && c.kp > 0.0) {
        // At once, so that both motors of a dual joint report the same (newest) position.
        const hcan::MotorConfig& mc = config_.map.motors[static_cast<std::size_t>(m)];
        q_[static_cast<std::size_t>(mc.joint)] = (c.q_des + mo.zero - mc.offset) * mc.direction;
        dq_[static_cast<std::size_t>(mc.joint)] = c.dq_des * mc.direction;
      }
    }
  }
  if (Silent(bus, now_ns) || Drop()) {
    ++mo.dropped;
    return;
  }
  MotorReply r;
  r.motor_id = static_cast<std::uint8_t>(id);
  r.q = MotorQ(m);
  r.dq = MotorDq(m);
  r.tau = mo.tau;
  can_frame out{};
  out.can_id = config_.map.buses[static_cast<std::size_t>(bus)].reply_id;
  (void)codec_.EncodeReply(range_[static_cast<std::size_t>(m)], r, out.data, &out.can_dlc);
  ++mo.replies;
  Reply(bus, out, now_ns);
}

void MotorEmulator::InjectBusOff(int bus, std::int64_t now_ns, std::int64_t duration_ns) noexcept {
  can_frame e{};
  e.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF;
  e.can_dlc = CAN_ERR_DLC;
  SendNow(bus, e);
  ++counters_.error_frames_sent;
  BusQueue& q = queue_[static_cast<std::size_t>(bus)];
  q.off_until_ns = now_ns + duration_ns;
  q.size = 0;  // what was queued is lost with the bus
}

std::int64_t MotorEmulator::Pump(std::int64_t now_ns) noexcept {
  Step(now_ns);
  std::int64_t next = std::numeric_limits<std::int64_t>::max();
  for (int b = 0; b < bus_count_; ++b) {
    BusQueue& q = queue_[static_cast<std::size_t>(b)];
    if (q.off_until_ns >= 0 && now_ns >= q.off_until_ns) {
      q.off_until_ns = -1;
      can_frame e{};
      e.can_id = CAN_ERR_FLAG | CAN_ERR_RESTARTED;
      e.can_dlc = CAN_ERR_DLC;
      SendNow(b, e);
      ++counters_.error_frames_sent;
    }
    hcan::CanTransport* t = transport_[static_cast<std::size_t>(b)];
    for (int i = 0; i < 256; ++i) {
      can_frame f;
      std::int64_t stamp = 0;
      const TransportStatus s = t->Receive(&f, &stamp);
      if (s == TransportStatus::kBadFrame) {
        ++counters_.unknown_id;
        continue;
      }
      if (s != TransportStatus::kOk) break;
      HandleFrame(b, f, now_ns);
    }
    while (q.size > 0 && q.items[static_cast<std::size_t>(q.head)].due_ns <= now_ns) {
      SendNow(b, q.items[static_cast<std::size_t>(q.head)].frame);
      q.head = (q.head + 1) % kQueue;
      --q.size;
    }
    if (q.size > 0) next = std::min(next, q.items[static_cast<std::size_t>(q.head)].due_ns);
    if (q.off_until_ns >= 0) next = std::min(next, q.off_until_ns);
  }
  return next;
}

}  // namespace aclm::sim_hal
