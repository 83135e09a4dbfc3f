#pragma once
// One LCM udpm endpoint without LCM's threads and queues: a UDP socket joined to an IPv4
// multicast group, sending and reading LCM's short-message datagrams ("LC02": magic, sequence
// number, channel name, payload; the framing lcm-spy and lcm-logger read). What UdpLink (the
// ADMM iterates) and the team forming are built on. Send, Read and Wait allocate nothing,
// lock nothing and do not throw (sendto, ppoll, recv into the buffers Open made).

#include <netinet/in.h>

#include <cstdint>
#include <memory>
#include <string>

namespace aclm::firmware {

struct LcmUdpConfig {
  std::string group = "239.255.76.67";  // LCM's default group and port
  int port = 7667;
  int ttl = 0;  // 0: this host only; 1: the robots' subnet
};

class LcmUdpSocket {
 public:
  static constexpr int kChannelBytes = 64;  // LCM's channel names: at most 63 characters
  // The groups a socket may use: config.group + 0 … + kGroupSpan − 1 (consecutive addresses;
  // UdpLink gives each robot its own, so that a host receives only its own traffic).
  static constexpr int kGroupSpan = 16;
  // Start-up: opens, binds (shared with every other process on the port) and joins group
  // config.group + join_offset. Null and *error naming the setting or the call that failed.
  static std::unique_ptr<LcmUdpSocket> Open(const LcmUdpConfig& config, int max_payload, std::string* error,
                                            int join_offset = 0);
  ~LcmUdpSocket();
  LcmUdpSocket(const LcmUdpSocket&) = delete;
  LcmUdpSocket& operator=(const LcmUdpSocket&) = delete;

  // The buffer a message is encoded into before Send (max_payload bytes).
  std::uint8_t* payload() noexcept;
  // Sends the first `bytes` of payload() on `channel` to group config.group + group_offset.
  // False when the stack refused it (or the offset is outside the span).
  bool Send(const char* channel, int bytes, int group_offset = 0) noexcept;
  // One waiting datagram, without waiting: its channel and payload (valid until the next
  // Read). False when none waits. Datagrams that are not LC02 or are too long are skipped.
  bool Read(const char** channel, const std::uint8_t** payload, int* bytes) noexcept;
  // When the datagram the last Read returned arrived, on the monotonic clock: the kernel's
  // receive stamp (SO_TIMESTAMPNS, moved from the real-time clock), not when it was read (a
  // clock probe read by a polling thread would otherwise carry the poll's wait).
  std::int64_t arrival_ns() const noexcept { return arrival_ns_; }
  // Waits until a datagram is readable or until `until_ns` (monotonic clock). True if one is.
  bool Wait(std::int64_t until_ns) noexcept;

 private:
  LcmUdpSocket(int fd, int max_payload, const sockaddr_in& dest);  // dest: the base group
  int fd_;
  int max_payload_;
  sockaddr_in dest_;
  std::uint32_t seq_ = 0;
  std::int64_t arrival_ns_ = 0;
  std::unique_ptr<std::uint8_t[]> tx_, rx_;
};

}  // namespace aclm::firmware
