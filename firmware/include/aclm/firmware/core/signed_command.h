#pragma once
// lcmt_signed_command on the wire (firmware/lcm/lcmt_signed_command.lcm): the envelope that
// carries an unchanged lcmt_goal_command or lcmt_mode_request with a MAC (command_auth.h).
// Used by the controller's command thread and by `aclm command`. No allocation.

#include "aclm/firmware/core/command_auth.h"
#include "aclm/firmware/core/command_validation.h"

namespace aclmlcm {
class lcmt_signed_command;
}

namespace aclm::firmware {

inline constexpr const char* kChannelSignedCommand = "ACLM_SIGNED_COMMAND";
inline constexpr std::int8_t kSignedGoal = 1;
inline constexpr std::int8_t kSignedMode = 2;

// Encodes the inner message into c->payload (kind, utime and seq from it), sets the sender
// and signs. False if the sender name is not valid.
bool MakeSignedGoal(const CommandKey& key, const char* sender, const GoalCommand& g, SignedCommand* c) noexcept;
bool MakeSignedMode(const CommandKey& key, const char* sender, const ModeCommand& m, SignedCommand* c) noexcept;

void ToLcm(const SignedCommand& c, aclmlcm::lcmt_signed_command* out) noexcept;
void FromLcm(const aclmlcm::lcmt_signed_command& in, SignedCommand* c) noexcept;

// The inner message; false if the payload does not decode as the kind's type or its utime
// or seq differ from the envelope's (they are what the MAC and the sequence check covered).
bool DecodeSignedGoal(const SignedCommand& c, GoalCommand* g) noexcept;
bool DecodeSignedMode(const SignedCommand& c, ModeCommand* m) noexcept;

}  // namespace aclm::firmware
