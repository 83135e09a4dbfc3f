#pragma once
// Forming a team before the first solve (docs/deployment.md "Forming a team"), over the same
// LCM multicast group as the iterates (channel <prefix>_TEAM, lcmt_team_forming).
//
// The coordinator calls (TeamCaller::Form) every call_period; every robot process answers
// (TeamJoiner::Join) with its index, the hash of the team file it loaded and a random id of
// its own process. The team is formed once robots 0..R−1 have all answered with the
// coordinator's hash; the coordinator then announces which process is robot i and robot i's
// clock offset. Refused, with the reason: a robot that loaded another team file (not the same
// scenario), an index another process holds, an index the team does not have, and — once the
// team is formed — any process that is not in it: a running team does not take a robot whose
// state nobody planned with (a restarted process must re-form the team).
//
// Clocks: every call and answer is a probe with NTP's four timestamps (call sent t1 and
// answered t4 on the coordinator's clock, received t2 and answer sent t3 on the robot's);
// offset θ = ((t2 − t1) + (t3 − t4)) / 2 to within half the round trip δ = (t4 − t1) −
// (t3 − t2). The coordinator keeps, per robot, the probe with the smallest round trip.
//
// Following the clocks (docs/deployment.md "Team time"): once formed, the coordinator goes on
// calling every track_period from Serve, and every member answers from Follow. Computer clocks
// drift apart (10–50 µs/s for free-running crystals): robot i's offset is re-estimated from its
// last kTrackProbes probes and announced again; each member takes its own from the
// announcement. The filter takes the newest probe whose round trip is within
// kRoundTripSlack of the smallest among them: a probe's error is at most half its round trip
// (NTP's clock filter keeps the smallest; the newest near it does not lag a drifting clock by
// up to the window's age).
//
// Start-up code (it may allocate); not an RT path.

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "aclm/base/team_size.h"
#include "aclm/firmware/plan/lcm_udp_socket.h"

namespace aclm::firmware {

struct TeamFormingConfig {
  LcmUdpConfig net;
  std::string channel_prefix = "ACLM_ADMM";
  int robots = 2;
  std::uint64_t team_hash = 0;  // TeamFileHash of the team file
  double call_period = 0.05;    // s between the coordinator's calls
  double track_period = 0.25;   // s between the formed team's probes (Serve); 0: none
};

// FNV-1a 64 of a team file's text: two processes agree on the scenario iff they loaded the
// same text.
std::uint64_t TeamFileHash(std::string_view text);

enum class TeamRefusal : std::int8_t { kNone = 0, kOtherTeamFile = 1, kAlreadyFormed = 2, kIndexTaken = 3, kNoSuchRobot = 4 };
const char* ToString(TeamRefusal r);

struct RobotClock {
  bool joined = false;
  std::int64_t nonce = 0;     // the process that is this robot
  double offset_s = 0.0;      // the robot's clock minus the coordinator's
  double round_trip_s = 0.0;  // of the probe the offset came from (the smallest seen)
  int probes = 0;
};

// The formed team's probes of one robot's clock (TeamCaller::Serve): the newest kTrackProbes,
// and the offset of the newest whose round trip is within kRoundTripSlack of their smallest.
inline constexpr int kTrackProbes = 8;
inline constexpr double kRoundTripSlack = 0.2e-3;  // s: 0.1 ms more error at most
struct ClockTrack {
  struct Probe {
    double offset_s = 0.0, round_trip_s = 0.0;
  };
  std::array<Probe, kTrackProbes> last{};
  int count = 0;                              // probes taken since the team formed
  double offset_s = 0.0, round_trip_s = 0.0;  // the filter's (the forming's until the first)
  void Add(double offset, double round_trip);
};

class TeamCaller {
 public:
  static std::unique_ptr<TeamCaller> Open(const TeamFormingConfig& config, std::string* error);
  ~TeamCaller();
  // Calls and listens until robots 0..R−1 have joined (then announces the team: true) or
  // until timeout_s (false; *why names the robots missing and the refusals sent).
  bool Form(double timeout_s, std::string* why);
  // After Form: listens for wait_s, answers the team's own processes with the announcement
  // again (one that missed it) and refuses every other process. Every track_period it probes
  // the members' clocks and announces the filtered offsets. Returns the refusals sent.
  int Serve(double wait_s);
  bool formed() const { return formed_; }
  const RobotClock& robot(int i) const { return clocks_[static_cast<std::size_t>(i)]; }  // at forming
  const ClockTrack& track(int i) const { return tracks_[static_cast<std::size_t>(i)]; }  // since
  int refusals() const { return refusals_; }

 private:
  TeamCaller(const TeamFormingConfig& config, std::unique_ptr<LcmUdpSocket> socket);
  void Call();
  void Announce();
  void Refuse(int robot, std::int64_t nonce, TeamRefusal why);
  void Handle();  // every waiting message
  // An answer's probe: the robot's offset and the round trip (t1, t4 here; t2, t3 the robot's).
  static void ProbeOf(std::int64_t t1_us, std::int64_t t2_us, std::int64_t t3_us, std::int64_t t4_us, double* offset,
                      double* round_trip);
  bool AllJoined() const;
  TeamFormingConfig config_;
  std::unique_ptr<LcmUdpSocket> socket_;
  std::string channel_;
  std::array<RobotClock, kMaxRobots> clocks_{};
  std::array<ClockTrack, kMaxRobots> tracks_{};
  std::int64_t next_probe_ns_ = 0;
  bool formed_ = false;
  int refusals_ = 0;
  std::string log_;  // refusals, for Form's *why
};

class TeamJoiner {
 public:
  static std::unique_ptr<TeamJoiner> Open(const TeamFormingConfig& config, int robot, std::string* error);
  ~TeamJoiner();
  // Answers every call until a team with this process as robot `robot` is announced (true),
  // or this process is refused, or timeout_s passes (false; *why says which).
  bool Join(double timeout_s, std::string* why);
  // After Join: answers the coordinator's probes and takes this robot's offset from its
  // announcements, without waiting. True when the offset changed. Not RT (the part's monitor
  // thread calls it).
  bool Follow();
  double offset_s() const { return offset_s_; }  // as the coordinator measured it, newest
  int updates() const { return updates_; }       // offsets taken from announcements after Join
  std::int64_t nonce() const { return nonce_; }
  // Tests: added to this end's clock (a computer whose clock is off by this much), and a clock
  // that runs fast by drift_ppm from drift_from_ns on (a computer whose crystal drifts).
  std::int64_t clock_offset_ns = 0;
  double drift_ppm = 0.0;
  std::int64_t drift_from_ns = 0;
  std::int64_t Now() const;  // this end's clock: the monotonic one with the two above
  std::int64_t At(std::int64_t monotonic_ns) const;  // a monotonic time on this end's clock

 private:
  TeamJoiner(const TeamFormingConfig& config, int robot, std::unique_ptr<LcmUdpSocket> socket);
  void Answer(std::int64_t t1_us, std::int64_t t2_us);
  TeamFormingConfig config_;
  int robot_;
  std::unique_ptr<LcmUdpSocket> socket_;
  std::string channel_;
  std::int64_t nonce_;
  double offset_s_ = 0.0;
  int updates_ = 0;
};

}  // namespace aclm::firmware
