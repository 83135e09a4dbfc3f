#pragma once
// The black-box recorder of the runtime (docs/reliability.md "Black-box recorder"): the last
// 10 s of every loop — per WBC cycle the state, estimate, command, plan stamp, mode and
// faults; per MPC solve the residual, iterations, times and status — in one preallocated
// ring per loop, dumped to a file on a fault, SIGINT/SIGTERM, a failed ACLM_DEMAND, a run
// that ends with a non-zero status, or an LCM request.
//
// One writer per ring (that loop's thread): Push is a seqlock write into a fixed slot, no
// allocation, no lock, no throw. A dump copies the rings' raw slots with write(2) (no
// formatting, no allocation: it also runs from the ACLM_DEMAND handler while the loops still
// write); each slot carries its record's number before and after the record, so a slot being
// overwritten during the copy is recognised and dropped by the reader
// (runtime/black_box_file.h). The file format is documented in docs/reliability.md.

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "aclm/hal/types.h"

namespace aclm::firmware {

inline constexpr std::int64_t kBlackBoxWindowNs = 10'000'000'000;  // the last 10 s
inline constexpr std::int64_t kBlackBoxAfterNs = 500'000'000;     // a dump waits 0.5 s past its trigger
inline constexpr std::uint32_t kBlackBoxVersion = 2;  // 2: first_robot, part (a part of a team)
inline constexpr char kBlackBoxMagic[8] = {'A', 'C', 'L', 'M', 'B', 'B', 'O', 'X'};

// WbcRecord::faults bits.
enum BlackBoxFault : std::uint32_t {
  kBbStateNonFinite = 1u << 0,     // the HAL's reading held a NaN/Inf
  kBbBaseNonFinite = 1u << 1,      // the base state (estimate or truth) held a NaN/Inf
  kBbCommandNonFinite = 1u << 2,   // the WBC's command held a NaN (damping was sent instead)
  kBbEstimateNonFinite = 1u << 3,  // the estimate's position held a NaN/Inf
  kBbHalFault = 1u << 4,           // the HAL's lifecycle is kFault
  kBbCanDamping = 1u << 5,         // the CAN fault ladder latched damping
  kBbJointLimit = 1u << 6,         // a joint past its range (+ margin)
  kBbWbcFallback = 1u << 7,        // the WBC returned a non-kOk status
  kBbEstimatorFault = 1u << 8,     // the estimator returned a fault status
  kBbHalError = 1u << 9,           // HAL read or write returned an error
};
inline constexpr int kBlackBoxFaultBits = 10;
inline constexpr const char* kBlackBoxFaultNames[kBlackBoxFaultBits] = {
    "state_nonfinite", "base_nonfinite", "command_nonfinite", "estimate_nonfinite", "hal_fault",
    "can_damping",     "joint_limit",    "wbc_fallback",      "estimator_fault",    "hal_error"};

// One WBC cycle (robot i's wbc thread). Plain data, no padding (the file holds it as is).
struct WbcRecord {
  std::int64_t t_ns = 0;           // run time of the reading
  std::int64_t cycle = 0;          // the loop's iteration
  std::int64_t plan_stamp_ns = -1; // stamp of the plan in use (−1: none yet)
  std::int32_t mode = 0;           // Mode the cycle ran in
  std::uint32_t faults = 0;        // BlackBoxFault bits
  std::int16_t wbc_status = 0, est_status = 0, hal_read = 0, hal_write = 0;  // status values
  std::array<float, hal::kJoints> q{}, dq{}, tau{};                // (19) state read
  std::array<float, 3> est_p{}, est_v{};                           // estimate: position, velocity (world)
  std::array<float, 3> est_rpy{};                                  // estimate: roll, pitch, yaw
  std::array<float, hal::kJoints> cmd_q{}, cmd_dq{}, cmd_kp{}, cmd_kd{}, cmd_tau{};  // (19) command sent
  float pad = 0.0f;  // keeps the size a multiple of 8
};
static_assert(sizeof(WbcRecord) == 8 * 3 + 4 * 2 + 2 * 4 + 4 * (3 * hal::kJoints + 9 + 5 * hal::kJoints + 1),
              "WbcRecord has padding: the file format would change");

// One MPC solve (the mpc thread).
struct MpcRecord {
  std::int64_t t_ns = 0;         // stamp of the observation solved from
  std::int64_t solve = 0;        // the loop's solve count (1 = first)
  std::int64_t solve_ns = 0;     // thread CPU time of the solve
  std::int64_t payload_ns = 0, robots_ns = 0, consensus_ns = 0;  // ADMM stages (0: none)
  double residual = 0.0;         // consensus residual
  std::int32_t admm_iterations = 0, sqp_iterations = 0;
  std::int32_t status = 0;       // the source's own status (PlanSolveInfo::status)
  std::int32_t outcome = 0;      // MpcOutcome
};
static_assert(sizeof(MpcRecord) == 8 * 7 + 4 * 4, "MpcRecord has padding");

enum MpcOutcome : std::int32_t {
  kMpcPublishable = 0,         // solved, finite: may be published
  kMpcSolveFailed = 1,         // the plan source returned kFailed
  kMpcRejectedPlan = 2,        // solved, but a number was not finite
  kMpcRejectedObservation = 3, // the observation was not finite: not solved
};

// A ring slot: the record's number + 1 before and after it (0: never written).
template <typename T>
struct BlackBoxSlot {
  std::atomic<std::uint64_t> begin{0};
  T rec{};
  std::atomic<std::uint64_t> end{0};
};

// Fixed-capacity ring of the newest records, one writer. Capacity is set once (set-up,
// allocates); Push is the RT entry point.
template <typename T>
class BlackBoxRing {
 public:
  explicit BlackBoxRing(std::size_t capacity) : capacity_(capacity), slots_(new BlackBoxSlot<T>[capacity]) {}
  BlackBoxRing(const BlackBoxRing&) = delete;
  BlackBoxRing& operator=(const BlackBoxRing&) = delete;

