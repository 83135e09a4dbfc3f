// Reading a black-box dump back (runtime/black_box_file.h, docs/reliability.md).
#include "aclm/firmware/runtime/black_box_file.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>

#include "aclm/firmware/core/safety.h"
#include "aclm/firmware/runtime/runtime_role.h"

namespace aclm::firmware {

namespace {

// Complete slots of one ring from the file's bytes, ordered by record number, cut to the window.
template <typename T>
std::vector<T> ReadRing(const char* p, std::int64_t capacity, std::int64_t window_ns, std::int64_t* torn) {
  struct Numbered {
    std::uint64_t n;
    T rec;
  };
  std::vector<Numbered> v;
  v.reserve(static_cast<std::size_t>(capacity));
  constexpr std::size_t kSlot = sizeof(BlackBoxSlot<T>);
  for (std::int64_t i = 0; i < capacity; ++i) {
    const char* s = p + static_cast<std::size_t>(i) * kSlot;
    std::uint64_t begin = 0, end = 0;
    Numbered x{};
    std::memcpy(&begin, s + offsetof(BlackBoxSlot<T>, begin), sizeof(begin));
    std::memcpy(&x.rec, s + offsetof(BlackBoxSlot<T>, rec), sizeof(T));
    std::memcpy(&end, s + offsetof(BlackBoxSlot<T>, end), sizeof(end));
    if (begin == 0 && end == 0) continue;  // never written
    if (begin != end) {
      ++*torn;
      continue;
    }
    x.n = begin;
    v.push_back(x);
  }
  std::sort(v.begin(), v.end(), [](const Numbered& a, const Numbered& b) { return a.n < b.n; });
  std::vector<T> out;
  out.reserve(v.size());
  for (const Numbered& x : v) out.push_back(x.rec);
  out.resize(KeepLastWindow(out.data(), out.size(), window_ns));
  return out;
}

std::string Field(const std::string& path, const char* field, long long got, const char* want) {
  return "black box '" + path + "': header field " + field + " is " + std::to_string(got) + ", expected " + want;
}

}  // namespace

bool ReadBlackBox(const std::string& path, BlackBoxContents* out, std::string* error) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) {
    *error = "black box '" + path + "' cannot be read: " + std::strerror(errno);
    return false;
  }
  std::string bytes;
  char buf[65536];
  for (;;) {
    const std::size_t n = std::fread(buf, 1, sizeof(buf), f);
    bytes.append(buf, n);
    if (n < sizeof(buf)) break;
  }
  const bool read_error = std::ferror(f) != 0;
  std::fclose(f);
  if (read_error) {
    *error = "black box '" + path + "' cannot be read (I/O error)";
    return false;
  }
  BlackBoxHeader& h = out->header;
  h = BlackBoxHeader{};
  if (bytes.size() < kBlackBoxHeaderBytesV1) {
    *error = "black box '" + path + "': " + std::to_string(bytes.size()) + " bytes, shorter than its " +
             std::to_string(kBlackBoxHeaderBytesV1) + "-byte header";
    return false;
  }
  // Version 1's header is version 2's without its last two fields (first_robot, part: 0,
  // the whole team's process).
  std::memcpy(static_cast<void*>(&h), bytes.data(), kBlackBoxHeaderBytesV1);
  if (std::memcmp(h.magic, kBlackBoxMagic, sizeof(h.magic)) != 0) {
    *error = "black box '" + path + "': not a black-box file (magic is not ACLMBBOX)";
    return false;
  }
  if (h.version != 1 && h.version != kBlackBoxVersion) {
    *error = Field(path, "version", h.version, "1 or 2 (this aclm reads versions 1 and 2)");
    return false;
  }
  const std::uint32_t header_bytes = h.version == 1 ? kBlackBoxHeaderBytesV1 : sizeof(BlackBoxHeader);
  if (h.header_bytes != header_bytes) {
    *error = Field(path, "header_bytes", h.header_bytes, std::to_string(header_bytes).c_str());
    return false;
  }
  if (h.version >= 2) {
    if (bytes.size() < sizeof(BlackBoxHeader)) {
      *error = "black box '" + path + "': " + std::to_string(bytes.size()) + " bytes, shorter than its " +
               std::to_string(sizeof(BlackBoxHeader)) + "-byte header";
      return false;
    }
    std::memcpy(&h, bytes.data(), sizeof(BlackBoxHeader));
  }
  if (h.wbc_record_bytes != sizeof(WbcRecord)) {
    *error = Field(path, "wbc_record_bytes", h.wbc_record_bytes, std::to_string(sizeof(WbcRecord)).c_str());
    return false;
  }
  if (h.mpc_record_bytes != sizeof(MpcRecord)) {
    *error = Field(path, "mpc_record_bytes", h.mpc_record_bytes, std::to_string(sizeof(MpcRecord)).c_str());
    return false;
  }
  if (h.robots < 0 || h.robots > hal::kMaxRobots) {
    *error = Field(path, "robots", h.robots, "0..8");
    return false;
  }
  if (h.first_robot < 0 || h.first_robot + h.robots > hal::kMaxRobots) {
    *error = Field(path, "first_robot", h.first_robot, ("0.." + std::to_string(hal::kMaxRobots - h.robots)).c_str());
    return false;
  }
  if (h.part < 0 || h.part > static_cast<int>(RuntimeRole::kRobot)) {
    *error = Field(path, "part", h.part, "0..3");
    return false;
  }
  constexpr std::int64_t kMaxSlots = 100'000'000;
  if (h.wbc_capacity < 0 || h.wbc_capacity > kMaxSlots) {
    *error = Field(path, "wbc_capacity", h.wbc_capacity, "0..1e8");
    return false;
  }
  if (h.mpc_capacity < 0 || h.mpc_capacity > kMaxSlots) {
    *error = Field(path, "mpc_capacity", h.mpc_capacity, "0..1e8");
    return false;
  }
  if (h.window_ns <= 0) {
    *error = Field(path, "window_ns", h.window_ns, "> 0");
    return false;
  }
  const std::size_t wbc_bytes = static_cast<std::size_t>(h.wbc_capacity) * sizeof(BlackBoxSlot<WbcRecord>);
  const std::size_t mpc_bytes = static_cast<std::size_t>(h.mpc_capacity) * sizeof(BlackBoxSlot<MpcRecord>);
  const std::size_t want = header_bytes + static_cast<std::size_t>(h.robots) * wbc_bytes + mpc_bytes;
  if (bytes.size() != want) {
    *error = "black box '" + path + "': " + std::to_string(bytes.size()) + " bytes, the header describes " +
             std::to_string(want) + " (truncated or not this format)";
    return false;
  }
  h.cause[kBlackBoxCauseChars - 1] = '\0';
  const char* p = bytes.data() + header_bytes;
  out->wbc.clear();
  out->torn = 0;
  for (int i = 0; i < h.robots; ++i) {
    out->wbc.push_back(ReadRing<WbcRecord>(p, h.wbc_capacity, h.window_ns, &out->torn));
    p += wbc_bytes;
  }
  out->mpc = ReadRing<MpcRecord>(p, h.mpc_capacity, h.window_ns, &out->torn);
  return true;
}

