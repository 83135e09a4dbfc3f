// The team runtime's summary of a run (team_runtime_impl.h): per-robot results, goal and
// tracking errors, loop profiles, counters — what `aclm run` prints and tests read.
#include "team_runtime_impl.h"

namespace aclm::firmware::team_runtime_detail {

// The automatic sequencer's resumes of carry after holds, and those the resume limit refused
// ("" when there were none; the supervisor's part only). After the run: not RT.
std::string TeamRuntime::SequencerLine() const {
  if (!supervisor_ || !RunsMpc()) return {};
  const RequestArbiter& a = supervisor_->requests();
  if (a.resumes() == 0 && a.resumes_refused() == 0) return {};
  std::string line = "sequencer: resumed carry " + std::to_string(a.resumes()) + " time(s) after a hold";
  if (a.resumes_refused() > 0) {
    line += "; then held in ready " + std::to_string(a.resumes_refused()) + " time(s): " + ResumeLimitText() +
            " (an operator's carry resumes)";
  }
  return line;
}

// The resume limit in words: "3 resumes within 10 s".
std::string TeamRuntime::ResumeLimitText() const {
  const RequestArbiterSettings& rs = supervisor_->requests().settings();
  char text[64];
  std::snprintf(text, sizeof(text), "%d resumes within %.0f s", rs.resume_limit,
                static_cast<double>(rs.resume_window_periods) * static_cast<double>(period_ns_) * 1e-9);
  return text;
}

namespace {

// One loop's profile: its stages with samples, in stage order.
template <typename Hists, typename Names>
LoopProfile Profile(std::string name, double period_s, std::int64_t iterations, std::int64_t overruns,
                    const Hists& hist, const Names& stage_names) {
  LoopProfile lp;
  lp.name = std::move(name);
  lp.period_s = period_s;
  lp.iterations = iterations;
  lp.overruns = overruns;
  for (std::size_t s = 0; s < hist.size(); ++s) {
    if (hist[s].count() == 0) continue;
    lp.stages.push_back(StageProfile{stage_names[s], "us", hist[s]});
  }
  return lp;
}

// "; <stage> p50 <us> max <us> us" for every stage of a loop, then the line's end.
void PrintStages(const LoopProfile& lp) {
  for (const StageProfile& sp : lp.stages) {
    const LatencyStats st = sp.hist.Stats();
    std::printf("; %s p50 %.0f max %.0f us", sp.name.c_str(), st.p50_us, st.max_us);
  }
  std::printf("\n");
}

}  // namespace

// One robot's CAN counters, key=value on one line (tests/vcan/scripts/run_can_sim.sh and
// run_can_launch.sh read it).
static void PrintCanSummary(int i, const CanRobotSummary& c) {
  if (!c.valid) return;
  std::printf("  can robot %d: motors=%d buses=%d ticks=%llu tx=%llu tx_failures=%llu rx=%llu replies=%llu "
              "missing=%llu late=%llu duplicate=%llu wrong_length=%llu unknown_id=%llu bad_frame=%llu "
              "deadline_misses=%llu error_frames=%llu bus_off=%llu damping_entries=%llu handshakes=%llu "
              "handshake_timeouts=%llu invalid_commands=%llu imu_samples=%llu imu_missing=%llu "
              "grace_expiries=%llu fault_motor=%d fault_reason=%s\n",
              i, c.motors, c.buses, static_cast<unsigned long long>(c.ticks),
              static_cast<unsigned long long>(c.tx_frames), static_cast<unsigned long long>(c.tx_failures),
              static_cast<unsigned long long>(c.rx_frames), static_cast<unsigned long long>(c.replies),
              static_cast<unsigned long long>(c.missing), static_cast<unsigned long long>(c.late),
              static_cast<unsigned long long>(c.duplicate), static_cast<unsigned long long>(c.wrong_length),
              static_cast<unsigned long long>(c.unknown_id), static_cast<unsigned long long>(c.bad_frame),
              static_cast<unsigned long long>(c.deadline_misses), static_cast<unsigned long long>(c.error_frames),
              static_cast<unsigned long long>(c.bus_off), static_cast<unsigned long long>(c.damping_entries),
              static_cast<unsigned long long>(c.handshakes), static_cast<unsigned long long>(c.handshake_timeouts),
              static_cast<unsigned long long>(c.invalid_commands), static_cast<unsigned long long>(c.imu_samples),
              static_cast<unsigned long long>(c.imu_missing), static_cast<unsigned long long>(c.grace_expiries),
              c.fault_motor, c.fault_reason.empty() ? "none" : c.fault_reason.c_str());
}

void TeamRuntime::Summarize(RunResult* r) {
  r->robots = robots_;
  r->sim_time = static_cast<double>(now_ns_.load()) * 1e-9;
  r->mpc_solves = mpc_->solves;
  r->mpc_failures = mpc_->failures;
  r->mpc_rejected_observations = mpc_->rejected_observations;
  r->mpc_rejected_plans = mpc_->rejected_plans;
  r->plans_published = mpc_->plans_published.load();
  r->stepper_steps = stepper_->steps;
  r->trace_hash = stepper_->hash;
  r->transitions = run_log_.transitions();
  bool any_fault = false;
  for (auto& L : robot_) {
    RobotSummary s = L->summary;
    s.base_err_mean = L->base_err_n > 0 ? L->base_err_sum / static_cast<double>(L->base_err_n) : 0.0;
    s.hand_force_err_mean =
        s.hand_force_samples > 0 ? L->hand_force_err_sum / static_cast<double>(s.hand_force_samples) : 0.0;
    s.final_mode = supervisor_->safety().mode(L->config.index);
    if (can_team_) s.can = can_team_->Summary(L->config.index);
    for (const Transition& tr : run_log_.transitions()) {
      if (tr.robot == L->config.index && (tr.to == Mode::kFault || tr.why == Trigger::kTeammateFault)) {
        s.last_fault = tr.reason.data();
      }
    }
    any_fault = any_fault || s.final_mode == Mode::kFault;
    r->robot[static_cast<std::size_t>(L->config.index)] = s;
    r->wbc_iterations[static_cast<std::size_t>(L->config.index)] = L->iterations;
  }
  if (has_payload_) {
    const double dx = stepper_->payload_final[0] - mpc_->goal[0], dy = stepper_->payload_final[1] - mpc_->goal[1];
    r->goal_pos_err = std::sqrt(dx * dx + dy * dy);
    r->goal_yaw_err = std::abs(WrapPi(stepper_->payload_final[5] - mpc_->goal_yaw));
  }
  r->goal = mpc_->goal;
  r->goal_yaw = mpc_->goal_yaw;
  r->payload_track_pos_max = run_log_.stats().payload_track_pos_max;
  if (o_.record_series) r->series = run_log_.TakeSeries();
  r->payload_track_ang_max = run_log_.stats().payload_track_ang_max;
  r->payload_track_pos_est_frame_max = run_log_.stats().payload_track_pos_est_frame_max;
  r->joint_margin_min = run_log_.stats().joint_margin_min;
  r->payload_final = stepper_->payload_final;
  if (payload_id_) {
    PayloadIdReport& q = r->identification;
    const PayloadIdLoop& id = *payload_id_;
    const control::estimation::PayloadIdEstimate& e = id.identifier->estimate();
    q.enabled = true;
    q.true_mass = scenario_.payload.mass;
    q.model_mass = id.identifier->model().mass;
    q.mass = e.bounded.mass;
    q.mass_std = e.mass_std;
    q.mass_identified = e.mass_identified;
    q.first_t = id.first_held_t;
    q.identified_t = id.identified_t;
    q.have_report = id.have_report;
    q.report_after_s = id.config.report_after_s;
    q.mass_at_report = id.at_report.bounded.mass;
    for (int a = 0; a < 3; ++a) {
      const auto k = static_cast<std::size_t>(a);
      q.com[k] = e.bounded.com_B(a);
      q.inertia_diag[k] = e.bounded.inertia_B(a, a);
      q.true_inertia_diag[k] = scenario_.payload.inertia[k][k];
      q.model_inertia_diag[k] = id.identifier->model().inertia_B(a, a);
      q.inertia_identified[k] = e.inertia_identified[k];
    }
    q.samples = id.used;
    q.invalid = id.invalid;
    q.refused = id.refused;
    q.applied = mpc_->id_applied;
    q.update_ns_max = id.ns_max;
  }
  if (obstacles_) {
    ObstacleReport& q = r->obstacles;
    const sim_hal::ObstacleMonitor& mon = *obstacles_;
    q.monitored = true;
    q.robots = mon.robots();
    q.payload = mon.has_payload();
    q.obstacles.clear();
    for (const sim_hal::TerrainCylinder& c : spec_.terrain.cylinders) q.obstacles.push_back({c.x, c.y, c.radius});
    q.clearance.assign(static_cast<std::size_t>(mon.bodies()), {});
    q.clearance_t.assign(static_cast<std::size_t>(mon.bodies()), {});
    q.clearance_geom.assign(static_cast<std::size_t>(mon.bodies()), {});
    q.contact_steps.clear();
    q.first_contact_t.clear();
    for (int b = 0; b < mon.bodies(); ++b) {
      for (int o = 0; o < mon.obstacles(); ++o) {
        q.clearance[static_cast<std::size_t>(b)].push_back(mon.clearance(b, o).min);
        q.clearance_t[static_cast<std::size_t>(b)].push_back(mon.clearance(b, o).t_min);
        const int g = mon.clearance(b, o).geom;
        const char* body = g >= 0 ? mj_id2name(world_->model(), mjOBJ_BODY, world_->model()->geom_bodyid[g]) : nullptr;
        q.clearance_geom[static_cast<std::size_t>(b)].push_back(body != nullptr ? body : "");
      }
      q.contact_steps.push_back(mon.contact_steps(b));
      q.first_contact_t.push_back(mon.first_contact_t(b));
    }
    q.physics_steps = mon.steps();
    q.t = mon.series_t();
    q.robots_min = mon.series_robots();
    q.payload_min = mon.series_payload();
    q.cbf_solves = mpc_->cbf_solves;
    q.cbf_active = mpc_->cbf_active;
    q.cbf_active_robot = mpc_->cbf_active_robot;
    q.cbf_active_payload = mpc_->cbf_active_payload;
    q.cbf_min_robot = mpc_->cbf_min_robot;
    q.cbf_min_payload = mpc_->cbf_min_payload;
    q.cbf_active_argument = kCbfActiveArgument;
    q.plan_cbf_robot.assign(static_cast<std::size_t>(robots_), {});
    for (std::size_t k = 0; k < mpc_->cbf_series_rows; ++k) {
      const auto& row = mpc_->cbf_series[k];
      q.plan_cbf_t.push_back(row[0]);
      q.plan_cbf_payload.push_back(row[1]);
      for (int i = 0; i < robots_; ++i) q.plan_cbf_robot[static_cast<std::size_t>(i)].push_back(row[static_cast<std::size_t>(2 + i)]);
    }
  }
  if (telemetry_) {
    r->telemetry_published = static_cast<std::int64_t>(telemetry_->counters().published.load());
    r->telemetry_failures = static_cast<std::int64_t>(telemetry_->counters().publish_failures.load());
  }
  r->loops = LoopProfiles();
  if (const NetworkLink* link = mpc_->source ? mpc_->source->link() : nullptr) {
    LinkReport& l = r->link;
    l.enabled = true;
    for (int i = 0; i < link->robots(); ++i) {
      l.to_robots.Add(link->counts(planning::LinkDirection::kToRobot, i));
      l.to_coordinator.Add(link->counts(planning::LinkDirection::kToCoordinator, i));
    }
    l.couplings_missed = mpc_->couplings_missed;
    l.iterates_missed = mpc_->iterates_missed;
    l.delay_max_ms = static_cast<double>(mpc_->link_delay_max_ns) * 1e-6;
    l.coupling_bytes = AdmmWire::EncodedBytes(planning::LinkDirection::kToRobot);
    l.iterate_bytes = AdmmWire::EncodedBytes(planning::LinkDirection::kToCoordinator);
    for (const Transition& tr : r->transitions) {
      l.holds += tr.why == Trigger::kLinkSilent && tr.robot == 0 ? 1 : 0;
      l.degraded_holds += tr.why == Trigger::kLinkDegraded && tr.robot == 0 ? 1 : 0;
    }
  }
  r->exit_code = kExitOk;
  if (stepper_->sim_status != sim_hal::SimStatus::kOk) r->exit_code = kExitFailure;
  else if (any_fault) r->exit_code = kExitRobotFault;

  if (o_.quiet) return;
  std::printf("aclm: summary after %.2f s (%lld control periods, %lld plans, source %s)%s\n", r->sim_time,
              static_cast<long long>(r->wbc_iterations[0]), static_cast<long long>(r->plans_published),
              mpc_->source ? mpc_->source->name() : "-", r->stopped_by_signal ? ", stopped by signal" : "");
  if (stepper_->sim_status != sim_hal::SimStatus::kOk) std::printf("  simulator fault: %s\n", sim_hal::ToString(stepper_->sim_status));
  if (sim_) std::printf("  state hash: %016llx\n", static_cast<unsigned long long>(r->trace_hash));
  if (has_payload_) {
    std::printf("  goal: payload at (%.3f, %.3f, %.3f) yaw %.3f; goal error %.3f m, %.2f deg\n", stepper_->payload_final[0],
                stepper_->payload_final[1], stepper_->payload_final[2], stepper_->payload_final[5], r->goal_pos_err, r->goal_yaw_err * 180.0 / M_PI);
    if (!o_.log.empty()) {
      std::printf("  payload tracking vs plan: max %.3f m, %.2f deg; %.3f m without the estimator's drift\n",
                  r->payload_track_pos_max, r->payload_track_ang_max * 180.0 / M_PI, r->payload_track_pos_est_frame_max);
    }
  }
  if (r->identification.enabled) {
    const PayloadIdReport& q = r->identification;
    std::printf("  payload identification: mass %.3f kg (sigma %.3f, %s; model %.3f, true %.3f)", q.mass, q.mass_std,
                q.mass_identified ? "identified" : "not identified", q.model_mass, q.true_mass);
    if (q.have_report) std::printf(", %.3f kg %.0f s after the first sample", q.mass_at_report, q.report_after_s);
    std::printf("\n    first sample %.2f s, identified at %.2f s, %lld samples (%lld invalid, %lld refused), "
                "%lld models to the planner; slowest update %.1f us\n",
                q.first_t, q.identified_t, static_cast<long long>(q.samples), static_cast<long long>(q.invalid),
                static_cast<long long>(q.refused), static_cast<long long>(q.applied),
                static_cast<double>(q.update_ns_max) * 1e-3);
    std::printf("    CoM (%.3f, %.3f, %.3f) m; inertia diag", q.com[0], q.com[1], q.com[2]);
    for (int a = 0; a < 3; ++a) {
      const auto k = static_cast<std::size_t>(a);
      std::printf(" %.3f%s", q.inertia_diag[k], q.inertia_identified[k] ? "" : "*");
    }
    std::printf(" kg m^2 (* not excited: the model's; model %.3f %.3f %.3f, true %.3f %.3f %.3f)\n",
                q.model_inertia_diag[0], q.model_inertia_diag[1], q.model_inertia_diag[2], q.true_inertia_diag[0],
                q.true_inertia_diag[1], q.true_inertia_diag[2]);
  }
  for (int i = 0; i < robots_; ++i) {
    const RobotSummary& s = r->robot[static_cast<std::size_t>(i)];
    std::printf("  robot %d: final mode %s; base err mean %.3f max %.3f m, foot max %.3f m, hand max %.3f m;"
                " estimate err max %.3f m %.3f rad; WBC fallbacks %lld, estimator faults %lld, NaN commands %lld\n",
                i, ToString(s.final_mode), s.base_err_mean, s.base_err_max, s.foot_err_max, s.hand_err_max,
                s.est_pos_err_max, s.est_att_err_max, static_cast<long long>(s.wbc_fallbacks),
                static_cast<long long>(s.estimator_faults), static_cast<long long>(s.nan_commands));
    if (s.hand_force_samples > 0) {
      std::printf("  robot %d: hand force from the arm torques vs the grasp weld's: mean error %.2f N, max %.2f N "
                  "(%lld carry cycles)\n",
                  i, s.hand_force_err_mean, s.hand_force_err_max, static_cast<long long>(s.hand_force_samples));
    }
    if (!s.last_fault.empty()) std::printf("  robot %d: fault: %s\n", i, s.last_fault.c_str());
  }
  {
    const std::string line = SequencerLine();
    if (!line.empty()) std::printf("  %s\n", line.c_str());
  }
  for (int i = 0; i < robots_; ++i) PrintCanSummary(i, r->robot[static_cast<std::size_t>(i)].can);
  for (const LoopProfile& lp : r->loops) {
    std::printf("  %-8s %8lld iterations, %lld deadline misses", lp.name.c_str(), static_cast<long long>(lp.iterations),
                static_cast<long long>(lp.overruns));
    PrintStages(lp);
  }
  if (o_.print_histograms) {
    for (const LoopProfile& lp : r->loops) {
      std::printf("%s:\n", lp.name.c_str());
      for (const StageProfile& sp : lp.stages) sp.hist.Print(stdout, sp.name.c_str());
    }
  }
  if (r->link.enabled) {
    const LinkReport& l = r->link;
    auto line = [](const char* what, const LinkCounts& c) {
      std::printf("    %s: %lld sent (%.1f MB), %lld lost, %lld cut off, %lld late, %lld duplicated; accepted %lld, "
                  "refused %lld stale, %lld duplicate, %lld malformed; %lld overflow\n",
                  what, static_cast<long long>(c.sent), static_cast<double>(c.bytes) * 1e-6, static_cast<long long>(c.lost),
                  static_cast<long long>(c.partitioned), static_cast<long long>(c.late), static_cast<long long>(c.duplicated),
                  static_cast<long long>(c.accepted), static_cast<long long>(c.refused_stale),
                  static_cast<long long>(c.refused_duplicate), static_cast<long long>(c.refused_malformed),
                  static_cast<long long>(c.overflow));
    };
    std::printf("  admm link (lcm, %d + %d bytes per robot and iteration): %lld couplings and %lld iterates replaced by the "
                "previous one; network time per solve up to %.2f ms; %d holds for a silent robot, %d for a degraded link\n",
                l.coupling_bytes, l.iterate_bytes, static_cast<long long>(l.couplings_missed),
                static_cast<long long>(l.iterates_missed), l.delay_max_ms, l.holds, l.degraded_holds);
    line("to robots", l.to_robots);
    line("to coordinator", l.to_coordinator);
  }
  if (telemetry_) {
    std::printf("  telemetry: %lld messages published, %lld failures\n", static_cast<long long>(r->telemetry_published),
                static_cast<long long>(r->telemetry_failures));
  }
  std::fflush(stdout);
}

// One part of a team in several processes: what this process owns. The simulator gives the
// state hash and the goal error (against the scenario's goal), the coordinator the plans and
// every robot's final mode (it runs the supervisor), robot i its tracking. Every part reads
// The profiles of the loops this process runs (all of them in one process), in the --cpus order.
std::vector<LoopProfile> TeamRuntime::LoopProfiles() const {
  std::vector<LoopProfile> loops;
  for (const auto& L : robot_) {
    if (!RunsRobot(L->config.index)) continue;
    loops.push_back(Profile("wbc-" + std::to_string(L->config.index), static_cast<double>(period_ns_) * 1e-9,
                            L->iterations, L->overruns, L->hist, kWbcStageNames));
  }
  if (RunsMpc()) loops.push_back(Profile("mpc", mpc_->period_s, mpc_->solves, mpc_->overruns, mpc_->hist, kMpcStageNames));
  if (has_stepper_ && RunsSim()) {
    loops.push_back(Profile("stepper", static_cast<double>(period_ns_) * 1e-9, stepper_->steps, stepper_->overruns,
                            stepper_->hist, kStepStageNames));
  }
  return loops;
}

// the robots' final modes from the bus, so each exits with kExitRobotFault after a fault.
void TeamRuntime::SummarizePart(RunResult* r) {
  r->robots = robots_;
  r->sim_time = static_cast<double>(now_ns_.load()) * 1e-9;
  bool any_fault = false;
  for (auto& L : robot_) {
    const Mode m = static_cast<Mode>(L->io->mode.load(std::memory_order_acquire));
    any_fault = any_fault || m == Mode::kFault;
    RobotSummary s = L->summary;
    s.base_err_mean = L->base_err_n > 0 ? L->base_err_sum / static_cast<double>(L->base_err_n) : 0.0;
    s.final_mode = m == Mode::kCarry && L->own_hold ? Mode::kReady : m;  // holding on its own
    if (const std::uint8_t f = L->forced_mode.load(); f != RobotLoop::kNoForcedMode) s.final_mode = static_cast<Mode>(f);
    if (can_team_ && RunsRobot(L->config.index)) s.can = can_team_->Summary(L->config.index);
    r->robot[static_cast<std::size_t>(L->config.index)] = s;
    r->wbc_iterations[static_cast<std::size_t>(L->config.index)] = L->iterations;
  }
  r->exit_code = any_fault ? kExitRobotFault : kExitOk;
  if (o_.part == RuntimeRole::kSim) {
    r->stepper_steps = stepper_->steps;
    r->trace_hash = stepper_->hash;
    r->sim_time = static_cast<double>(sim_ ? world_->time_ns() : stepper_->steps * period_ns_) * 1e-9;
    r->payload_final = stepper_->payload_final;
    if (has_payload_ && sim_) {
      const double dx = stepper_->payload_final[0] - goal_[0], dy = stepper_->payload_final[1] - goal_[1];
      r->goal_pos_err = std::sqrt(dx * dx + dy * dy);
      r->goal_yaw_err = std::abs(WrapPi(stepper_->payload_final[5] - goal_yaw_));
    }
    if (stepper_->sim_status != sim_hal::SimStatus::kOk) r->exit_code = kExitFailure;
  }
  if (o_.part == RuntimeRole::kCoordinator) {
    r->mpc_solves = mpc_->solves;
    r->mpc_failures = mpc_->failures;
    r->plans_published = mpc_->plans_published.load();
    r->transitions = run_log_.transitions();
  }
  if (o_.quiet) return;
  if (port_mirror_) {
    port_mirror_->Stop();  // the counts are final
    const MirrorChannelCounts t = port_mirror_->total();
    const MirrorRefusals f = port_mirror_->refusals();
    const char* who = o_.part == RuntimeRole::kCoordinator ? "coordinator" : "robot";
    std::printf("aclm[%s%s%s]: port mirror: %lld datagrams sent (%lld re-sent, %lld failed, %.1f kB), %lld dropped (--mirror-loss), %lld values "
                "applied, %lld repeats, %lld duplicates, %lld stale; refused: %lld wrong size, %lld other sender, "
                "%lld malformed, %lld other layout, %lld unknown port%s%s\n",
                who, o_.part == RuntimeRole::kRobot ? " " : "",
                o_.part == RuntimeRole::kRobot ? std::to_string(o_.robot).c_str() : "", static_cast<long long>(t.sent),
                static_cast<long long>(t.resent), static_cast<long long>(t.send_failed),
                static_cast<double>(t.bytes_sent) * 1e-3, static_cast<long long>(t.dropped), static_cast<long long>(t.accepted),
                static_cast<long long>(t.repeats), static_cast<long long>(t.duplicates), static_cast<long long>(t.stale),
                static_cast<long long>(t.wrong_size), static_cast<long long>(t.other_sender),
                static_cast<long long>(f.malformed), static_cast<long long>(f.other_layout),
                static_cast<long long>(f.unknown_port), f.last[0] != '\0' ? "; last: " : "", f.last.data());
    if (o_.rt && !port_mirror_->threads_granted()) {
      std::printf("aclm[%s]: port mirror threads: SCHED_FIFO refused (they ran SCHED_OTHER)\n", who);
    }
  }
  if (o_.part == RuntimeRole::kSim && !sim_ && !lockstep_) {
    std::printf("aclm[sim]: --hal can --clock wall: nothing to step (every part runs on its own clock)\n");
  } else if (o_.part == RuntimeRole::kSim && !sim_) {
    std::printf("aclm[sim]: %.2f s, %lld control periods of the CAN lockstep (--hal can: no physics)\n", r->sim_time,
                static_cast<long long>(r->stepper_steps));
  } else if (o_.part == RuntimeRole::kSim) {
    std::printf("aclm[sim]: %.2f s, %lld control periods; state hash: %016llx\n", r->sim_time,
                static_cast<long long>(r->stepper_steps), static_cast<unsigned long long>(r->trace_hash));
    if (stepper_->sim_status != sim_hal::SimStatus::kOk) {
      std::printf("aclm[sim]: simulator fault: %s\n", sim_hal::ToString(stepper_->sim_status));
    }
    if (has_payload_) {
      std::printf("aclm[sim]: goal: payload at (%.3f, %.3f, %.3f) yaw %.3f; goal error %.3f m, %.2f deg\n",
                  r->payload_final[0], r->payload_final[1], r->payload_final[2], r->payload_final[5], r->goal_pos_err,
                  r->goal_yaw_err * 180.0 / M_PI);
    }
  } else if (o_.part == RuntimeRole::kCoordinator) {
    std::printf("aclm[coordinator]: %lld solves (%lld failed), %lld plans published, source %s; final modes",
                static_cast<long long>(r->mpc_solves), static_cast<long long>(r->mpc_failures),
                static_cast<long long>(r->plans_published), mpc_->source ? mpc_->source->name() : "-");
    for (int i = 0; i < robots_; ++i) std::printf(" r%d %s", i, ToString(r->robot[static_cast<std::size_t>(i)].final_mode));
    std::printf("\n");
    if (const std::string line = SequencerLine(); !line.empty()) std::printf("aclm[coordinator]: %s\n", line.c_str());
    if (team_caller_ && team_caller_->formed()) {
      // Team time: each robot's clock as the probes since the forming followed it.
      std::printf("aclm[coordinator]: team time: since the forming");
      for (int i = 0; i < robots_; ++i) {
        const ClockTrack& t = team_caller_->track(i);
        std::printf("%s robot %d's clock moved %+.3f ms (%d probes, round trip %.3f ms)", i == 0 ? "" : ";", i,
                    (t.offset_s - team_caller_->robot(i).offset_s) * 1e3, t.count, t.round_trip_s * 1e3);
      }
      std::printf("\n");
    }
  } else {
    const RobotSummary& s = r->robot[static_cast<std::size_t>(o_.robot)];
    std::printf("aclm[robot %d]: %lld cycles, final mode %s; base err mean %.3f max %.3f m, foot max %.3f m, hand max "
                "%.3f m; estimate err max %.3f m %.3f rad; WBC fallbacks %lld, NaN commands %lld\n",
                o_.robot, static_cast<long long>(r->wbc_iterations[static_cast<std::size_t>(o_.robot)]),
                ToString(s.final_mode), s.base_err_mean, s.base_err_max, s.foot_err_max, s.hand_err_max,
                s.est_pos_err_max, s.est_att_err_max, static_cast<long long>(s.wbc_fallbacks),
                static_cast<long long>(s.nan_commands));
    if (subproblem_) {
      const LinkCounts& up = udp_link_->counts(planning::LinkDirection::kToRobot);
      const LinkCounts& down = udp_link_->counts(planning::LinkDirection::kToCoordinator);
      std::printf("aclm[robot %d]: its subproblem here: %lld windows, %lld couplings answered (%lld stale, %lld lost); "
                  "over UDP %lld couplings accepted, %lld iterates sent (%lld lost)\n",
                  o_.robot, static_cast<long long>(subproblem_->windows), static_cast<long long>(subproblem_->answers),
                  static_cast<long long>(subproblem_->stale), static_cast<long long>(subproblem_->lost),
                  static_cast<long long>(up.accepted), static_cast<long long>(down.sent), static_cast<long long>(down.lost));
      if (s.slices_missing > 0) {
        std::printf("aclm[robot %d]: %lld plans not taken: their slice was not in this process's store\n", o_.robot,
                    static_cast<long long>(s.slices_missing));
      }
    }
    if (s.own_holds > 0) {
      const RobotLoop& L = *robot_[static_cast<std::size_t>(o_.robot)];
      std::printf("aclm[robot %d]: held on its own %lld time(s), the first at run time %.3f s (its plan %.3f s old, "
                  "limit 2 x [safety] plan_stale_after)\n", o_.robot, static_cast<long long>(s.own_holds),
                  static_cast<double>(L.own_hold_at_ns.load()) * 1e-9, static_cast<double>(L.own_hold_age_ns.load()) * 1e-9);
    }
    if (team_formed_s_ >= 0.0) {
      std::printf("aclm[robot %d]: joined the team over UDP in %.2f s; its clock offset %+.3f ms\n", o_.robot,
                  team_formed_s_, team_clock_[static_cast<std::size_t>(o_.robot)].offset_s * 1e3);
    }
    if (team_joiner_ && RobotOffBus() && team_joiner_->drift_from_ns != 0) {
      // Team time (FollowTeamClock): how far its clock moved from the coordinator's, and how
      // far its run time was slewed to follow; with --clock-drift-ppm, what is left of the gain.
      const double moved_ms = (team_joiner_->offset_s() - team_clock_[static_cast<std::size_t>(o_.robot)].offset_s) * 1e3;
      std::printf("aclm[robot %d]: team time: its clock moved %+.3f ms from the coordinator's since the forming "
                  "(%d offsets announced); its run time slewed %+.3f ms to follow", o_.robot, moved_ms,
                  team_joiner_->updates(), static_cast<double>(team_time_correction_ns_) * 1e-6);
      if (o_.clock_drift_ppm != 0.0) {
        std::printf("; injected drift %+.0f ppm gained %+.3f ms, left %+.3f ms", o_.clock_drift_ppm,
                    static_cast<double>(team_time_injected_ns_) * 1e-6,
                    static_cast<double>(team_time_injected_ns_ - team_time_correction_ns_) * 1e-6);
      }
      std::printf("\n");
    }
    PrintCanSummary(o_.robot, s.can);
  }
  char who[32];
  if (o_.part == RuntimeRole::kRobot) {
    std::snprintf(who, sizeof(who), "robot %d", o_.robot);
  } else {
    std::snprintf(who, sizeof(who), "%s", ToString(o_.part));
  }
  // This part's loops: iterations, deadline misses (--clock wall), stage latencies.
  for (const LoopProfile& lp : LoopProfiles()) {
    std::printf("aclm[%s]: %s %lld iterations, %lld deadline misses", who, lp.name.c_str(),
                static_cast<long long>(lp.iterations), static_cast<long long>(lp.overruns));
    PrintStages(lp);
  }
  if (telemetry_ && o_.part != RuntimeRole::kSim) {
    std::printf("aclm[%s]: telemetry: %lld messages published, %lld failures\n", who,
                static_cast<long long>(telemetry_->counters().published.load()),
                static_cast<long long>(telemetry_->counters().publish_failures.load()));
  }
  std::fflush(stdout);
}

}  // namespace aclm::firmware::team_runtime_detail
