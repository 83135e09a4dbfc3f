#pragma once
// SimWorld: the one stepper that owns a MuJoCo scene (R robots + payload + terrain) and
// plays every robot's motor drivers at physics rate. Each robot's RobotHal view
// (sim_robot_hal.h) exchanges state and commands with it through lock-free triple buffers,
// so the same object serves both clocks:
//   --clock sim : lockstep. The stepper thread waits until every robot has written its
//                 command for the period (WaitForAllCommands), then StepControlPeriod(); WBC
//                 threads wait for the next tick (WaitForTick) before Read(). Simulated time
//                 advances only when every loop has finished its step: same seed → same run.
//   --clock wall: the stepper calls StepControlPeriod() from an absolute-time periodic loop;
//                 robots read the newest state and write whenever they like.
//
// Motor-driver law, per joint, every physics step (as the real drivers do at their rate):
//   τ = kp (q_des − q) + kd (dq_des − dq) + τ_ff, clamped to the joint's torque limit.
// Allocation: Create() allocates everything; StepPhysics/StepControlPeriod/Submit/Latest/
// grasp/truth calls never allocate, lock or throw (tested with the allocation guard).
//
// Thread ownership: StepPhysics, StepControlPeriod, Activate/ReleaseGrasp, Calc*Truth and
// model()/data() belong to the stepper thread; SubmitCommand/LatestState/lifecycle calls to
// robot i's thread.

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <random>
#include <string>

#include <mujoco/mujoco.h>

#include "aclm/base/triple_buffer.h"
#include "aclm/base/wake_event.h"
#include "aclm/hal/types.h"
#include "aclm/sim_hal/scene_builder.h"
#include "aclm/sim_hal/scene_spec.h"

namespace aclm::sim_hal {

inline constexpr int kMaxLatencySteps = 64;

struct SimParams {
  int control_decimation = 2;       // physics steps per control period (1 kHz / 2 = 500 Hz)
  int command_latency_steps = 0;    // physics steps from Write() to the command acting, ≤ 64
  double noise_q = 0.0;             // joint position noise, std dev, rad
  double noise_dq = 0.0;            // joint velocity noise, std dev, rad/s
  double noise_gyro = 0.0;          // rad/s
  double noise_accel = 0.0;         // m/s²
  std::uint64_t seed = 1;           // sensor-noise seed
  bool grasp_at_start = true;       // weld every robot to its handle in Create()
  double fault_damping_kd = 5.0;    // N·m·s/rad: motor damping mode after a fault
  double watchdog_s = 0.025;        // no command for this long → damping mode (driver watchdog)
};

enum class [[nodiscard]] SimStatus : std::int32_t {
  kOk = 0,
  kContactOverflow = 1,     // mjWARN_CONTACTFULL: contacts beyond nconmax were dropped
  kConstraintOverflow = 2,  // mjWARN_CNSTRFULL: constraints beyond njmax were dropped
  kUnstable = 3,            // bad qpos/qvel/qacc (MuJoCo reset the state) or non-finite state
  kInvalidRobot = 4,
  kNoPayload = 5,           // grasp call in a scene without payload
  kFaulted = 6,             // the world is latched in fault; call ClearFault()
};
const char* ToString(SimStatus s) noexcept;

// Ground truth for logging and tests (never fed to the controller).
struct RobotTruth {
  std::array<double, 3> p_WB{};      // trunk origin, world, m
  std::array<double, 4> quat_WB{};   // trunk orientation (w x y z)
  std::array<double, 3> v_WB{};      // trunk origin linear velocity, world, m/s
  std::array<double, 3> w_WB{};      // trunk angular velocity, world, rad/s
  std::array<double, 3> p_WCom{};    // combined B1 + Z1 CoM, world, m
  std::array<bool, hal::kFeet> foot_contact{};
  std::array<std::array<double, 3>, hal::kFeet> f_foot_W{};  // contact force on the foot, N
  std::array<double, 3> p_WHand{};   // hand site, world
  std::array<double, 4> quat_WHand{};
  bool grasped = false;
  // Achieved handle wrench: what the handle exerts ON THE ROBOT (DESIGN.md's f_ih, τ_ih),
  // world frame, torque about the handle point; from the weld's constraint force.
  std::array<double, 3> f_handle_W{};
  std::array<double, 3> tau_handle_W{};
};

struct PayloadTruth {
  std::array<double, 3> p_W0{};
  std::array<double, 4> quat_W0{};
  std::array<double, 3> v_W0{};
  std::array<double, 3> w_W0{};  // world
};

// The robots' side of the world: what robot i's HAL (sim_robot_hal.h) exchanges with the
// stepper — its commands in, its sensor readings out, its drivers' lifecycle — and the
// lockstep's arrivals and tick. By default inside the world; SimWorld::UsePorts moves it
// into memory the caller owns, such as a mapping shared with other processes
// (firmware/runtime/team_bus.h): then a robot's HAL can run in another process, through that
// process's copy of the world whose ports point to the same place.
struct SimRobotPort {
  base::TripleBuffer<hal::RobotCommand> command_in;  // robot → stepper
  base::TripleBuffer<hal::RobotState> state_out;     // stepper → robot
  std::atomic<std::uint8_t> lifecycle{static_cast<std::uint8_t>(hal::Lifecycle::kInactive)};
  // The tick generation of the period robot i last arrived in (lockstep): the stepper arrives
  // for a robot whose process is gone only once per period (ArriveFor).
  std::atomic<std::uint32_t> arrived_tick{0xffffffffu};
};
struct SimPorts {
  std::array<SimRobotPort, hal::kMaxRobots> robot;
  base::CompletionCounter arrivals;  // robots that have written this lockstep period
  base::WakeEvent tick;              // the stepper finished a period
};

class SimWorld {
 public:
  // Builds, compiles and indexes the scene, places robots and arms, optionally welds the
  // grasps, installs MuJoCo's error/warning handlers, and publishes the first state.
  // nullptr and *error (naming the field or MuJoCo's message) on failure.
  static std::unique_ptr<SimWorld> Create(const SceneSpec& spec, const SimParams& params,
                                          std::string* error);
  ~SimWorld();
  SimWorld(const SimWorld&) = delete;
  SimWorld& operator=(const SimWorld&) = delete;

