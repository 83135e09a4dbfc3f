// WriteScenario (config.h): a ScenarioConfig back to TOML, every key written, defaults
// included, so that `aclm run --print-config` shows what the run uses and can be fed back
// (`--config FILE`). Numbers are the shortest text that reads back as the same double.
#include <cstdio>
#include <string>

#include "aclm/firmware/config/config.h"
#include "aclm/firmware/config/tuning.h"

namespace aclm::firmware {
namespace {

// A TOML basic string: quotes, backslashes and control characters escaped.
std::string Quoted(const std::string& v) {
  std::string out = "\"";
  for (const char c : v) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (u < 0x20 || u == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\u%04x", u);
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

template <std::size_t N>
std::string Array(const std::array<double, N>& a) {
  std::string out = "[";
  for (std::size_t i = 0; i < N; ++i) out += (i > 0 ? ", " : "") + TomlNumber(a[i]);
  return out + "]";
}

void Line(std::string* out, const char* key, const std::string& value) {
  *out += std::string(key) + " = " + value + "\n";
}

}  // namespace

std::string WriteScenario(const ScenarioConfig& s) {
  std::string o;
  Line(&o, "name", Quoted(s.name));
  Line(&o, "description", Quoted(s.description));
  Line(&o, "robot", Quoted(s.robot));
  Line(&o, "robots", std::to_string(s.robots));
  Line(&o, "payload", Quoted(s.payload));
  Line(&o, "terrain", Quoted(s.terrain));
  Line(&o, "duration", TomlNumber(s.duration));
  Line(&o, "speed", TomlNumber(s.speed));
  Line(&o, "yaw_rate", TomlNumber(s.yaw_rate));
  Line(&o, "speed_ramp", TomlNumber(s.speed_ramp));
  if (s.reference_lag > 0.0) Line(&o, "reference_lag", TomlNumber(s.reference_lag));

  o += "\n[start]\n";
  Line(&o, "position", Array(s.start_position));
  Line(&o, "yaw", TomlNumber(s.start_yaw));
  std::string formation = "[";
  for (std::size_t i = 0; i < s.formation.size(); ++i) formation += (i > 0 ? ", " : "") + Array(s.formation[i]);
  Line(&o, "formation", formation + "]");

  for (const WaypointConfig& w : s.waypoints) {
    o += "\n[[waypoints]]\n";
    Line(&o, "position", Array(w.position));
    Line(&o, "yaw", TomlNumber(w.yaw));
  }

  o += "\n[mpc]\n";
  Line(&o, "horizon", TomlNumber(s.mpc.horizon));
  Line(&o, "dt", TomlNumber(s.mpc.dt));
  Line(&o, "rate_hz", TomlNumber(s.mpc.rate_hz));
  Line(&o, "admm_iterations", std::to_string(s.mpc.admm.max_iterations));
  Line(&o, "sqp_iterations", std::to_string(s.mpc.admm.sqp.max_iterations));
  Line(&o, "rho", TomlNumber(s.mpc.admm.rho));
  Line(&o, "tolerance", TomlNumber(s.mpc.admm.tolerance));
  Line(&o, "stopping_metric", Quoted(planning::ToString(s.mpc.admm.stopping_metric)));
  Line(&o, "dual_tail_hold", std::to_string(s.mpc.admm.dual_tail_hold));
  Line(&o, "latency", TomlNumber(s.mpc.latency));

  o += "\n[gait]\n";
  Line(&o, "type", Quoted(ToString(s.gait.type)));
  o += WriteTuningKeys("gait", s);

  o += "\n[safety]\n";
  Line(&o, "max_tilt", TomlNumber(s.safety.max_tilt));
  Line(&o, "plan_stale_after", TomlNumber(s.safety.plan_stale_after));
  Line(&o, "mpc_overrun_limit", std::to_string(s.safety.mpc_overrun_limit));

  o += "\n[link]\n";
  Line(&o, "transport", Quoted(s.link.lcm ? "lcm" : "in_process"));
  Line(&o, "loss", TomlNumber(s.link.loss));
  Line(&o, "delay_min", TomlNumber(s.link.delay_min));
  Line(&o, "delay_max", TomlNumber(s.link.delay_max));
  Line(&o, "deadline", TomlNumber(s.link.deadline));
  Line(&o, "duplicate", TomlNumber(s.link.duplicate));
  Line(&o, "seed", std::to_string(s.link.seed));
  Line(&o, "partition_robot", std::to_string(s.link.partition_robot));
  Line(&o, "partition_from", TomlNumber(s.link.partition_from));
  Line(&o, "partition_to", TomlNumber(s.link.partition_to));
  Line(&o, "silence_after", TomlNumber(s.link.silence_after));
  Line(&o, "miss_limit", TomlNumber(s.link.miss_limit));

  o += "\n[model_error]\n";
  Line(&o, "payload_mass", TomlNumber(s.model_error.payload_mass));
  Line(&o, "payload_inertia", TomlNumber(s.model_error.payload_inertia));

  {
    const control::estimation::PayloadIdSettings& p = s.identification.settings;
    o += "\n[identification]\n";
    Line(&o, "enabled", s.identification.enabled ? "true" : "false");
    Line(&o, "cutoff_hz", TomlNumber(p.cutoff_hz));
    Line(&o, "forgetting_s", TomlNumber(p.forgetting_s));
    Line(&o, "force_std", TomlNumber(p.force_std));
    Line(&o, "torque_std", TomlNumber(p.torque_std));
    Line(&o, "mass_prior_std", TomlNumber(p.mass_prior_std));
    Line(&o, "com_prior_std", TomlNumber(p.com_prior_std));
    Line(&o, "inertia_prior_std", TomlNumber(p.inertia_prior_std));
    Line(&o, "mass_ratio_min", TomlNumber(p.mass_ratio_min));
    Line(&o, "mass_ratio_max", TomlNumber(p.mass_ratio_max));
    Line(&o, "inertia_ratio_min", TomlNumber(p.inertia_ratio_min));
    Line(&o, "inertia_ratio_max", TomlNumber(p.inertia_ratio_max));
    Line(&o, "com_max", TomlNumber(p.com_max));
    Line(&o, "settle_s", TomlNumber(p.settle_s));
    Line(&o, "mass_identified_std", TomlNumber(p.mass_identified_std));
    Line(&o, "inertia_identified_std", TomlNumber(p.inertia_identified_std));
  }

  o += "\n[wrench]\n";
  Line(&o, "mode", Quoted(ToString(s.wrench_mode)));

  o += "\n[telemetry]\n";
  Line(&o, "lcm_url", Quoted(s.telemetry.lcm_url));
  Line(&o, "rate_hz", TomlNumber(s.telemetry.rate_hz));

  o += "\n[commands]\n";
  if (!s.commands.key_file.empty()) Line(&o, "key_file", Quoted(s.commands.key_file));
  if (!s.commands.sequence_file.empty()) Line(&o, "sequence_file", Quoted(s.commands.sequence_file));
  Line(&o, "window_s", TomlNumber(s.commands.window_s));

  // The tuning tables, each once, in TuningKeys() order.
  std::string last;
  for (const TuningKey& k : TuningKeys()) {
    if (k.table == last || std::string(k.table) == "gait") continue;
    last = k.table;
    o += "\n[" + last + "]\n" + WriteTuningKeys(last, s);
  }
  return o;
}

}  // namespace aclm::firmware
