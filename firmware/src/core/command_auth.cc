#include "aclm/firmware/core/command_auth.h"

#include <fcntl.h>
#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>

namespace aclm::firmware {

static_assert(kCommandKeyBytes == crypto_auth_KEYBYTES);
static_assert(kCommandMacBytes == crypto_auth_BYTES);

namespace {

constexpr char kDomain[] = "aclm-command-v1";  // with its NUL: 16 bytes
constexpr std::size_t kAuthBytes = sizeof(kDomain) + 8 + 8 + kSenderNameBytes + 1 + 2 + kSignedPayloadBytes;

__attribute__((format(printf, 2, 3))) ValidationResult Refuse(CommandRefusal r, const char* fmt, ...) noexcept {
  ValidationResult v;
  v.refusal = r;
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(v.text, sizeof(v.text), fmt, args);
  va_end(args);
  return v;
}

void PutBe(std::uint8_t* p, std::uint64_t v, int bytes) noexcept {
  for (int i = bytes - 1; i >= 0; --i) {
    p[i] = static_cast<std::uint8_t>(v & 0xFF);
    v >>= 8;
  }
}

// The authenticated bytes (the layout documented in lcmt_signed_command.lcm); returns their count.
std::size_t AuthBytes(const SignedCommand& c, std::uint8_t* out) noexcept {
  std::size_t n = 0;
  std::memcpy(out, kDomain, sizeof(kDomain));
  n += sizeof(kDomain);
  PutBe(out + n, static_cast<std::uint64_t>(c.utime), 8);
  n += 8;
  PutBe(out + n, static_cast<std::uint64_t>(c.seq), 8);
  n += 8;
  std::memcpy(out + n, c.sender.data(), kSenderNameBytes);
  n += kSenderNameBytes;
  out[n++] = static_cast<std::uint8_t>(c.kind);
  const int size = c.payload_size < 0 ? 0 : (c.payload_size > kSignedPayloadBytes ? kSignedPayloadBytes : c.payload_size);
  PutBe(out + n, static_cast<std::uint16_t>(c.payload_size), 2);
  n += 2;
  std::memcpy(out + n, c.payload.data(), static_cast<std::size_t>(size));
  return n + static_cast<std::size_t>(size);
}

bool EnsureSodium() noexcept { return sodium_init() >= 0; }

int HexDigit(char ch) noexcept {
  if (ch >= '0' && ch <= '9') return ch - '0';
  if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
  if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
  return -1;
}

std::string Errno() { return std::strerror(errno); }

// Writes `len` bytes to `path` through a temporary file, fsync and rename (a crash leaves the
// old file or the new one, never half of one). No allocation.
bool WriteFileAtomically(const char* path, const char* tmp_path, const char* data, std::size_t len,
                         mode_t mode) noexcept {
  const int fd = ::open(tmp_path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, mode);
  if (fd < 0) return false;
  std::size_t done = 0;
  while (done < len) {
    const ssize_t w = ::write(fd, data + done, len - done);
    if (w < 0) {
      if (errno == EINTR) continue;
      ::close(fd);
      return false;
    }
    done += static_cast<std::size_t>(w);
  }
  const bool synced = ::fsync(fd) == 0;
  if (::close(fd) != 0 || !synced) return false;
  return ::rename(tmp_path, path) == 0;
}

}  // namespace

bool LoadCommandKey(const std::string& path, CommandKey* key, std::string* error) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    *error = "command key file '" + path + "': " + Errno();
    return false;
  }
  if (!S_ISREG(st.st_mode)) {
    *error = "command key file '" + path + "' is not a regular file";
    return false;
  }
  if ((st.st_mode & 077) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof(mode), "%04o", static_cast<unsigned>(st.st_mode & 07777));
    *error = "command key file '" + path + "' has mode " + mode +
             ": group or others may read it; run chmod 600 '" + path + "'";
    return false;
  }
  if (st.st_uid != ::geteuid()) {
    *error = "command key file '" + path + "' is owned by uid " + std::to_string(st.st_uid) + ", not by this user (uid " +
             std::to_string(::geteuid()) + ")";
    return false;
  }
  std::FILE* f = std::fopen(path.c_str(), "r");
  if (!f) {
    *error = "command key file '" + path + "': " + Errno();
    return false;
  }
  char text[160] = {};
  const std::size_t n = std::fread(text, 1, sizeof(text) - 1, f);
  std::fclose(f);
  std::size_t len = n;
  while (len > 0 && (text[len - 1] == '\n' || text[len - 1] == '\r' || text[len - 1] == ' ')) --len;
  if (len != 2 * kCommandKeyBytes) {
    *error = "command key file '" + path + "' must hold 64 hex digits (a 32-byte key, aclm command keygen makes one); found " +
             std::to_string(len) + " characters";
    return false;
  }
  for (int i = 0; i < kCommandKeyBytes; ++i) {
    const int hi = HexDigit(text[2 * i]);
    const int lo = HexDigit(text[2 * i + 1]);
    if (hi < 0 || lo < 0) {
      *error = "command key file '" + path + "': character " + std::to_string(2 * i + (hi < 0 ? 1 : 2)) +
               " is not a hex digit";
      return false;
    }
    key->bytes[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(hi * 16 + lo);
  }
  return true;
}

