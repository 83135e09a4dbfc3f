// CanRobotHal frame handling (hal/can/src/can_backend.cc) on fuzzed traffic. The backend runs
// on a ManualCanClock over AF_UNIX seqpacket pairs (the real FdCanTransport code) against the
// motor-driver emulator, so handshakes succeed and the active paths are reached; the input is
// a script of operations: commands (some non-finite), polls, activate / deactivate / reset,
// extra frames written onto any bus while the backend waits (any id, length, RTR, extended,
// error frames with any class), emulator faults (drops, silence, dual skew) and clock jumps
// past the drivers' watchdog.
// Properties, after every operation:
//   - the state Read() returns is finite, every joint within its motors' ranges (position,
//     velocity, torque) and a valid IMU sample has a unit quaternion;
//   - a set-zero frame is never sent (the emulator counts every one it receives);
//   - a non-finite command is refused and sends nothing;
//   - no ACLM_DEMAND fires (its handler aborts with a message).
#include <linux/can/error.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <vector>

#include "aclm/base/check.h"
#include "aclm/hal/can/can_backend.h"
#include "aclm/sim_hal/motor_emulator.h"
#include "fuzz_bytes.h"
#include "fuzz_check.h"

namespace {

namespace hcan = ::aclm::hal::can;
namespace hal = ::aclm::hal;

using ::aclm::fuzz::Bytes;

void OnDemand(const char* expr, const char* what, const char* file, int line) {
  std::fprintf(stderr, "fuzz property failed: ACLM_DEMAND fired: %s (%s) at %s:%d\n", expr, what, file, line);
  std::abort();
}

// The emulator plus the script's own frames, released on the first pump of the next tick
// (while the backend collects replies: they count as frames of that tick).
struct Peer final : hcan::ManualCanClock::Peer {
  aclm::sim_hal::MotorEmulator* emu = nullptr;
  std::vector<hcan::FdCanTransport*> far;
  struct Injected {
    int bus;
    can_frame frame;
  };
  std::array<Injected, 16> pending{};
  int count = 0;
  std::int64_t Pump(std::int64_t now_ns) noexcept override {
    for (int i = 0; i < count; ++i) {
      const Injected& in = pending[static_cast<std::size_t>(i)];
      (void)far[static_cast<std::size_t>(in.bus)]->Send(in.frame);
    }
    count = 0;
    return emu->Pump(now_ns);
  }
};

struct Rig {
  hcan::CanBackendConfig config;
  hcan::ManualCanClock clock;
  Peer peer;  // before the backend: its destructor still ticks (exit frames) through the clock
  std::vector<std::unique_ptr<hcan::FdCanTransport>> near, far;
  std::unique_ptr<aclm::sim_hal::MotorEmulator> emu;
  std::unique_ptr<hcan::CanRobotHal> hal;
  std::array<double, hal::kJoints> q_bound{}, dq_bound{}, tau_bound{};

  Rig() {
    config.map = hcan::DefaultB1Z1BusMap("fuzz");
    config.kp_ramp_ticks = 10;
    config.handshake_timeout_ns = 50'000'000;  // a silent handshake ends in 25 ticks
    config.exit_on_signal = false;
    std::vector<hcan::CanTransport*> n, f;
    for (std::size_t b = 0; b < config.map.buses.size(); ++b) {
      std::unique_ptr<hcan::FdCanTransport> a, c;
      std::string err;
      FUZZ_CHECK(hcan::MakeSeqpacketPair(&a, &c, &err), "seqpacket pair: %s", err.c_str());
      n.push_back(a.get());
      f.push_back(c.get());
      peer.far.push_back(c.get());
      near.push_back(std::move(a));
      far.push_back(std::move(c));
    }
    aclm::sim_hal::EmulatorConfig ecfg;
    ecfg.map = config.map;
    ecfg.position_servo = true;
    emu = std::make_unique<aclm::sim_hal::MotorEmulator>(ecfg, f.data(), static_cast<int>(f.size()));
    peer.emu = emu.get();
    clock.set_peer(&peer);
    hal = std::make_unique<hcan::CanRobotHal>(config, n.data(), static_cast<int>(n.size()), &clock);
    // Each joint's bounds: the widest of its motors' ranges, through direction and offset.
    for (const hcan::MotorConfig& m : config.map.motors) {
      const hcan::MotorRange& r = config.map.models[static_cast<std::size_t>(m.model)].range;
      const auto j = static_cast<std::size_t>(m.joint);
      q_bound[j] = std::max(q_bound[j], std::max(std::fabs(r.p_min), std::fabs(r.p_max)) + std::fabs(m.offset));
      dq_bound[j] = std::max(dq_bound[j], std::max(std::fabs(r.v_min), std::fabs(r.v_max)));
      tau_bound[j] += std::max(std::fabs(r.t_min), std::fabs(r.t_max));  // a dual joint sums its two
    }
  }

