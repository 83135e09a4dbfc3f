#pragma once
// One statistics and JSON writer for every `aclm bench …` and `aclm profile` (DESIGN.md
// "Benchmark output"):
//   {"meta": {git revision, build type, CPU model, core count, isa (the -march value), simd
//             (the vector extensions the compiler could use), N, dt, robots, threads, clock},
//    "results": [{"name", "unit", "n", "median", "p90", "p99", "p999", "max",
//                 optional "allocations", "gflops", "flops", tags ...}]}
// Non-RT code: it allocates freely. Timing benches call RequireReleaseBuild() first.

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace aclm::firmware {

struct Summary {
  std::int64_t n = 0;
  double median = 0, p90 = 0, p99 = 0, p999 = 0, max = 0, mean = 0, min = 0;
};
// Order statistics of `samples` (nearest-rank on the sorted copy). Empty input: all zero.
Summary Summarize(std::vector<double> samples);
// The nearest-rank q-quantile (q in (0, 1]) of `samples`, as Summarize's. Empty input: 0.
double Quantile(std::vector<double> samples, double q);

struct BenchResult {
  std::string name;
  std::string unit;  // "us", "ms", ...
  Summary stats;
  std::optional<std::int64_t> allocations;
  std::optional<double> flops;   // per call
  std::optional<double> gflops;  // flops / median time
  std::map<std::string, std::string> tags;       // "robots", "terrain", "solver", "metric"
  std::map<std::string, double> numbers;         // e.g. "residual_within_tol"
};

struct BenchMeta {
  int horizon_nodes = 0;  // N
  double dt = 0.0;
  int robots = 0;
  int threads = 1;
  std::string clock = "wall";
  std::map<std::string, std::string> extra;
};

class BenchReport {
 public:
  explicit BenchReport(BenchMeta meta);
  BenchResult& Add(BenchResult result);
  const std::vector<BenchResult>& results() const { return results_; }
  // Writes the JSON file; throws std::runtime_error naming the file on failure.
  void WriteJson(const std::string& path) const;
  std::string ToJson() const;
  // A human-readable table on stdout.
  void PrintTable() const;

 private:
  BenchMeta meta_;
  std::vector<BenchResult> results_;
};

// Build facts compiled into the binary.
const char* BuildType();
// The -march the binary was built for (ACLM_MARCH: "x86-64-v2", "x86-64-v3", "native", ...).
const char* Isa();
// The vector extensions enabled at compile time, e.g. "avx2 fma", "neon".
const char* SimdExtensions();
// The git revision built (generated at build time: toolchain/cmake/AclmGitRevision.cmake).
const char* GitRevision();
bool IsReleaseBuild();
// Timing benches call this first: prints why and returns false outside a Release build.
bool RequireReleaseBuild(const char* bench_name);
std::string CpuModel();
int CoreCount();

}  // namespace aclm::firmware