bool CreateCommandKey(const std::string& path, std::string* error) {
  if (!EnsureSodium()) {
    *error = "libsodium failed to initialise";
    return false;
  }
  CommandKey key;
  crypto_auth_keygen(key.bytes.data());
  char hex[2 * kCommandKeyBytes + 2] = {};
  for (int i = 0; i < kCommandKeyBytes; ++i) {
    std::snprintf(hex + 2 * i, 3, "%02x", key.bytes[static_cast<std::size_t>(i)]);
  }
  hex[2 * kCommandKeyBytes] = '\n';
  sodium_memzero(key.bytes.data(), key.bytes.size());
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) {
    *error = "cannot create command key file '" + path + "': " + Errno() + (errno == EEXIST ? " (never overwritten)" : "");
    return false;
  }
  const std::size_t len = 2 * kCommandKeyBytes + 1;
  const bool ok = ::write(fd, hex, len) == static_cast<ssize_t>(len) && ::fsync(fd) == 0;
  sodium_memzero(hex, sizeof(hex));
  if (::close(fd) != 0 || !ok) {
    *error = "cannot write command key file '" + path + "': " + Errno();
    return false;
  }
  return true;
}

bool ValidSenderName(const char* name, std::size_t capacity) noexcept {
  std::size_t n = 0;
  while (n < capacity && name[n] != '\0') {
    const char ch = name[n];
    const bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') || ch == '-' ||
                    ch == '_' || ch == '.' || ch == '@';
    if (!ok) return false;
    ++n;
  }
  if (n == 0 || n >= capacity) return false;  // empty, or no NUL inside the field
  for (std::size_t i = n; i < capacity; ++i) {
    if (name[i] != '\0') return false;  // NUL-padded: nothing hidden after the name
  }
  return true;
}

bool SetSender(const std::string& name, SignedCommand* c) noexcept {
  if (name.size() >= static_cast<std::size_t>(kSenderNameBytes)) return false;
  c->sender.fill('\0');
  std::memcpy(c->sender.data(), name.data(), name.size());
  return ValidSenderName(c->sender.data(), c->sender.size());
}

void SignCommand(const CommandKey& key, SignedCommand* c) noexcept {
  (void)EnsureSodium();
  std::uint8_t bytes[kAuthBytes];
  const std::size_t n = AuthBytes(*c, bytes);
  crypto_auth(c->mac.data(), bytes, n, key.bytes.data());
}