  void Check(const char* after) {
    hal::RobotState s;
    (void)hal->Read(&s);
    for (int j = 0; j < hal::kJoints; ++j) {
      const hal::JointState& js = s.joints[static_cast<std::size_t>(j)];
      const auto k = static_cast<std::size_t>(j);
      FUZZ_CHECK(std::isfinite(js.q) && std::isfinite(js.dq) && std::isfinite(js.tau_est),
                 "joint %d state not finite after %s", j, after);
      FUZZ_CHECK(std::fabs(js.q) <= q_bound[k] + 1e-9, "joint %d q = %g beyond %g after %s", j, js.q, q_bound[k], after);
      FUZZ_CHECK(std::fabs(js.dq) <= dq_bound[k] + 1e-9, "joint %d dq = %g beyond %g after %s", j, js.dq, dq_bound[k],
                 after);
      FUZZ_CHECK(std::fabs(js.tau_est) <= tau_bound[k] + 1e-9, "joint %d tau = %g beyond %g after %s", j, js.tau_est,
                 tau_bound[k], after);
    }
    const hal::ImuState& imu = s.imu;
    bool finite = true;
    for (double v : imu.quat_wxyz) finite = finite && std::isfinite(v);
    for (double v : imu.gyro) finite = finite && std::isfinite(v);
    for (double v : imu.accel) finite = finite && std::isfinite(v);
    FUZZ_CHECK(finite, "IMU state not finite after %s", after);
    if (imu.valid) {
      const double n = std::sqrt(imu.quat_wxyz[0] * imu.quat_wxyz[0] + imu.quat_wxyz[1] * imu.quat_wxyz[1] +
                                 imu.quat_wxyz[2] * imu.quat_wxyz[2] + imu.quat_wxyz[3] * imu.quat_wxyz[3]);
      FUZZ_CHECK(std::fabs(n - 1.0) <= hcan::kQuatNormTolerance + 1e-12, "valid IMU quaternion norm %g after %s", n, after);
    }
    for (int m = 0; m < emu->motor_count(); ++m) {
      FUZZ_CHECK(emu->motor(m).zeros == 0, "set-zero sent to motor %d after %s", m, after);
    }
  }

  void Inject(Bytes* in) {
    const int frames = 1 + in->U8() % 8;
    for (int i = 0; i < frames && peer.count < static_cast<int>(peer.pending.size()); ++i) {
      Peer::Injected& inj = peer.pending[static_cast<std::size_t>(peer.count++)];
      inj.bus = in->U8() % static_cast<int>(config.map.buses.size());
      const std::uint8_t kind = in->U8();
      can_frame& f = inj.frame;
      f = can_frame{};
      switch (kind % 4) {
        case 0:  // on the bus's reply id: looks like a motor reply (the first byte picks the motor)
          f.can_id = config.map.buses[static_cast<std::size_t>(inj.bus)].reply_id;
          break;
        case 1:  // an IMU reply id
          f.can_id = config.map.imu.reply_base_id + in->U8() % 3;
          break;
        case 2:
          f.can_id = in->U16() & CAN_SFF_MASK;
          break;
        default:
          f.can_id = CAN_ERR_FLAG | (in->U16() & CAN_ERR_MASK);  // bus-off, controller, restarted, ...
          break;
      }
      if (kind & 0x10) f.can_id |= CAN_RTR_FLAG;
      if (kind & 0x20) f.can_id |= CAN_EFF_FLAG | (static_cast<std::uint32_t>(in->U16()) << 11);
      f.can_dlc = static_cast<std::uint8_t>((kind & 0x40) ? in->U8() % 9 : 6 + (kind >> 7) * 2);
      for (int b = 0; b < CAN_MAX_DLEN; ++b) f.data[b] = in->U8();
    }
  }

