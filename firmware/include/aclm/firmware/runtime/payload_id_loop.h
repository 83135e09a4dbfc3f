#pragma once
// The payload identification loop of the runtime (docs/runtime.md, docs/estimation.md
// "Payload identification"; aclm run --identify-payload). A non-RT thread, `payload-id`: the
// mpc thread hands it one sample per solve (the payload pose it planned from and every
// robot's hand wrench) through an SPSC ring and wakes it; it runs the PayloadIdentifier and
// publishes the estimate through a triple buffer, which the mpc thread reads before its next
// solve and hands to the plan source (PlanSource::SetPayloadModel) once the mass counts as
// identified — the same kind of hand-off as a plan's.
//
//   --clock sim   lockstep: before each solve the mpc thread waits (with the lockstep
//                 deadline) until the sample of the previous solve is processed, so the model
//                 a solve uses depends on the simulated time only (a run is deterministic).
//   --clock wall  the mpc thread never waits: it takes the newest published estimate.
//
// Ownership: `identifier` and the statistics belong to the payload-id thread (read by the
// summary after the join); the ring's producer and the estimate's reader are the mpc thread.

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>

#include "aclm/base/spsc_ring.h"
#include "aclm/base/triple_buffer.h"
#include "aclm/base/wake_event.h"
#include "aclm/control/estimation/payload_identifier.h"

namespace aclm::firmware {

inline constexpr std::size_t kPayloadIdRingCapacity = 64;

// One sample as it crosses the ring (plain arrays: the ring copies bytewise); the payload-id
// thread turns it into a control::estimation::PayloadIdSample.
struct PayloadIdSampleMsg {
  double t = 0.0;
  int robots = 0;
  bool valid = false;
  std::array<double, 3> p_W0{};
  std::array<double, 9> R_W0{1, 0, 0, 0, 1, 0, 0, 0, 1};  // row-major
  std::array<std::array<double, 3>, hal::kMaxRobots> p_WHand{};
  std::array<std::array<double, 6>, hal::kMaxRobots> wrench_on_robot_W{};
};

struct PayloadIdLoopConfig {
  bool lockstep = true;
  double lockstep_timeout_s = 30.0;
  // The statistics' marks: the estimate this long after the first held sample (issue 12: the
  // mass within 5 % after 5 s of carrying).
  double report_after_s = 5.0;
};

struct PayloadIdLoop {
  PayloadIdLoopConfig config;
  std::unique_ptr<control::estimation::PayloadIdentifier> identifier;  // payload-id thread

  // Hand-offs: mpc → payload-id (samples, wake), payload-id → mpc (estimate, done).
  base::SpscRing<PayloadIdSampleMsg, kPayloadIdRingCapacity> samples;
  base::TripleBuffer<control::estimation::PayloadIdEstimate> estimate_out;
  base::WakeEvent wake;
  base::CompletionCounter done;  // lockstep: the sample handed over has been processed
  std::atomic<bool> stop{false};

  // Statistics (payload-id thread; read after the join).
  std::int64_t processed = 0, used = 0, invalid = 0, refused = 0;
  double first_held_t = -1.0;        // time of the first sample used
  control::estimation::PayloadIdEstimate at_report{};  // report_after_s after first_held_t
  bool have_report = false;
  double identified_t = -1.0;        // first time the mass counted as identified
  std::int64_t ns_max = 0;           // slowest Update, thread CPU ns
};

// The payload-id thread's loop until `stop` (waits on `wake`, with a 100 ms timeout under the
// wall clock).
void RunPayloadId(PayloadIdLoop* L) noexcept;

}  // namespace aclm::firmware