bool VerifyCommandMac(const CommandKey& key, const SignedCommand& c) noexcept {
  if (!EnsureSodium()) return false;
  if (c.payload_size < 0 || c.payload_size > kSignedPayloadBytes) return false;
  std::uint8_t bytes[kAuthBytes];
  const std::size_t n = AuthBytes(c, bytes);
  return crypto_auth_verify(c.mac.data(), bytes, n, key.bytes.data()) == 0;
}

// ---- sequences ---------------------------------------------------------------------------
bool SenderSequences::Load(const std::string& path, std::string* error) {
  path_ = path;
  tmp_path_ = path + ".tmp";
  count_ = 0;
  std::FILE* f = std::fopen(path.c_str(), "r");
  if (!f) {
    if (errno == ENOENT) return true;
    *error = "command sequence file '" + path + "': " + Errno();
    return false;
  }
  char line[128];
  int line_no = 0;
  bool ok = true;
  while (ok && std::fgets(line, sizeof(line), f)) {
    ++line_no;
    if (line[0] == '\n' || line[0] == '#') continue;
    char name[kSenderNameBytes + 8] = {};
    long long seq = 0;
    char extra = 0;
    const int got = std::sscanf(line, "%39s %lld %c", name, &seq, &extra);
    Entry e;
    const bool fits = std::strlen(name) < static_cast<std::size_t>(kSenderNameBytes);
    if (fits) std::memcpy(e.name.data(), name, std::strlen(name));
    if (got != 2 || !fits || !ValidSenderName(e.name.data(), e.name.size()) || seq < 1 || seq > kMaxCommandSeq) {
      *error = "command sequence file '" + path + "' line " + std::to_string(line_no) +
               ": expected '<sender> <seq>' (a sender name and 1..2^53)";
      ok = false;
    } else if (!Set(e.name.data(), seq)) {
      *error = "command sequence file '" + path + "': more than " + std::to_string(kMaxCommandSenders) + " senders";
      ok = false;
    }
  }
  std::fclose(f);
  return ok;
}

bool SenderSequences::Save() const noexcept {
  char buf[kMaxCommandSenders * (kSenderNameBytes + 24) + 64];
  std::size_t n = 0;
  n += static_cast<std::size_t>(std::snprintf(buf, sizeof(buf), "# aclm: last accepted signed command per sender\n"));
  for (int i = 0; i < count_; ++i) {
    const Entry& e = entries_[static_cast<std::size_t>(i)];
    n += static_cast<std::size_t>(
        std::snprintf(buf + n, sizeof(buf) - n, "%s %" PRId64 "\n", e.name.data(), e.seq));
  }
  return WriteFileAtomically(path_.c_str(), tmp_path_.c_str(), buf, n, 0600);
}

std::int64_t SenderSequences::Last(const char* sender) const noexcept {
  for (int i = 0; i < count_; ++i) {
    const Entry& e = entries_[static_cast<std::size_t>(i)];
    if (std::strncmp(e.name.data(), sender, kSenderNameBytes) == 0) return e.seq;
  }
  return 0;
}

void SenderSequences::Erase(const char* sender) noexcept {
  for (int i = 0; i < count_; ++i) {
    if (std::strncmp(entries_[static_cast<std::size_t>(i)].name.data(), sender, kSenderNameBytes) == 0) {
      entries_[static_cast<std::size_t>(i)] = entries_[static_cast<std::size_t>(count_ - 1)];
      --count_;
      return;
    }
  }
}

bool SenderSequences::Set(const char* sender, std::int64_t seq) noexcept {
  for (int i = 0; i < count_; ++i) {
    Entry& e = entries_[static_cast<std::size_t>(i)];
    if (std::strncmp(e.name.data(), sender, kSenderNameBytes) == 0) {
      e.seq = seq;
      return true;
    }
  }
  if (count_ >= kMaxCommandSenders) return false;
  Entry& e = entries_[static_cast<std::size_t>(count_++)];
  e.name.fill('\0');
  std::memcpy(e.name.data(), sender, strnlen(sender, kSenderNameBytes - 1));
  e.seq = seq;
  return true;
}