  hal::RobotCommand Command(Bytes* in, bool* finite) {
    hal::RobotCommand cmd{};
    const double kp = in->Unit() * 60.0;
    const double kd = in->Unit() * 3.0;
    for (int j = 0; j < hal::kJoints; ++j) {
      hal::JointCommand& jc = cmd.joints[static_cast<std::size_t>(j)];
      jc.q_des = in->Signed(4.0);
      jc.dq_des = in->Signed(10.0);
      jc.kp = kp;
      jc.kd = kd;
      jc.tau_ff = in->Signed(30.0);
    }
    *finite = true;
    const std::uint8_t bad = in->U8();
    if (bad < 32) {  // one field of one joint is not finite
      hal::JointCommand& jc = cmd.joints[static_cast<std::size_t>(bad % hal::kJoints)];
      const double v = (bad & 1) ? std::numeric_limits<double>::quiet_NaN() : std::numeric_limits<double>::infinity();
      switch ((bad >> 1) % 5) {
        case 0: jc.q_des = v; break;
        case 1: jc.dq_des = v; break;
        case 2: jc.kp = v; break;
        case 3: jc.kd = v; break;
        default: jc.tau_ff = v; break;
      }
      *finite = false;
    }
    return cmd;
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  (void)aclm::base::SetSafeStopHandler(&OnDemand);
  Rig rig;
  Bytes in(data, size);
  const std::int64_t period = 2'000'000;
  for (int op = 0; op < 96 && !in.empty(); ++op) {
    const std::uint8_t code = in.U8();
    const char* what = "?";
    switch (code % 8) {
      case 0: {
        bool finite = true;
        const hal::RobotCommand cmd = rig.Command(&in, &finite);
        const std::uint64_t frames_before = rig.hal->counters().bus[0].tx_frames;
        rig.clock.Advance(period);
        const hal::HalStatus st = rig.hal->Write(cmd);
        if (!finite) {
          FUZZ_CHECK(st == hal::HalStatus::kInvalidCommand, "a non-finite command returned %s", hal::ToString(st));
          FUZZ_CHECK(rig.hal->counters().bus[0].tx_frames == frames_before, "a non-finite command sent frames");
        }
        what = "Write";
        break;
      }
      case 1:
        rig.clock.Advance(period);
        (void)rig.hal->Poll();
        what = "Poll";
        break;
      case 2:
        (void)rig.hal->Activate();
        what = "Activate";
        break;
      case 3:
        (void)rig.hal->Deactivate();
        what = "Deactivate";
        break;
      case 4:
        (void)rig.hal->ResetFault();
        what = "ResetFault";
        break;
      case 5:
        rig.Inject(&in);
        what = "injected frames";
        break;
      case 6: {
        aclm::sim_hal::EmulatorFaults& f = rig.emu->faults();
        const std::uint8_t b = in.U8();
        f.drop_fraction = (b & 0x03) == 0 ? 0.0 : in.Unit() * 0.5;
        f.silent = (b & 0x04) != 0;
        f.silent_bus = (b & 0x08) ? in.U8() % static_cast<int>(rig.config.map.buses.size()) : -1;
        f.dual_skew_rad = (b & 0x10) ? in.Signed(0.2) : 0.0;
        f.garbage_every = (b & 0x20) ? 1 + in.U8() % 8 : 0;
        what = "emulator faults";
        break;
      }
      default:
        rig.clock.Advance(static_cast<std::int64_t>(in.U8()) * 1'000'000);  // up to 255 ms: watchdog gaps
        what = "clock jump";
        break;
    }
    rig.Check(what);
  }
  (void)aclm::base::SetSafeStopHandler(nullptr);
  return 0;
}
