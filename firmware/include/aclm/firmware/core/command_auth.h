#pragma once
// Authenticated operator commands (docs/reliability.md "Authenticated commands"). LCM's UDP
// multicast is readable and writable by every host on the LAN, so a command that moves or
// re-arms the team (goal, enable, stand, carry, hold, reset) must carry a MAC made with the
// team's key (libsodium crypto_auth: HMAC-SHA-512-256) over its bytes, a per-sender sequence
// number that only grows — across restarts of the sender and of the controller (kept in a
// file) — and a utime inside a window around the controller's clock. A stop needs none of it.
//
// Set-up calls (key and sequence files) allocate and may fail with a message naming the file;
// Authenticate runs on the non-RT command thread and allocates nothing (it writes the
// sequence file, which is a system call per accepted command).

#include <array>
#include <cstdint>
#include <string>

#include "aclm/firmware/core/command_validation.h"

namespace aclm::firmware {

inline constexpr int kCommandKeyBytes = 32;     // crypto_auth_KEYBYTES
inline constexpr int kCommandMacBytes = 32;     // crypto_auth_BYTES
inline constexpr int kSenderNameBytes = 32;     // lcmt_signed_command.sender
inline constexpr int kSignedPayloadBytes = 96;  // lcmt_signed_command.payload
inline constexpr int kMaxCommandSenders = 32;   // senders the controller remembers

struct CommandKey {
  std::array<std::uint8_t, kCommandKeyBytes> bytes{};
};

// A key file holds 64 hex digits (one line). It must be a regular file owned by this user with
// no group or other permission bits (0600 or 0400); otherwise false and *error names the file,
// its mode and the fix.
bool LoadCommandKey(const std::string& path, CommandKey* key, std::string* error);
// Writes a new random key to `path` (mode 0600; an existing file is never overwritten).
bool CreateCommandKey(const std::string& path, std::string* error);

// lcmt_signed_command as plain data.
struct SignedCommand {
  std::int64_t utime = 0;
  std::int64_t seq = 0;
  std::array<char, kSenderNameBytes> sender{};
  std::int8_t kind = 0;  // 1 goal, 2 mode request (the ack's command_type)
  std::int16_t payload_size = 0;
  std::array<std::uint8_t, kSignedPayloadBytes> payload{};
  std::array<std::uint8_t, kCommandMacBytes> mac{};
};

// A sender name: 1..31 characters of letters, digits, '-', '_', '.', '@'. False otherwise.
bool ValidSenderName(const char* name, std::size_t capacity) noexcept;
// Copies a valid name into c->sender (false if it is not valid).
bool SetSender(const std::string& name, SignedCommand* c) noexcept;

// Writes c->mac for the other fields (the byte layout is in firmware/lcm/lcmt_signed_command.lcm).
void SignCommand(const CommandKey& key, SignedCommand* c) noexcept;
bool VerifyCommandMac(const CommandKey& key, const SignedCommand& c) noexcept;

// The last accepted seq of each sender, kept in a text file ("<sender> <seq>" per line).
class SenderSequences {
 public:
  // Reads `path`; a missing file is an empty table. False (*error names the file and line) on
  // a malformed file or one that cannot be read.
  bool Load(const std::string& path, std::string* error);
  // Writes the table to a temporary file next to `path`, fsyncs it and renames it over `path`.
  bool Save() const noexcept;
  std::int64_t Last(const char* sender) const noexcept;  // 0: never seen
  // Records seq for sender; false if the table is full.
  bool Set(const char* sender, std::int64_t seq) noexcept;
  void Erase(const char* sender) noexcept;
  const std::string& path() const noexcept { return path_; }

 private:
  struct Entry {
    std::array<char, kSenderNameBytes> name{};
    std::int64_t seq = 0;
  };
  std::array<Entry, kMaxCommandSenders> entries_{};
  int count_ = 0;
  std::string path_;
  std::string tmp_path_;
};

struct CommandAuthSettings {
  double window_s = 5.0;  // |utime − the controller's CLOCK_REALTIME| allowed
};

// The controller's side: key, window and the per-sender sequences.
class CommandAuthenticator {
 public:
  // Loads the key and the sequence file (both named in the scenario's [commands] table).
  bool Open(const std::string& key_file, const std::string& sequence_file, const CommandAuthSettings& settings,
            std::string* error);
  // Accepted (and its seq recorded and saved) when the MAC verifies, the sender name is
  // valid, utime is inside the window and seq is newer than the sender's last one. Refusals:
  // kBadMac, kBadSender, kStale, kBadSequence, kDuplicate, kNotPersisted.
  ValidationResult Authenticate(const SignedCommand& c, std::int64_t wall_utime) noexcept;
  const SenderSequences& sequences() const noexcept { return sequences_; }

 private:
  CommandKey key_;
  CommandAuthSettings settings_;
  SenderSequences sequences_;
};

// The sender's side (`aclm command`): its own counter in a file, so its seq keeps growing
// across its runs. Returns the next seq (last + 1, or `at_least` if larger) and stores it;
// 0 and *error when the file cannot be read or written.
std::int64_t NextSenderSeq(const std::string& path, std::int64_t at_least, std::string* error);

}  // namespace aclm::firmware