void PrintBlackBoxSummary(const BlackBoxContents& c, std::FILE* out) {
  const BlackBoxHeader& h = c.header;
  std::fprintf(out, "black box v%u, dump %d: reason %s", h.version, h.dump,
               ToString(static_cast<BlackBoxReason>(h.reason)));
  if (h.robot >= 0) std::fprintf(out, ", robot %d", h.robot);
  if (h.trigger_t_ns >= 0) std::fprintf(out, " at %.3f s", static_cast<double>(h.trigger_t_ns) * 1e-9);
  std::fprintf(out, "\n  cause: %s\n", h.cause[0] != '\0' ? h.cause : "-");
  if (h.part != 0) {
    std::fprintf(out, "  written by the %s part of a team in several processes%s\n",
                 ToString(static_cast<RuntimeRole>(h.part)), h.robots == 0 ? " (no robot's cycles)" : "");
  }
  std::fprintf(out, "  %d robot(s), WBC period %.3f ms, MPC period %.3f ms, window %.1f s, %lld torn slot(s) dropped\n",
               h.robots, static_cast<double>(h.period_ns) * 1e-6, static_cast<double>(h.mpc_period_ns) * 1e-6,
               static_cast<double>(h.window_ns) * 1e-9, static_cast<long long>(c.torn));
  for (std::size_t i = 0; i < c.wbc.size(); ++i) {
    const std::vector<WbcRecord>& v = c.wbc[i];
    if (v.empty()) {
      std::fprintf(out, "robot %zu: no cycles recorded\n", i + static_cast<std::size_t>(h.first_robot));
      continue;
    }
    std::fprintf(out, "robot %zu: %zu cycles, t %.3f .. %.3f s, final mode %s, plan stamp %.3f s\n",
                 i + static_cast<std::size_t>(h.first_robot), v.size(),
                 static_cast<double>(v.front().t_ns) * 1e-9, static_cast<double>(v.back().t_ns) * 1e-9,
                 ToString(static_cast<Mode>(v.back().mode)),
                 v.back().plan_stamp_ns >= 0 ? static_cast<double>(v.back().plan_stamp_ns) * 1e-9 : -1.0);
    std::fprintf(out, "  mode at %.3f s: %s", static_cast<double>(v.front().t_ns) * 1e-9,
                 ToString(static_cast<Mode>(v.front().mode)));
    for (std::size_t k = 1; k < v.size(); ++k) {
      if (v[k].mode == v[k - 1].mode) continue;
      std::fprintf(out, "; %.3f s: %s", static_cast<double>(v[k].t_ns) * 1e-9, ToString(static_cast<Mode>(v[k].mode)));
    }
    std::fprintf(out, "\n");
    for (int b = 0; b < kBlackBoxFaultBits; ++b) {
      long long n = 0;
      double first = 0.0, last = 0.0;
      for (const WbcRecord& r : v) {
        if ((r.faults & (1u << b)) == 0) continue;
        if (n == 0) first = static_cast<double>(r.t_ns) * 1e-9;
        last = static_cast<double>(r.t_ns) * 1e-9;
        ++n;
      }
      if (n > 0) {
        std::fprintf(out, "  fault %s: %lld cycle(s), first %.3f s, last %.3f s\n", kBlackBoxFaultNames[b], n, first,
                     last);
      }
    }
  }
  if (c.mpc.empty()) {
    std::fprintf(out, h.mpc_capacity == 0 ? "mpc: not recorded by this part\n" : "mpc: no solves recorded\n");
    return;
  }
  long long outcome[4] = {0, 0, 0, 0};
  double res_max = 0.0, solve_max = 0.0;
  int admm_max = 0;
  for (const MpcRecord& r : c.mpc) {
    if (r.outcome >= 0 && r.outcome < 4) ++outcome[r.outcome];
    if (std::isfinite(r.residual)) res_max = std::max(res_max, r.residual);
    solve_max = std::max(solve_max, static_cast<double>(r.solve_ns) * 1e-6);
    admm_max = std::max(admm_max, r.admm_iterations);
  }
  const MpcRecord& last = c.mpc.back();
  std::fprintf(out,
               "mpc: %zu solves, t %.3f .. %.3f s; publishable %lld, failed %lld, rejected plans %lld, rejected "
               "observations %lld; residual max %.3g last %.3g; ADMM iterations max %d; solve max %.2f ms\n",
               c.mpc.size(), static_cast<double>(c.mpc.front().t_ns) * 1e-9, static_cast<double>(last.t_ns) * 1e-9,
               outcome[kMpcPublishable], outcome[kMpcSolveFailed], outcome[kMpcRejectedPlan],
               outcome[kMpcRejectedObservation], res_max, last.residual, admm_max, solve_max);
}