  // Writer only. No allocation, no lock.
  void Push(const T& r) noexcept {
    const std::uint64_t n = next_;
    BlackBoxSlot<T>& s = slots_[n % capacity_];
    // `end` first, `begin` last: a reader that copies begin → rec → end while this runs sees
    // them differ (docs/reliability.md).
    s.end.store(n + 1, std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_release);
    s.rec = r;
    s.begin.store(n + 1, std::memory_order_release);
    next_ = n + 1;
    written_.store(n + 1, std::memory_order_release);
  }

  // Any thread: copies the complete records, oldest first, into `out` (room for capacity()).
  // Returns how many. A slot overwritten during the copy is left out.
  std::size_t Snapshot(T* out) const noexcept {
    const std::uint64_t w = written_.load(std::memory_order_acquire);
    const std::uint64_t first = w > capacity_ ? w - capacity_ : 0;
    std::size_t k = 0;
    for (std::uint64_t n = first; n < w; ++n) {
      const BlackBoxSlot<T>& s = slots_[n % capacity_];
      const std::uint64_t b = s.begin.load(std::memory_order_acquire);
      out[k] = s.rec;
      std::atomic_thread_fence(std::memory_order_acquire);
      const std::uint64_t e = s.end.load(std::memory_order_relaxed);
      if (b == n + 1 && e == n + 1) ++k;
    }
    return k;
  }

  std::size_t capacity() const noexcept { return capacity_; }
  std::uint64_t written() const noexcept { return written_.load(std::memory_order_acquire); }
  const BlackBoxSlot<T>* slots() const noexcept { return slots_.get(); }

