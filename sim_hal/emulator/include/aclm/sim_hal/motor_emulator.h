#pragma once
// The motor-driver emulator core: answers CAN frames exactly as MIT-Cheetah drivers and the
// project's CAN IMU would (docs/can.md), over any CanTransport. Each joint is a rigid
// inertia with viscous friction driven by its motor(s): τ_m = kp (q_des − q) + kd (dq_des −
// dq) + τ_ff in motor mode (clamped to the model's torque range), zero in rest mode; no
// gravity, no joint limits (the MuJoCo robot model is not used here).
//
// Driver behaviour: enter / exit / set-zero frames switch mode or re-zero the encoder; every
// well-formed frame addressed to a motor is answered with its state; a motor in motor mode
// that receives nothing for `watchdog_ns` falls back to rest mode. The IMU answers each
// request with three frames (a stationary trunk; seq counts requests).
//
// Fault injection: drop a fraction of replies, delay every reply, add garbage frames, inject
// bus-off error frames (then silence, then a "restarted" error frame), go silent, and skew
// the second motor of a dual-motor joint.
//
// Pump(now) is RT-safe (no allocation after construction). It is a ManualCanClock::Peer so a
// backend on simulated time drives it deterministically in unit tests.

#include <array>
#include <cstdint>

#include "aclm/hal/can/bus_map.h"
#include "aclm/hal/can/can_clock.h"
#include "aclm/hal/can/mit_codec.h"
#include "aclm/hal/can/transport.h"

namespace aclm::sim_hal {

namespace hcan = ::aclm::hal::can;

struct EmulatedJoint {
  double inertia = 0.05;   // kg·m² at the joint
  double friction = 0.1;   // N·m·s/rad viscous
  // N·m Coulomb friction (stiction) of the gearbox: a torque below it does not move a joint at
  // rest. 0 by default (the unit tests' torque law); `--stiction` of the emulator binary. The
  // MIT codec cannot send τ = 0 exactly (half an LSB: 0.037 N·m on the calves' ±150 N·m):
  // without stiction that bias creeps a damped joint at 0.04 rad/s of wall time, radians in a
  // slow lockstep run under qemu (tests/vcan/scripts/run_can_reset.sh).
  double stiction = 0.0;
  double q0 = 0.0;         // rad, initial joint angle
};

struct EmulatorFaults {
  double drop_fraction = 0.0;   // of motor and IMU replies, 0..1 (seeded PRNG)
  std::int64_t delay_ns = 0;    // every reply leaves this long after its command arrived
  int garbage_every = 0;        // after every N-th reply on a bus, one garbage frame (0: off)
  bool silent = false;          // answer nothing (driver keeps running)
  int silent_bus = -1;          // −1: all buses, else only this one
  double dual_skew_rad = 0.0;   // added to the reading of a dual joint's second motor
  std::uint64_t seed = 1;
};

struct EmulatorConfig {
  hcan::BusMap map;
  std::array<EmulatedJoint, hal::kJoints> joints{};
  std::int64_t watchdog_ns = 25'000'000;
  std::int64_t physics_dt_ns = 100'000;
  hal::ImuState imu{};  // reported orientation etc. (seq is the emulator's own counter)
  // An ideal position servo instead of the torque law: a joint whose (first) motor is in
  // motor mode with kp > 0 sits at the commanded q_des, dq_des. For protocol runs of a whole
  // controller (`aclm run --hal can`): without gravity or contacts the torque law would let
  // the WBC's feed-forward torques swing the joints past their limits.
  bool position_servo = false;
  EmulatorFaults faults{};
  EmulatorConfig() { imu.accel = {0.0, 0.0, 9.81}; }
};

struct EmulatedMotor {
  bool motor_mode = false;
  double zero = 0.0;                // encoder zero (set-zero frame), motor rad
  hal::JointCommand cmd{};          // last command, motor frame
  double tau = 0.0;                 // applied torque, motor frame
  std::int64_t last_rx_ns = 0;
  std::uint64_t rx_frames = 0, commands = 0, replies = 0, dropped = 0;
  std::uint64_t enters = 0, exits = 0, zeros = 0, watchdog_trips = 0, wrong_length = 0;
};

struct EmulatorCounters {
  std::uint64_t rx_frames = 0, unknown_id = 0, garbage_sent = 0, error_frames_sent = 0;
  std::uint64_t imu_requests = 0, imu_replies = 0, delayed_overflow = 0, tx_failures = 0;
};

class MotorEmulator final : public hcan::ManualCanClock::Peer {
 public:
  MotorEmulator(const EmulatorConfig& config, hcan::CanTransport* const* transports, int transport_count,
                const hcan::MotorCodec& codec = hcan::DefaultMitCodec());

  // Steps the joints to `now_ns`, answers every waiting frame, releases due delayed replies.
  // Returns the time of its next own event (a delayed reply, the end of a bus-off), or
  // INT64_MAX.
  std::int64_t Pump(std::int64_t now_ns) noexcept override;

  // Sends a bus-off error frame on `bus` now, stays silent there for `duration_ns`, then
  // sends a "controller restarted" error frame and answers again.
  void InjectBusOff(int bus, std::int64_t now_ns, std::int64_t duration_ns) noexcept;

  EmulatorFaults& faults() noexcept { return config_.faults; }
  const EmulatedMotor& motor(int m) const noexcept { return motor_[static_cast<std::size_t>(m)]; }
  double joint_q(int j) const noexcept { return q_[static_cast<std::size_t>(j)]; }
  double joint_dq(int j) const noexcept { return dq_[static_cast<std::size_t>(j)]; }
  void set_joint_q(int j, double q) noexcept { q_[static_cast<std::size_t>(j)] = q; }
  const EmulatorCounters& counters() const noexcept { return counters_; }
  int motor_count() const noexcept { return motor_count_; }

 private:
  struct Pending {
    std::int64_t due_ns = 0;
    can_frame frame{};
  };
  static constexpr int kQueue = 512;
  struct BusQueue {
    std::array<Pending, kQueue> items{};
    int head = 0, size = 0;
    std::uint64_t replies = 0;       // for garbage_every
    int garbage_kind = 0;
    std::int64_t off_until_ns = -1;  // bus-off silence
  };

  void Step(std::int64_t now_ns) noexcept;
  void HandleFrame(int bus, const can_frame& f, std::int64_t now_ns) noexcept;
  void Reply(int bus, const can_frame& f, std::int64_t now_ns) noexcept;
  void SendNow(int bus, const can_frame& f) noexcept;
  bool Silent(int bus, std::int64_t now_ns) const noexcept;
  bool Drop() noexcept;
  double MotorQ(int m) const noexcept;
  double MotorDq(int m) const noexcept;

  EmulatorConfig config_;
  const hcan::MotorCodec& codec_;
  int bus_count_ = 0;
  int motor_count_ = 0;
  std::array<hcan::CanTransport*, hcan::kMaxBuses> transport_{};
  std::array<BusQueue, hcan::kMaxBuses> queue_{};
  std::array<EmulatedMotor, hcan::kMaxMotors> motor_{};
  std::array<hcan::MotorRange, hcan::kMaxMotors> range_{};
  std::array<double, hal::kJoints> q_{}, dq_{};
  std::array<std::array<std::int8_t, 256>, hcan::kMaxBuses> motor_of_id_{};
  std::array<bool, hcan::kMaxMotors> second_of_dual_{};
  std::int64_t sim_ns_ = -1;
  std::uint64_t rng_ = 1;
  std::uint32_t imu_seq_ = 0;
  EmulatorCounters counters_{};
};

}  // namespace aclm::sim_hal
