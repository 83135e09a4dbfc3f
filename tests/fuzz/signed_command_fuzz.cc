// The signed-command surface (firmware/src/core/signed_command.cc, command_auth.cc) on raw
// buffers, as the command thread meets them on ACLM_SIGNED_COMMAND. The input is split in two:
//   - the first half is decoded as lcmt_signed_command (what a stranger on the LAN can send):
//     it must never authenticate (no key is known to the input), and its inner message, when
//     it decodes, carries the envelope's utime and seq;
//   - the second half gives the values of a goal and a mode request that the team's key signs
//     (what `aclm command` sends): each authenticates exactly once — the same bytes again are a
//     replay — its inner message decodes to the values signed, and one flipped bit anywhere
//     in the envelope is refused.
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>

#include <aclmlcm/lcmt_signed_command.hpp>

#include "aclm/firmware/core/command_auth.h"
#include "aclm/firmware/core/signed_command.h"
#include "fuzz_check.h"

namespace {

using namespace ::aclm::firmware;

struct World {
  CommandAuthenticator auth;
  CommandKey key;
  std::int64_t seq = 0;  // the signing sender's counter (grows over the whole fuzz run)
};

World& TheWorld() {
  static World* w = [] {
    auto* world = new World;
    const std::string dir = "/tmp/aclm_fuzz_signed_" + std::to_string(::getpid());
    const std::string key_file = dir + ".key";
    std::remove(key_file.c_str());
    std::remove((dir + ".seq").c_str());
    std::string error;
    FUZZ_CHECK(CreateCommandKey(key_file, &error), "keygen: %s", error.c_str());
    FUZZ_CHECK(LoadCommandKey(key_file, &world->key, &error), "key: %s", error.c_str());
    CommandAuthSettings s;
    s.window_s = 1e12;  // utime is the input's; the window has its own unit tests
    FUZZ_CHECK(world->auth.Open(key_file, dir + ".seq", s, &error), "open: %s", error.c_str());
    return world;
  }();
  return *w;
}

double Value(const std::uint8_t* p) {
  double v;
  std::memcpy(&v, p, sizeof(v));
  return v;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  World& w = TheWorld();
  const std::size_t half = size / 2;
  // A stranger's bytes.
  aclmlcm::lcmt_signed_command msg;
  if (msg.decode(data, 0, static_cast<int>(half)) >= 0) {
    SignedCommand c;
    FromLcm(msg, &c);
    const ValidationResult r = w.auth.Authenticate(c, c.utime);
    FUZZ_CHECK(!r.ok(), "a message from the input authenticated (seq %lld)", static_cast<long long>(c.seq));
    GoalCommand g;
    ModeCommand m;
    if (DecodeSignedGoal(c, &g)) FUZZ_CHECK(g.seq == c.seq && g.utime == c.utime, "inner goal differs from the envelope");
    if (DecodeSignedMode(c, &m)) FUZZ_CHECK(m.seq == c.seq && m.utime == c.utime, "inner request differs from the envelope");
  }
  // The operator's commands, with the input's values.
  const std::uint8_t* v = data + half;
  const std::size_t n = size - half;
  if (n < 48) return 0;
  GoalCommand g;
  g.utime = 1'700'000'000'000'000;  // any: the window is opened wide above
  g.seq = ++w.seq;
  for (int i = 0; i < 3; ++i) g.position[i] = Value(v + 8 * i);
  g.yaw = Value(v + 24);
  g.max_speed = Value(v + 32);
  ModeCommand m;
  m.utime = g.utime;
  m.robot = static_cast<std::int8_t>(v[40]);
  m.request = static_cast<std::int8_t>(v[41]);
  char sender[kSenderNameBytes] = {};
  std::snprintf(sender, sizeof(sender), "op%u", static_cast<unsigned>(v[42] % 4));
  for (int kind = 0; kind < 2; ++kind) {
    SignedCommand c;
    bool made = false;
    if (kind == 0) {
      made = MakeSignedGoal(w.key, sender, g, &c);
    } else {
      m.seq = ++w.seq;
      made = MakeSignedMode(w.key, sender, m, &c);
    }
    FUZZ_CHECK(made, "a command with a valid sender could not be signed");
    // One flipped bit (the input picks it) in the authenticated fields is refused.
    SignedCommand flipped = c;
    const std::size_t bit = (static_cast<std::size_t>(v[43]) << 8 | v[44]) % (8 * (16 + 32 + 1 + c.payload_size));
    const std::size_t byte = bit / 8;
    const auto mask = static_cast<std::uint8_t>(1u << (bit % 8));
    if (byte < 8) flipped.seq ^= static_cast<std::int64_t>(mask) << (8 * byte);
    else if (byte < 16) flipped.utime ^= static_cast<std::int64_t>(mask) << (8 * (byte - 8));
    else if (byte < 48) flipped.sender[byte - 16] = static_cast<char>(flipped.sender[byte - 16] ^ mask);
    else if (byte == 48) flipped.kind = static_cast<std::int8_t>(flipped.kind ^ mask);
    else flipped.payload[byte - 49] ^= mask;
    FUZZ_CHECK(!w.auth.Authenticate(flipped, flipped.utime).ok(), "a command with bit %zu flipped authenticated", bit);
    // Through the wire type and back, then exactly once.
    aclmlcm::lcmt_signed_command wire{};
    ToLcm(c, &wire);
    SignedCommand back;
    FromLcm(wire, &back);
    const ValidationResult first = w.auth.Authenticate(back, back.utime);
    FUZZ_CHECK(first.ok(), "a signed command was refused: %s", first.text);
    FUZZ_CHECK(!w.auth.Authenticate(back, back.utime).ok(), "a replayed command authenticated");
    if (kind == 0) {
      GoalCommand out;
      FUZZ_CHECK(DecodeSignedGoal(back, &out), "the signed goal does not decode");
      for (int i = 0; i < 3; ++i) {
        FUZZ_CHECK(std::memcmp(&out.position[i], &g.position[i], sizeof(double)) == 0, "goal position %d changed", i);
      }
      FUZZ_CHECK(std::memcmp(&out.yaw, &g.yaw, sizeof(double)) == 0 && out.seq == g.seq, "goal changed");
    } else {
      ModeCommand out;
      FUZZ_CHECK(DecodeSignedMode(back, &out), "the signed request does not decode");
      FUZZ_CHECK(out.robot == m.robot && out.request == m.request && out.seq == m.seq, "request changed");
    }
  }
  return 0;
}