 private:
  std::size_t capacity_;
  std::unique_ptr<BlackBoxSlot<T>[]> slots_;
  std::uint64_t next_ = 0;  // writer-owned
  std::atomic<std::uint64_t> written_{0};
};

// Keeps the records of the last `window_ns` before the newest one (t_ns > newest − window),
// in place, oldest first; `recs` is ordered by time. Returns how many remain.
template <typename T>
std::size_t KeepLastWindow(T* recs, std::size_t n, std::int64_t window_ns) noexcept {
  if (n == 0) return 0;
  const std::int64_t newest = recs[n - 1].t_ns;
  std::size_t first = 0;
  while (first < n && recs[first].t_ns <= newest - window_ns) ++first;
  for (std::size_t i = first; i < n; ++i) recs[i - first] = recs[i];
  return n - first;
}

// Why a dump was written (BlackBoxHeader::reason).
enum class BlackBoxReason : std::int32_t {
  kNone = 0,
  kFault = 1,      // a robot's transition to fault
  kSignal = 2,     // SIGINT/SIGTERM
  kDemand = 3,     // a failed ACLM_DEMAND (written from the safe-stop path)
  kExit = 4,       // the run ended with a non-zero status
  kRequest = 5,    // an operator's request over LCM (lcmt_mode_request 7)
};
const char* ToString(BlackBoxReason r) noexcept;

inline constexpr int kBlackBoxCauseChars = 192;

// The file's header (little-endian, as in memory on x86-64 and aarch64). Followed by, per
// robot (first_robot, first_robot + 1, …), `wbc_capacity` slots of (u64 begin, WbcRecord,
// u64 end), then `mpc_capacity` slots of (u64 begin, MpcRecord, u64 end). A process of a team
// in several parts records its own loops only: robot I's part robot I's ring and no MPC ring
// (mpc_capacity 0), the coordinator's part the MPC ring and no robot (docs/reliability.md).
// Version 1 (before 2026-12-25) had no first_robot and part: its header is 8 bytes shorter.
struct BlackBoxHeader {
  char magic[8];                   // "ACLMBBOX"
  std::uint32_t version = kBlackBoxVersion;
  std::uint32_t header_bytes = sizeof(BlackBoxHeader);
  std::uint32_t wbc_record_bytes = sizeof(WbcRecord);
  std::uint32_t mpc_record_bytes = sizeof(MpcRecord);
  std::int32_t robots = 0;
  std::int32_t reason = 0;         // BlackBoxReason
  std::int32_t robot = -1;         // the robot the reason names (−1: the team)
  std::int32_t dump = 0;           // 1 = the run's first dump
  std::int64_t wbc_capacity = 0;   // slots per robot
  std::int64_t mpc_capacity = 0;
  std::int64_t period_ns = 0;      // WBC period
  std::int64_t mpc_period_ns = 0;
  std::int64_t window_ns = kBlackBoxWindowNs;
  std::int64_t trigger_t_ns = 0;   // run time of the trigger
  char cause[kBlackBoxCauseChars]; // NUL-terminated
  std::int32_t first_robot = 0;    // the robot of the first ring (v2)
  std::int32_t part = 0;           // RuntimeRole of the process that wrote it: 0 the whole team (v2)
};
static_assert(sizeof(BlackBoxHeader) == 8 + 4 * 8 + 8 * 6 + kBlackBoxCauseChars + 4 * 2, "BlackBoxHeader has padding");
inline constexpr std::uint32_t kBlackBoxHeaderBytesV1 = sizeof(BlackBoxHeader) - 8;

// A dump asked for by another part of the team (TeamBus::black_box): the coordinator's part
// hands every robot's part the trigger of its own box (a fault, a signal, an operator's
// request), so that each part's file covers the same moment. Plain data.
struct BlackBoxTrigger {
  std::int32_t reason = 0;  // BlackBoxReason
  std::int32_t robot = -1;
  std::int64_t t_ns = 0;
  char cause[kBlackBoxCauseChars] = {};
};

struct BlackBoxConfig {
  int robots = 0;       // rings for robots first_robot .. first_robot + robots − 1
  int first_robot = 0;
  bool mpc = true;      // an MPC ring (the process runs the MPC loop)
  int part = 0;         // RuntimeRole, written into the header
  std::int64_t period_ns = 2'000'000;
  std::int64_t mpc_period_ns = 10'000'000;
  std::string path;  // the first dump; later ones <path>.2, <path>.3, … ("" → recorder off)
  int max_dumps = 16;
};

// The rings of every loop and the dump. Created in set-up; the rings' writers are the loops;
// Trigger may be called from any thread (RT-safe); Dump* from the main thread or the demand
// path.
class BlackBox {
 public:
  explicit BlackBox(const BlackBoxConfig& config);
  BlackBox(const BlackBox&) = delete;
  BlackBox& operator=(const BlackBox&) = delete;