// ---- the controller's side ---------------------------------------------------------------
bool CommandAuthenticator::Open(const std::string& key_file, const std::string& sequence_file,
                                const CommandAuthSettings& settings, std::string* error) {
  if (!EnsureSodium()) {
    *error = "libsodium failed to initialise";
    return false;
  }
  settings_ = settings;
  if (!LoadCommandKey(key_file, &key_, error)) return false;
  if (!sequences_.Load(sequence_file, error)) return false;
  if (!sequences_.Save()) {  // found out now, not at the first command
    *error = "command sequence file '" + sequence_file + "' cannot be written: " + Errno();
    return false;
  }
  return true;
}

ValidationResult CommandAuthenticator::Authenticate(const SignedCommand& c, std::int64_t wall_utime) noexcept {
  if (!VerifyCommandMac(key_, c)) {
    return Refuse(CommandRefusal::kBadMac, "MAC does not verify with the team's key (wrong key or altered message)");
  }
  if (!ValidSenderName(c.sender.data(), c.sender.size())) {
    return Refuse(CommandRefusal::kBadSender, "sender name is not 1..31 of letters, digits, - _ . @");
  }
  const double skew = (static_cast<double>(c.utime) - static_cast<double>(wall_utime)) * 1e-6;
  if (!(std::abs(skew) <= settings_.window_s)) {
    return Refuse(CommandRefusal::kStale, "utime is %.1f s from the controller's clock (window %.1f s)", skew,
                  settings_.window_s);
  }
  if (c.seq < 1 || c.seq > kMaxCommandSeq) {
    return Refuse(CommandRefusal::kBadSequence, "seq %lld outside [1, 2^53]", static_cast<long long>(c.seq));
  }
  const std::int64_t last = sequences_.Last(c.sender.data());
  if (c.seq <= last) {
    return Refuse(CommandRefusal::kDuplicate, "seq %lld of sender '%s' is not newer than %lld (a replay or an old message)",
                  static_cast<long long>(c.seq), c.sender.data(), static_cast<long long>(last));
  }
  if (!sequences_.Set(c.sender.data(), c.seq)) {
    return Refuse(CommandRefusal::kBadSender, "more than %d senders: sender '%s' not remembered", kMaxCommandSenders,
                  c.sender.data());
  }
  if (!sequences_.Save()) {
    if (last > 0) {
      (void)sequences_.Set(c.sender.data(), last);
    } else {
      sequences_.Erase(c.sender.data());
    }
    return Refuse(CommandRefusal::kNotPersisted, "seq could not be stored (%s): not acted on", sequences_.path().c_str());
  }
  return {};
}

// ---- the sender's side -------------------------------------------------------------------
std::int64_t NextSenderSeq(const std::string& path, std::int64_t at_least, std::string* error) {
  std::int64_t last = 0;
  if (std::FILE* f = std::fopen(path.c_str(), "r")) {
    long long v = 0;
    const bool ok = std::fscanf(f, "%lld", &v) == 1 && v >= 0 && v < kMaxCommandSeq;
    std::fclose(f);
    if (!ok) {
      *error = "sender sequence file '" + path + "' does not hold a seq (0..2^53)";
      return 0;
    }
    last = v;
  } else if (errno != ENOENT) {
    *error = "sender sequence file '" + path + "': " + Errno();
    return 0;
  }
  const std::int64_t next = std::max(last + 1, at_least);
  char text[32];
  const int n = std::snprintf(text, sizeof(text), "%" PRId64 "\n", next);
  const std::string tmp = path + ".tmp";
  if (!WriteFileAtomically(path.c_str(), tmp.c_str(), text, static_cast<std::size_t>(n), 0600)) {
    *error = "sender sequence file '" + path + "' cannot be written: " + Errno();
    return 0;
  }
  return next;
}

}  // namespace aclm::firmware