  int robots() const noexcept { return index_.robots; }
  double time() const noexcept { return data_->time; }
  std::int64_t time_ns() const noexcept { return static_cast<std::int64_t>(steps_) * dt_ns_; }
  double physics_dt() const noexcept { return model_->opt.timestep; }
  double control_period() const noexcept { return model_->opt.timestep * params_.control_decimation; }
  std::int64_t physics_steps() const noexcept { return steps_; }

  // ---- stepper thread -------------------------------------------------------------------
  SimStatus StepPhysics() noexcept;        // one physics step (motor law at this rate)
  SimStatus StepControlPeriod() noexcept;  // control_decimation steps, then publish states
                                           // and start the next lockstep tick
  // Lockstep: blocks until every robot has submitted a command since the last tick.
  base::RtStatus WaitForAllCommands(const timespec* abs_deadline = nullptr) noexcept {
    return ports_->arrivals.Wait(abs_deadline);
  }

  // Called after every physics step with the model and data (nullptr: none). Set before the
  // stepper starts; the observer must not allocate, lock or throw (obstacle_monitor.h).
  using StepObserver = void (*)(void* context, const mjModel* m, const mjData* d);
  void SetStepObserver(StepObserver fn, void* context) noexcept {
    observer_ = fn;
    observer_context_ = context;
  }

  // ---- robot i's thread -----------------------------------------------------------------
  void SubmitCommand(int i, const hal::RobotCommand& cmd) noexcept;
  // Counts robot i as arrived for this lockstep period without a new command (the drivers
  // keep executing the previous one).
  void MarkArrived(int i) noexcept {
    ports_->arrivals.Arrive();
    ports_->robot[static_cast<std::size_t>(i)].arrived_tick.store(ports_->tick.generation(), std::memory_order_release);
  }
  // Stepper, lockstep: counts robot i as arrived in this period unless it has (a robot whose
  // process is gone: its drivers run on without commands). True if it counted it now.
  bool ArriveFor(int i) noexcept {
    if (ports_->robot[static_cast<std::size_t>(i)].arrived_tick.load(std::memory_order_acquire) == ports_->tick.generation()) {
      return false;
    }
    MarkArrived(i);
    return true;
  }
  // Newest published state; false if nothing new since the last call (still copied).
  bool LatestState(int i, hal::RobotState* out) noexcept;
  std::uint32_t tick() const noexcept { return ports_->tick.generation(); }
  base::RtStatus WaitForTick(std::uint32_t seen, const timespec* abs_deadline = nullptr) noexcept {
    return ports_->tick.WaitForChange(seen, abs_deadline);
  }
  hal::Lifecycle lifecycle(int i) const noexcept;
  void SetLifecycle(int i, hal::Lifecycle l) noexcept;