bool WriteBlackBoxCsv(const BlackBoxContents& c, const std::string& prefix, std::string* error) {
  const std::string wpath = prefix + ".wbc.csv", mpath = prefix + ".mpc.csv";
  std::FILE* w = std::fopen(wpath.c_str(), "w");
  if (!w) {
    *error = "'" + wpath + "' cannot be written: " + std::strerror(errno);
    return false;
  }
  std::fprintf(w, "# aclm blackbox v%u reason=%s robot=%d trigger_t=%.6f cause=%s\n", c.header.version,
               ToString(static_cast<BlackBoxReason>(c.header.reason)), c.header.robot,
               static_cast<double>(c.header.trigger_t_ns) * 1e-9, c.header.cause);
  std::fprintf(w, "robot,t,cycle,mode,faults,plan_stamp,wbc_status,est_status,hal_read,hal_write,est_x,est_y,est_z,"
                  "est_vx,est_vy,est_vz,est_roll,est_pitch,est_yaw");
  for (const char* g : {"q", "dq", "tau", "cmd_q", "cmd_dq", "cmd_kp", "cmd_kd", "cmd_tau"}) {
    for (int j = 0; j < hal::kJoints; ++j) std::fprintf(w, ",%s%d", g, j);
  }
  std::fprintf(w, "\n");
  for (std::size_t i = 0; i < c.wbc.size(); ++i) {
    for (const WbcRecord& r : c.wbc[i]) {
      std::fprintf(w, "%zu,%.6f,%lld,%s,%u,%.6f,%d,%d,%d,%d", i + static_cast<std::size_t>(c.header.first_robot),
                   static_cast<double>(r.t_ns) * 1e-9,
                   static_cast<long long>(r.cycle), ToString(static_cast<Mode>(r.mode)), r.faults,
                   static_cast<double>(r.plan_stamp_ns) * 1e-9, r.wbc_status, r.est_status, r.hal_read, r.hal_write);
      for (float x : r.est_p) std::fprintf(w, ",%.6g", static_cast<double>(x));
      for (float x : r.est_v) std::fprintf(w, ",%.6g", static_cast<double>(x));
      for (float x : r.est_rpy) std::fprintf(w, ",%.6g", static_cast<double>(x));
      for (const auto* a : {&r.q, &r.dq, &r.tau, &r.cmd_q, &r.cmd_dq, &r.cmd_kp, &r.cmd_kd, &r.cmd_tau}) {
        for (float x : *a) std::fprintf(w, ",%.6g", static_cast<double>(x));
      }
      std::fprintf(w, "\n");
    }
  }
  const bool wok = std::fclose(w) == 0;
  std::FILE* m = std::fopen(mpath.c_str(), "w");
  if (!wok || !m) {
    *error = "'" + (wok ? mpath : wpath) + "' cannot be written: " + std::strerror(errno);
    if (m) std::fclose(m);
    return false;
  }
  std::fprintf(m, "t,solve,outcome,status,residual,admm_iterations,sqp_iterations,solve_ms,payload_ms,robots_ms,"
                  "consensus_ms\n");
  for (const MpcRecord& r : c.mpc) {
    std::fprintf(m, "%.6f,%lld,%d,%d,%.6g,%d,%d,%.4f,%.4f,%.4f,%.4f\n", static_cast<double>(r.t_ns) * 1e-9,
                 static_cast<long long>(r.solve), r.outcome, r.status, r.residual, r.admm_iterations, r.sqp_iterations,
                 static_cast<double>(r.solve_ns) * 1e-6, static_cast<double>(r.payload_ns) * 1e-6,
                 static_cast<double>(r.robots_ns) * 1e-6, static_cast<double>(r.consensus_ns) * 1e-6);
  }
  if (std::fclose(m) != 0) {
    *error = "'" + mpath + "' cannot be written: " + std::strerror(errno);
    return false;
  }
  return true;
}

}  // namespace aclm::firmware
