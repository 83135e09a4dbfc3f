#include "aclm/firmware/plan/lcm_udp_socket.h"

#include <arpa/inet.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>

#include "aclm/base/periodic_timer.h"

namespace aclm::firmware {
namespace {

constexpr std::uint32_t kMagicShort = 0x4c433032;  // "LC02": one LCM message in one datagram
constexpr int kHeaderBytes = 8;                     // magic, sequence number (big-endian)

std::size_t Uz(int k) { return static_cast<std::size_t>(k); }

}  // namespace

std::unique_ptr<LcmUdpSocket> LcmUdpSocket::Open(const LcmUdpConfig& config, int max_payload, std::string* error,
                                                 int join_offset) {
  auto fail = [&](const std::string& why) -> std::unique_ptr<LcmUdpSocket> {
    if (error != nullptr) *error = why;
    return nullptr;
  };
  in_addr group{};
  if (inet_pton(AF_INET, config.group.c_str(), &group) != 1 || (ntohl(group.s_addr) >> 28) != 0xE ||
      ((ntohl(group.s_addr) + kGroupSpan - 1) >> 28) != 0xE) {
    return fail("group '" + config.group + "' is not an IPv4 multicast address (224.0.0.0/4) with " +
                std::to_string(kGroupSpan - 1) + " more after it");
  }
  if (join_offset < 0 || join_offset >= kGroupSpan) return fail("group offset " + std::to_string(join_offset) + " is outside the span");
  if (config.port < 1 || config.port > 65535) return fail("port " + std::to_string(config.port) + " is not in [1, 65535]");
  if (config.ttl < 0 || config.ttl > 255) return fail("ttl " + std::to_string(config.ttl) + " is not in [0, 255]");
  if (max_payload < 1 || max_payload > 65000) return fail("a message of " + std::to_string(max_payload) + " bytes does not fit one datagram");
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return fail(std::string("socket: ") + std::strerror(errno));
  auto close_and_fail = [&](const std::string& why) {
    ::close(fd);
    return fail(why + ": " + std::strerror(errno));
  };
  const int one = 1;
  const int rcvbuf = 4 << 20;  // a burst of every robot's messages stays queued
  const unsigned char ttl = static_cast<unsigned char>(config.ttl), loop = 1;
  sockaddr_in any{};
  any.sin_family = AF_INET;
  any.sin_port = htons(static_cast<std::uint16_t>(config.port));
  any.sin_addr.s_addr = htonl(INADDR_ANY);
  ip_mreq join{};
  join.imr_multiaddr.s_addr = htonl(ntohl(group.s_addr) + static_cast<std::uint32_t>(join_offset));
  join.imr_interface.s_addr = htonl(INADDR_ANY);
  if (::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one)) != 0 ||
      ::setsockopt(fd, SOL_SOCKET, SO_REUSEPORT, &one, sizeof(one)) != 0) {
    return close_and_fail("SO_REUSEADDR/SO_REUSEPORT");
  }
  (void)::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof(rcvbuf));  // capped by the kernel: best effort
  (void)::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof(one));   // arrival_ns (else: when read)
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&any), sizeof(any)) != 0) {
    return close_and_fail("bind to port " + std::to_string(config.port));
  }
  if (::setsockopt(fd, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof(ttl)) != 0 ||
      ::setsockopt(fd, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof(loop)) != 0) {
    return close_and_fail("IP_MULTICAST_TTL/LOOP");
  }
  if (::setsockopt(fd, IPPROTO_IP, IP_ADD_MEMBERSHIP, &join, sizeof(join)) != 0) {
    return close_and_fail("joining " + config.group + " + " + std::to_string(join_offset) +
                          " (no multicast route? `ip route add 224.0.0.0/4 dev lo` on a host without one)");
  }
  sockaddr_in dest{};
  dest.sin_family = AF_INET;
  dest.sin_port = any.sin_port;
  dest.sin_addr = group;
  return std::unique_ptr<LcmUdpSocket>(new LcmUdpSocket(fd, max_payload, dest));
}

LcmUdpSocket::LcmUdpSocket(int fd, int max_payload, const sockaddr_in& dest)
    : fd_(fd),
      max_payload_(max_payload),
      dest_(dest),
      tx_(std::make_unique<std::uint8_t[]>(Uz(kHeaderBytes + kChannelBytes + max_payload))),
      rx_(std::make_unique<std::uint8_t[]>(Uz(kHeaderBytes + kChannelBytes + max_payload + 1))) {}