  // Set-up, before any loop runs: the ports move to `ports` (not owned; it must outlive the
  // world). `publish`: this world is the one that steps (the other processes' copies only
  // carry their robots' HALs): the newest readings are copied there and the lockstep's
  // arrivals reset, so that nothing is drawn from the noise generator again. The lifecycles
  // are the new ports' own (inactive until a HAL activates, which may be another process's).
  void UsePorts(SimPorts* ports, bool publish) noexcept;

  // ---- grasp (stepper thread) -----------------------------------------------------------
  // Writes the current gripper→payload relative pose into the weld's eq_data, then turns it
  // on: the payload does not jump. Release turns it off.
  SimStatus ActivateGrasp(int i) noexcept;
  SimStatus ReleaseGrasp(int i) noexcept;
  bool grasped(int i) const noexcept;

  // ---- ground truth (stepper thread) ----------------------------------------------------
  void CalcRobotTruth(int i, RobotTruth* out) noexcept;
  void CalcPayloadTruth(PayloadTruth* out) const noexcept;
  // FNV-1a hash of time, qpos, qvel and ctrl: equal for identical runs.
  std::uint64_t StateHash() const noexcept;

  // ---- faults ---------------------------------------------------------------------------
  bool faulted() const noexcept { return fault_ != SimStatus::kOk; }
  SimStatus last_fault() const noexcept { return fault_; }
  std::int64_t fault_count() const noexcept { return fault_count_; }
  void ClearFault() noexcept { fault_ = SimStatus::kOk; }
  // Torque each joint's driver applied in the last physics step (N·m).
  const std::array<double, hal::kJoints>& applied_torque(int i) const noexcept {
    return robot_[static_cast<size_t>(i)].tau_applied;
  }
  std::int64_t watchdog_trips(int i) const noexcept { return robot_[static_cast<size_t>(i)].watchdog_trips; }

  // ---- setup-time access ----------------------------------------------------------------
  mjModel* model() noexcept { return model_; }
  mjData* data() noexcept { return data_; }
  const SceneIndex& index() const noexcept { return index_; }
  const SceneSpec& spec() const noexcept { return spec_; }
  const SimParams& params() const noexcept { return params_; }
  // The generated MJCF (with keyframe "init" = the initial state); opens in MuJoCo's viewer.
  const std::string& scene_xml() const noexcept { return xml_; }
  bool WriteSceneXml(const std::string& path, std::string* error) const;
  double initial_hand_error() const noexcept { return initial_hand_error_; }

 private:
  SimWorld() = default;

  struct TimedCommand {
    hal::RobotCommand cmd;
    std::int64_t effective_step = 0;
  };
  struct RobotSlot {
    std::array<TimedCommand, kMaxLatencySteps + 2> queue{};  // latency line
    int queue_head = 0, queue_size = 0;
    hal::RobotCommand active{};        // the command the drivers are executing
    bool has_command = false;
    std::int64_t last_command_step = 0;
    std::int64_t watchdog_trips = 0;
    bool watchdog_tripped = false;     // latched until the next command arrives
    std::array<double, hal::kJoints> tau_applied{};
    std::uint64_t state_seq = 0;
    std::uint32_t imu_seq = 0;
  };

  void ApplyMotorLaw() noexcept;
  void PublishStates() noexcept;
  SimStatus CheckWarnings() noexcept;
  void LatchFault(SimStatus s) noexcept;

  SceneSpec spec_;
  SimParams params_;
  SceneIndex index_;
  std::string xml_;
  mjModel* model_ = nullptr;
  mjData* data_ = nullptr;
  std::int64_t steps_ = 0;
  std::int64_t dt_ns_ = 1000000;
  std::int64_t watchdog_steps_ = 25;
  std::array<RobotSlot, hal::kMaxRobots> robot_;
  std::array<int, mjNWARNING> warning_seen_{};
  SimStatus fault_ = SimStatus::kOk;
  std::int64_t fault_count_ = 0;
  double initial_hand_error_ = 0.0;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::unique_ptr<double[]> efc_scratch_;   // (njmax) one weld's constraint forces
  std::unique_ptr<double[]> qfrc_scratch_;  // (nv) their generalized force
  StepObserver observer_ = nullptr;
  void* observer_context_ = nullptr;
  SimPorts own_ports_;
  SimPorts* ports_ = &own_ports_;
};

}  // namespace aclm::sim_hal
