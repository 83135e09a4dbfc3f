#include "aclm/firmware/core/bench_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <thread>

#ifndef ACLM_BUILD_TYPE
#define ACLM_BUILD_TYPE "unknown"
#endif
#ifndef ACLM_MARCH
#define ACLM_MARCH "unknown"
#endif

namespace aclm::firmware {

namespace {
double NearestRank(const std::vector<double>& sorted, double q) {
  // Nearest-rank percentile: the smallest sample with at least q of the data at or below it.
  const auto n = static_cast<double>(sorted.size());
  auto rank = static_cast<std::size_t>(std::ceil(q * n));
  rank = std::clamp<std::size_t>(rank, 1, sorted.size());
  return sorted[rank - 1];
}
}  // namespace

Summary Summarize(std::vector<double> samples) {
  Summary s;
  if (samples.empty()) return s;
  std::sort(samples.begin(), samples.end());
  s.n = static_cast<std::int64_t>(samples.size());
  s.median = NearestRank(samples, 0.5);
  s.p90 = NearestRank(samples, 0.9);
  s.p99 = NearestRank(samples, 0.99);
  s.p999 = NearestRank(samples, 0.999);
  s.max = samples.back();
  s.min = samples.front();
  double sum = 0.0;
  for (double v : samples) sum += v;
  s.mean = sum / static_cast<double>(samples.size());
  return s;
}

double Quantile(std::vector<double> samples, double q) {
  if (samples.empty()) return 0.0;
  std::sort(samples.begin(), samples.end());
  return NearestRank(samples, q);
}

BenchReport::BenchReport(BenchMeta meta) : meta_(std::move(meta)) {}

BenchResult& BenchReport::Add(BenchResult result) {
  results_.push_back(std::move(result));
  return results_.back();
}

std::string BenchReport::ToJson() const {
  nlohmann::ordered_json meta;
  meta["git_revision"] = GitRevision();
  meta["build_type"] = BuildType();
  meta["cpu_model"] = CpuModel();
  meta["cores"] = CoreCount();
  meta["isa"] = Isa();
  meta["simd"] = SimdExtensions();
  meta["N"] = meta_.horizon_nodes;
  meta["dt"] = meta_.dt;
  meta["robots"] = meta_.robots;
  meta["threads"] = meta_.threads;
  meta["clock"] = meta_.clock;
  for (const auto& [k, v] : meta_.extra) meta[k] = v;

  nlohmann::ordered_json results = nlohmann::ordered_json::array();
  for (const BenchResult& r : results_) {
    nlohmann::ordered_json j;
    j["name"] = r.name;
    j["unit"] = r.unit;
    j["n"] = r.stats.n;
    j["median"] = r.stats.median;
    j["p90"] = r.stats.p90;
    j["p99"] = r.stats.p99;
    j["p999"] = r.stats.p999;
    j["max"] = r.stats.max;
    if (r.allocations) j["allocations"] = *r.allocations;
    if (r.flops) j["flops"] = *r.flops;
    if (r.gflops) j["gflops"] = *r.gflops;
    for (const auto& [k, v] : r.tags) j[k] = v;
    for (const auto& [k, v] : r.numbers) j[k] = v;
    results.push_back(std::move(j));
  }
  nlohmann::ordered_json doc;
  doc["meta"] = std::move(meta);
  doc["results"] = std::move(results);
  return doc.dump(2);
}

void BenchReport::WriteJson(const std::string& path) const {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot open '" + path + "' for writing");
  out << ToJson() << '\n';
  if (!out) throw std::runtime_error("failed writing '" + path + "'");
}

void BenchReport::PrintTable() const {
  std::printf("%-34s %-5s %7s %10s %10s %10s %10s %10s %8s\n", "name", "unit", "n", "median",
              "p90", "p99", "p99.9", "max", "allocs");
  for (const BenchResult& r : results_) {
    std::string name = r.name;
    for (const auto& [k, v] : r.tags) name += " " + k + "=" + v;
    std::printf("%-34s %-5s %7lld %10.3f %10.3f %10.3f %10.3f %10.3f %8s\n", name.c_str(),
                r.unit.c_str(), static_cast<long long>(r.stats.n), r.stats.median, r.stats.p90,
                r.stats.p99, r.stats.p999, r.stats.max,
                r.allocations ? std::to_string(*r.allocations).c_str() : "-");
  }
}

const char* BuildType() { return ACLM_BUILD_TYPE; }
const char* Isa() { return ACLM_MARCH[0] == '\0' ? "default" : ACLM_MARCH; }

const char* SimdExtensions() {
  // What the compiler was allowed to emit (predefined macros), widest first.
#if defined(__AVX512F__)
  return "avx512f avx2 fma";
#elif defined(__AVX2__) && defined(__FMA__)
  return "avx2 fma";
#elif defined(__AVX__)
  return "avx";
#elif defined(__SSE4_2__)
  return "sse4.2";
#elif defined(__ARM_NEON)
  return "neon";
#elif defined(__SSE2__)
  return "sse2";
#else
  return "none";
#endif
}
bool IsReleaseBuild() { return std::string(ACLM_BUILD_TYPE) == "Release"; }

bool RequireReleaseBuild(const char* bench_name) {
  if (IsReleaseBuild()) return true;
  std::fprintf(stderr,
               "aclm bench %s: refusing to time a '%s' build; timings are only meaningful in "
               "Release (cmake --preset release)\n",
               bench_name, BuildType());
  return false;
}

std::string CpuModel() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) {
        std::string v = line.substr(colon + 1);
        v.erase(0, v.find_first_not_of(' '));
        return v;
      }
    }
  }
  return "unknown";
}

int CoreCount() { return static_cast<int>(std::thread::hardware_concurrency()); }

}  // namespace aclm::firmware