  // Slots per ring so that the window is covered with one period to spare.
  static std::size_t CapacityFor(std::int64_t period_ns) noexcept;

  // Robot `robot`'s ring (scenario order), nullptr when this box does not record it.
  BlackBoxRing<WbcRecord>* wbc(int robot) noexcept {
    const int k = robot - config_.first_robot;
    return k >= 0 && k < config_.robots && k < hal::kMaxRobots ? wbc_[static_cast<std::size_t>(k)].get() : nullptr;
  }
  BlackBoxRing<MpcRecord>* mpc() noexcept { return mpc_.get(); }  // nullptr without config.mpc
  // The pending trigger (pending() true), for the other parts of a team.
  BlackBoxTrigger pending_trigger() const noexcept;
  const BlackBoxConfig& config() const noexcept { return config_; }

  // Any thread, RT-safe: asks for a dump (the first request until the next dump wins; later
  // ones are counted). `t_ns` is the run time, `cause` is copied.
  void Trigger(BlackBoxReason reason, int robot, std::int64_t t_ns, const char* cause) noexcept;
  bool pending() const noexcept { return pending_.load(std::memory_order_acquire); }

  // Main thread: writes the pending dump once the run time `now_ns` is kBlackBoxAfterNs past
  // its trigger (the box then shows what followed the fault: the damping), or at once with
  // `force` (the loops have ended). Returns its path ("" when none was written); `error` says
  // why a write failed.
  std::string DumpPending(std::int64_t now_ns, bool force, std::string* error);
  // Writes a dump now (also the demand path: only open/write/rename/close, no allocation).
  // Returns false when the file cannot be written (errno is kept).
  bool DumpNow(BlackBoxReason reason, int robot, std::int64_t t_ns, const char* cause) noexcept;
  int dumps() const noexcept { return dumps_.load(std::memory_order_relaxed); }
  const char* last_path() const noexcept { return last_path_.data(); }

  // While installed, a failed ACLM_DEMAND writes this box (after the safe-stop handler's
  // damping) before the process aborts.
  void InstallDemandRecorder() noexcept;
  void ReleaseDemandRecorder() noexcept;

 private:
  BlackBoxConfig config_;
  std::array<std::unique_ptr<BlackBoxRing<WbcRecord>>, hal::kMaxRobots> wbc_{};
  std::unique_ptr<BlackBoxRing<MpcRecord>> mpc_;
  std::atomic<bool> pending_{false};
  std::atomic<bool> claiming_{false};
  BlackBoxReason pending_reason_ = BlackBoxReason::kNone;
  int pending_robot_ = -1;
  std::int64_t pending_t_ns_ = 0;
  std::array<char, kBlackBoxCauseChars> pending_cause_{};
  std::atomic<int> dumps_{0};
  std::atomic<bool> writing_{false};
  std::array<char, 4096> last_path_{};
  bool demand_installed_ = false;
};

// Fills a record's state, estimate and command arrays (the robot loop sets the rest).
void FillWbcRecord(const hal::RobotState& state, const double* est_p, const double* est_v, const double* est_rpy,
                   const hal::RobotCommand& cmd, WbcRecord* r) noexcept;

}  // namespace aclm::firmware