LcmUdpSocket::~LcmUdpSocket() { ::close(fd_); }

std::uint8_t* LcmUdpSocket::payload() noexcept { return tx_.get() + kHeaderBytes + kChannelBytes; }

bool LcmUdpSocket::Send(const char* channel, int bytes, int group_offset) noexcept {
  const std::size_t name = ::strnlen(channel, kChannelBytes);
  if (name == 0 || name >= static_cast<std::size_t>(kChannelBytes) || bytes < 0 || bytes > max_payload_ ||
      group_offset < 0 || group_offset >= kGroupSpan) {
    return false;
  }
  // Header and name go right before the payload, so the datagram is contiguous.
  std::uint8_t* start = payload() - static_cast<int>(name + 1) - kHeaderBytes;
  const std::uint32_t magic = htonl(kMagicShort), seq = htonl(++seq_);
  std::memcpy(start, &magic, 4);
  std::memcpy(start + 4, &seq, 4);
  std::memcpy(start + kHeaderBytes, channel, name + 1);
  const std::size_t total = kHeaderBytes + name + 1 + Uz(bytes);
  sockaddr_in dest = dest_;
  dest.sin_addr.s_addr = htonl(ntohl(dest_.sin_addr.s_addr) + static_cast<std::uint32_t>(group_offset));
  const ssize_t sent = ::sendto(fd_, start, total, 0, reinterpret_cast<const sockaddr*>(&dest), sizeof(dest));
  return sent == static_cast<ssize_t>(total);
}

bool LcmUdpSocket::Read(const char** channel, const std::uint8_t** payload, int* bytes) noexcept {
  const int capacity = kHeaderBytes + kChannelBytes + max_payload_;
  for (;;) {
    iovec iov{rx_.get(), Uz(capacity + 1)};
    alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec))];
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof(control);
    const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n < 0) return false;  // EAGAIN: nothing waits (or an error: the caller's deadline decides)
    arrival_ns_ = base::MonotonicNowNs();
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level != SOL_SOCKET || c->cmsg_type != SCM_TIMESTAMPNS) continue;
      timespec stamp{}, real{};
      std::memcpy(&stamp, CMSG_DATA(c), sizeof(stamp));
      ::clock_gettime(CLOCK_REALTIME, &real);
      // The stamp is on the real-time clock: moved by the two clocks' difference now (a step of
      // the real-time clock between the arrival and this read would show: it is not after it).
      const std::int64_t age = (static_cast<std::int64_t>(real.tv_sec) - stamp.tv_sec) * 1'000'000'000 +
                               (real.tv_nsec - stamp.tv_nsec);
      if (age >= 0 && age < 10'000'000'000) arrival_ns_ -= age;
    }
    if (n > capacity || n < kHeaderBytes + 2) continue;
    std::uint32_t magic = 0;
    std::memcpy(&magic, rx_.get(), 4);
    if (ntohl(magic) != kMagicShort) continue;  // LCM's fragments, or not LCM
    const char* name = reinterpret_cast<const char*>(rx_.get() + kHeaderBytes);
    const int room = std::min(static_cast<int>(n) - kHeaderBytes, kChannelBytes);
    const void* end = std::memchr(name, '\0', Uz(room));
    if (end == nullptr) continue;
    const int name_bytes = static_cast<int>(static_cast<const char*>(end) - name) + 1;
    *channel = name;
    *payload = rx_.get() + kHeaderBytes + name_bytes;
    *bytes = static_cast<int>(n) - kHeaderBytes - name_bytes;
    return true;
  }
}

bool LcmUdpSocket::Wait(std::int64_t until_ns) noexcept {
  for (;;) {
    const std::int64_t left = until_ns - base::MonotonicNowNs();
    if (left <= 0) return false;
    pollfd p{fd_, POLLIN, 0};
    const timespec wait{static_cast<time_t>(left / 1'000'000'000), static_cast<long>(left % 1'000'000'000)};
    const int r = ::ppoll(&p, 1, &wait, nullptr);
    if (r > 0) return true;
    if (r < 0 && errno != EINTR) return false;
  }
}

}  // namespace aclm::firmware
