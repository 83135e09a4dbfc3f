// aclm run: the whole team in one process on the simulated or the CAN HAL, with the
// real RT threads (firmware/include/aclm/firmware/runtime/team_runtime.h, docs/firmware.md).
#include <cstdio>
#include <exception>
#include <memory>

#include "aclm/firmware/cli/command_registry.h"
#include "aclm/firmware/config/config.h"
#include "aclm/firmware/runtime/team_runtime.h"

namespace {

using aclm::firmware::RunOptions;

// --print-config: the scenario as the run would load it (every key, the compiled defaults
// filled in), as TOML that `--config FILE` reads back to the same configuration. The robot,
// payload and terrain are the files of the names it gives, on the same search path.
int PrintConfig(const RunOptions& o) {
  using namespace aclm::firmware;
  try {
    const ConfigSearchPath search = ConfigSearchPath::ForThisProcess(o.config_dirs);
    ResolvedScenario r =
        o.config_file.empty() ? ResolveScenario(search, o.scenario) : ResolveScenarioFile(search, o.config_file);
    ApplyPayloadOverrides(o, &r);  // --model-error-* show in [model_error], --wrench-mode in [wrench]
    std::printf("# aclm run --print-config: scenario '%s' with every key (defaults filled in).\n"
                "# Feed it back with --config FILE; robot, payload and terrain are found by name.\n%s",
                r.scenario.name.c_str(), WriteScenario(r.scenario).c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "aclm: %s\n", e.what());
    return kExitFailure;
  }
}

// `aclm run` (the whole team, or with --robot I one robot of a team in several processes),
// `aclm sim-serve` and `aclm coordinate` (the simulator's and the coordinator's parts): the
// same options, since every part of a team must run the same scenario, seed, duration, ...
aclm::firmware::RunFn SetupRun(CLI::App& cmd, aclm::firmware::RuntimeRole part) {
  using aclm::firmware::RuntimeRole;
  auto o = std::make_shared<RunOptions>();
  o->part = part;
  if (part == RuntimeRole::kTeam) {
    cmd.add_option("--robot", o->robot,
                   "run only robot I's loop (HAL, estimator, WBC) as one part of a team in several processes "
                   "(with --bus; aclm launch starts every part)")
        ->check(CLI::Range(0, aclm::hal::kMaxRobots - 1));
  }
  cmd.add_option("--bus", o->bus,
                 part == RuntimeRole::kTeam
                     ? "with --robot: the team bus (shared memory /dev/shm/NAME) that aclm launch created"
                     : "the team bus (shared memory /dev/shm/NAME) that aclm launch created")
      ->required(part != RuntimeRole::kTeam);
  cmd.add_flag("--mirror-ports", o->mirror_ports,
               "a part of a team in several processes, --clock wall: the coordinator keeps robot i's ports (window, "
               "receipt, plan header, observation, safety inputs, mode, HAL reset, black-box trigger) on its own "
               "bus and mirrors them over UDP multicast (docs/deployment.md, port mirrors)");
  cmd.add_option("--team-ttl", o->team_ttl,
                 "a part of a team in several processes: multicast TTL of the team's UDP traffic (0: this host, "
                 "as aclm launch; 1: the robots' subnet, one aclm per computer)")
      ->check(CLI::Range(0, 32))
      ->capture_default_str();
  cmd.add_option("--mirror-loss", o->mirror_loss,
                 "--mirror-ports: probability that each end drops a datagram it sends (fault injection, 0..1)");
  cmd.add_option("--clock-drift-ppm", o->clock_drift_ppm,
                 "--mirror-ports --hal can, robot I's part: its clock gains X us per second from the run's start "
                 "(fault injection: a drifting crystal; team time follows it, docs/deployment.md)")
      ->check(CLI::Range(-500.0, 500.0));
  cmd.add_option("--hal", o->hal, "HAL backend: sim (MuJoCo) | can (SocketCAN)")
      ->check(CLI::IsMember({"sim", "can"}))
      ->capture_default_str();
  cmd.add_option("--scenario", o->scenario, "scenario name (firmware/config/scenarios)")->capture_default_str();
  cmd.add_option("--config", o->config_file, "scenario file instead of --scenario");
  cmd.add_option("--config-dir", o->config_dirs, "extra configuration directory (searched first)");
  cmd.add_option("--duration", o->duration, "seconds of run time (default: the scenario's)")
      ->check(CLI::NonNegativeNumber);
  cmd.add_option("--planner", o->planner, "plan source: mpc (the distributed MPC) | reference (simple walk reference)")
      ->check(CLI::IsMember({"mpc", "reference"}))
      ->capture_default_str();
  cmd.add_option("--motion", o->motion,
                 "reference plan source's program: auto (the scenario's: trot in place 1 s, walk to the goal) | "
                 "stand | trot (in place until the end) | walk (trot in place 2 s, walk to the goal); "
                 "only auto where the MPC plans")
      ->check(CLI::IsMember({"auto", "stand", "trot", "walk"}))
      ->capture_default_str();
  cmd.add_option("--clock", o->clock, "sim (lockstep, deterministic; with --hal can the period is simulated, the frames real) | wall (real time)")
      ->check(CLI::IsMember({"sim", "wall"}))
      ->capture_default_str();
  cmd.add_flag("--rt", o->rt, "SCHED_FIFO for the RT threads (wbc 80, stepper 85, mpc 60)");
  cmd.add_option("--cpus", o->cpus, "CPU list (0,1 or 0-3) for wbc-0..wbc-R-1, mpc, stepper, mpc-robot-0..R-1, in this order");
  cmd.add_flag("--allow-non-rt", o->allow_non_rt, "--hal can: run even when an RT setting was refused");
  cmd.add_flag("--ground-truth", o->ground_truth, "sim: the WBC uses the simulator's base state");
  cmd.add_option("--log", o->log, "CSV log, one row per WBC cycle");
  cmd.add_option("--blackbox", o->black_box,
                 "Black-box file: the last 10 s of every loop, written on a fault, SIGINT/SIGTERM, a failed "
                 "ACLM_DEMAND, a non-zero exit or an LCM request (default: off with --hal sim, "
                 "aclm-blackbox.bin with --hal can); read it with aclm blackbox FILE");
  cmd.add_option("--render", o->render, "PNG of the final state (sim)");
  cmd.add_option("--plot", o->plot, "PNG plot of the --log CSV (needs python3-matplotlib)");
  auto no_outputs = std::make_shared<bool>(false);
  cmd.add_flag("--no-outputs", *no_outputs,
               "sim: do not write the default aclm-run.csv, aclm-run.png and aclm-run-plot.png (nor the black box "
               "aclm-run-blackbox.bin on a fault)");
  cmd.add_option("--payload-mass", o->payload_mass,
                 "sim: the TRUE payload mass in kg (its inertia scaled alike); the model follows it unless "
                 "--model-error-* or [model_error] set an error")
      ->check(CLI::Range(1e-6, 500.0));
  cmd.add_option("--model-error-mass", o->model_error_mass,
                 "relative payload mass error of the planner's and WBC's model: modelled = true x (1 + E) "
                 "(overrides [model_error] payload_mass)")
      ->check(CLI::Range(-0.9, 4.0));
  cmd.add_option("--model-error-inertia", o->model_error_inertia,
                 "relative payload inertia error of the model, modelled = true x (1 + E) (overrides "
                 "[model_error] payload_inertia)")
      ->check(CLI::Range(-0.9, 4.0));
  cmd.add_option("--wrench-mode", o->wrench_mode,
                 "handle wrench the MPC plans and the WBC tracks: full | force (torques held at zero) | torque_x "
                 "(torque about the handle's x axis only); overrides [wrench] mode")
      ->check(CLI::IsMember({"full", "force", "torque_x"}));
  cmd.add_flag("--identify-payload", o->identify_payload,
               "identify the payload's mass, CoM and inertia online from the hands' wrenches and plan with the "
               "estimate (sets [identification] enabled; docs/estimation.md)");
  cmd.add_option("--link", o->link_transport,
                 "how the ADMM iterates travel: in_process (read in place) | lcm (each one encoded as its LCM "
                 "message over a simulated network; overrides [link] transport; docs/deployment.md)")
      ->check(CLI::IsMember({"in_process", "lcm"}));
  cmd.add_option("--link-loss", o->link_loss, "--link lcm: probability that an ADMM message is lost (0..1)");
  cmd.add_option("--link-delay-ms", o->link_delay_ms,
                 "--link lcm: every message's delay, uniform in [0, MAX] or [MIN, MAX] ms (MAX or MIN:MAX)");
  cmd.add_option("--link-deadline-ms", o->link_deadline_ms,
                 "--link lcm: a message later than this misses its ADMM iteration (default 2 ms)");
  cmd.add_option("--link-duplicate", o->link_duplicate, "--link lcm: probability that a message arrives twice");
  cmd.add_option("--link-partition", o->link_partition,
                 "--link lcm: robot ROBOT unreachable from FROM to TO s of run time (ROBOT:FROM:TO); silent "
                 "longer than [link] silence_after, it holds the team");
  cmd.add_option("--link-seed", o->link_seed, "--link lcm: seed of the link's faults");
  cmd.add_option("--seed", o->seed, "simulator sensor-noise seed")->capture_default_str();
  cmd.add_option("--noise", o->noise, "sensor-noise scale (0: none, 1: the documented levels)")
      ->check(CLI::NonNegativeNumber);
  cmd.add_option("--lcm-url", o->lcm_url,
                 "LCM provider for telemetry and commands (default: the scenario's [telemetry] lcm_url, "
                 "udpm://239.255.76.67:7667?ttl=0 unless set)");
  cmd.add_flag("!--no-telemetry", o->telemetry, "do not start LCM telemetry");
  cmd.add_option("--can-config", o->can_config,
                 "CAN config name (config/can) or file; a,b,... one per robot (one for all: robot i's "
                 "interfaces are renumbered by i x its bus count)")
      ->capture_default_str();
  cmd.add_option("--can-interfaces", o->can_interfaces,
                 "override every robot's bus interfaces, robot 0's first: can0,can1,...");
  cmd.add_flag("!--no-auto", o->auto_carry, "wait for LCM mode requests instead of sequencing to carry");
  cmd.add_flag("--auto-rearm", o->auto_rearm,
               "after a fault and an operator reset, sequence the team back to carry by itself (off: stand/carry "
               "need an operator request)");
  cmd.add_flag("--insecure-commands", o->insecure_commands,
               "--hal can: accept goal/stand/carry/reset over LCM without a MAC (any host on the LAN can "
               "move the robots; printed loudly)");
  cmd.add_option("--mpc-stop-after", o->mpc_stop_after, "drill: the MPC stops publishing after S seconds");
  cmd.add_option("--nan-drill-at", o->nan_drill_at, "drill: robot 0's WBC output carries a NaN from S seconds on");
  cmd.add_option("--drill-hal-fault-at", o->hal_fault_drill_at,
                 "drill (--hal sim): robot 0's simulated drivers latch a fault at S seconds (cleared only by an "
                 "operator reset: aclm command reset)");
  cmd.add_option("--drill-hang-mpc-at", o->hooks.stall_mpc_after_s,
                 "drill (--clock sim): the MPC solve never returns from S seconds on (the lockstep timeout ends the "
                 "run in the safe stop)");
  cmd.add_option("--lockstep-timeout", o->lockstep_timeout_s,
                 "--clock sim: a lockstep wait longer than S wall seconds is a hung loop (ACLM_DEMAND, the safe stop)")
      ->check(CLI::Range(0.001, 1e6))
      ->capture_default_str();
  cmd.add_option("--dump-wbc-problems", o->dump_wbc_problems,
                 "write one robot's HQP problems (and the solver's x) of a run-time window to FILE, as an `aclm "
                 "bench hqp --sequence` file (docs/wbc.md \"Replay format\")");
  cmd.add_option("--dump-robot", o->dump_robot, "--dump-wbc-problems: the robot (scenario order)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd.add_option("--dump-from", o->dump_from, "--dump-wbc-problems: first run time, s")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd.add_option("--dump-to", o->dump_to, "--dump-wbc-problems: last run time, s (default: the run's end)")
      ->check(CLI::NonNegativeNumber);
  cmd.add_flag("--histograms", o->print_histograms, "print latency histograms in the summary");
  cmd.add_flag("--quiet", o->quiet, "no progress or summary");
  auto hash = std::make_shared<bool>(false);
  cmd.add_flag("--hash", *hash,
               "print the run's state hash (sim: FNV-1a over every control period's simulator state) as "
               "'state_hash=<16 hex digits>', also with --quiet");
  auto print_config = std::make_shared<bool>(false);
  cmd.add_flag("--print-config", *print_config,
               "print the resolved scenario (every key, defaults filled in: weights, barriers, WBC gains, gait, "
               "...) as TOML that --config reads back, and exit");
  auto print_keys = std::make_shared<bool>(false);
  cmd.add_flag("--print-config-keys", *print_keys,
               "print the tuning keys ([weights], [barrier], [wbc], [gait]) as the Markdown table of "
               "docs/configuration.md, and exit");
  auto memory = std::make_shared<int>(0);
  cmd.add_option("--memory-budget", *memory, "print the static memory budget for R robots and exit");
  return [o, memory, no_outputs, hash, print_config, print_keys] {
    if (*print_config) return PrintConfig(*o);
    if (*print_keys) {
      std::fputs(aclm::firmware::TuningKeysMarkdown().c_str(), stdout);
      return 0;
    }
    // The main job's outputs: with the simulated HAL and none of --log/--render/--plot given,
    // the CSV, the rendered final state and the plot go to the working directory.
    if (o->robot >= 0) o->part = aclm::firmware::RuntimeRole::kRobot;
    const bool whole_team = o->part == aclm::firmware::RuntimeRole::kTeam;
    if (whole_team && o->hal == "sim" && !*no_outputs && o->log.empty() && o->render.empty() && o->plot.empty()) {
      o->log = "aclm-run.csv";
      o->render = "aclm-run.png";
      o->plot = "aclm-run-plot.png";
      if (o->black_box.empty()) o->black_box = "aclm-run-blackbox.bin";  // written only on an event
    }
    if (*memory > 0) {
      std::size_t total = 0;
      for (const aclm::firmware::MemoryItem& m : aclm::firmware::MemoryBudget(*memory)) {
        std::printf("%-45s %10zu  %s\n", m.component.c_str(), m.bytes, m.note.c_str());
        if (m.component.rfind("  ", 0) != 0) total += m.bytes;
      }
      std::printf("%-45s %10zu\n", "total (listed components)", total);
      return 0;
    }
    aclm::firmware::RunResult result;
    const int rc = aclm::firmware::RunTeam(*o, &result);
    // Printed whatever the exit code once the simulator stepped (two runs that both fault
    // must still match); never for a run that ended in set-up.
    if (*hash && o->hal == "sim" && result.stepper_steps > 0) {
      std::printf("state_hash=%016llx\n", static_cast<unsigned long long>(result.trace_hash));
      std::fflush(stdout);
    }
    return rc;
  };
}

aclm::firmware::RunFn SetupRunTeam(CLI::App& cmd) { return SetupRun(cmd, aclm::firmware::RuntimeRole::kTeam); }
aclm::firmware::RunFn SetupSimServe(CLI::App& cmd) { return SetupRun(cmd, aclm::firmware::RuntimeRole::kSim); }
aclm::firmware::RunFn SetupCoordinate(CLI::App& cmd) {
  return SetupRun(cmd, aclm::firmware::RuntimeRole::kCoordinator);
}

ACLM_REGISTER_COMMAND("", "run",
                      "Run the whole team in one process: MPC and WBC in RT threads on the simulated "
                      "or the CAN HAL (--robot I --bus NAME: one robot of a team in several processes)",
                      SetupRunTeam);
ACLM_REGISTER_COMMAND("", "sim-serve",
                      "The simulator's part of a team in several processes: the MuJoCo world, stepped in "
                      "lockstep with the robots' and the coordinator's processes over a team bus (aclm launch); "
                      "with --hal can the CAN lockstep's clock (no physics)",
                      SetupSimServe);
ACLM_REGISTER_COMMAND("", "coordinate",
                      "The coordinator's part of a team in several processes: the MPC (payload, consensus) "
                      "and the team supervisor, over a team bus (aclm launch)",
                      SetupCoordinate);

}  // namespace
