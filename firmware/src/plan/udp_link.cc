#include "aclm/firmware/plan/udp_link.h"

#include <arpa/inet.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>

#include "aclm/base/periodic_timer.h"

namespace aclm::firmware {

using planning::IterateStamp;
using planning::LinkDirection;

namespace {

constexpr std::uint32_t kMagicShort = 0x4c433032;  // "LC02": one LCM message in one datagram
constexpr int kHeaderBytes = 8;                     // magic, sequence number (big-endian)
constexpr const char* kDirectionName[2] = {"COUPLING", "ITERATE"};

std::size_t Uz(int k) { return static_cast<std::size_t>(k); }
int Index(LinkDirection d, int robot) { return static_cast<int>(d) * kMaxRobots + robot; }
int Values(LinkDirection d, int nodes) {
  return 12 * nodes + 6 + (d == LinkDirection::kToRobot ? 2 : 1);  // admm_link.h's layouts
}
// Lexicographic (solve, iteration): is a later than b?
bool Later(const IterateStamp& a, const IterateStamp& b) {
  return a.solve != b.solve ? a.solve > b.solve : a.iteration > b.iteration;
}
bool Same(const IterateStamp& a, const IterateStamp& b) { return a.solve == b.solve && a.iteration == b.iteration; }

}  // namespace

struct UdpLink::Mailbox {
  bool full = false;       // holds a message
  bool delivered = false;  // … already returned once
  IterateStamp stamp{};
  std::unique_ptr<double[]> values;
};

std::unique_ptr<UdpLink> UdpLink::Open(const UdpLinkConfig& config, UdpLinkRole role, int robot, int robots,
                                       int nodes, std::string* error) {
  auto fail = [&](const std::string& why) -> std::unique_ptr<UdpLink> {
    if (error != nullptr) *error = why;
    return nullptr;
  };
  if (robots < 1 || robots > kMaxRobots) return fail("robots = " + std::to_string(robots) + " is not in [1, 8]");
  if (nodes < 1 || nodes > kAdmmWireMaxNodes) return fail("nodes = " + std::to_string(nodes) + " is not in [1, 100]");
  if (role == UdpLinkRole::kRobot && (robot < 0 || robot >= robots)) {
    return fail("robot " + std::to_string(robot) + " is not in [0, " + std::to_string(robots - 1) + "]");
  }
  in_addr group{};
  if (inet_pton(AF_INET, config.group.c_str(), &group) != 1 || (ntohl(group.s_addr) >> 28) != 0xE) {
    return fail("group '" + config.group + "' is not an IPv4 multicast address (224.0.0.0/4)");
  }
  if (config.port < 1 || config.port > 65535) return fail("port " + std::to_string(config.port) + " is not in [1, 65535]");
  if (config.ttl < 0 || config.ttl > 255) return fail("ttl " + std::to_string(config.ttl) + " is not in [0, 255]");
  if (!(config.deadline > 0.0) || config.deadline > 10.0) return fail("deadline must be in (0, 10] s");
  const std::size_t longest = config.channel_prefix.size() + std::strlen("_COUPLING_") + 1;
  if (config.channel_prefix.empty() || longest >= static_cast<std::size_t>(kNameBytes)) {
    return fail("channel prefix '" + config.channel_prefix + "' must be 1 to 52 characters");
  }
  std::unique_ptr<UdpLink> link(new UdpLink(config, role, robot, robots, nodes));
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return fail(std::string("socket: ") + std::strerror(errno));
  link->fd_ = fd;
  const int one = 1;
  const int rcvbuf = 4 << 20;  // a burst of every robot's iterates stays queued
  const unsigned char ttl = static_cast<unsigned char>(config.ttl), loop = 1;
  sockaddr_in any{};
  any.sin_family = AF_INET;
  any.sin_port = htons(static_cast<std::uint16_t>(config.port));
  any.sin_addr.s_addr = htonl(INADDR_ANY);
  ip_mreq join{};
  join.imr_multiaddr = group;
  join.imr_interface.s_addr = htonl(INADDR_ANY);
  if (::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one)) != 0 ||
      ::setsockopt(fd, SOL_SOCKET, SO_REUSEPORT, &one, sizeof(one)) != 0) {
    return fail(std::string("SO_REUSEADDR/SO_REUSEPORT: ") + std::strerror(errno));
  }
  (void)::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof(rcvbuf));  // capped by the kernel: best effort
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&any), sizeof(any)) != 0) {
    return fail("bind to port " + std::to_string(config.port) + ": " + std::strerror(errno));
  }
  if (::setsockopt(fd, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof(ttl)) != 0 ||
      ::setsockopt(fd, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof(loop)) != 0) {
    return fail(std::string("IP_MULTICAST_TTL/LOOP: ") + std::strerror(errno));
  }
  if (::setsockopt(fd, IPPROTO_IP, IP_ADD_MEMBERSHIP, &join, sizeof(join)) != 0) {
    return fail("joining " + config.group + ": " + std::strerror(errno) +
                " (no multicast route? `ip route add 224.0.0.0/4 dev lo` on a host without one)");
  }
  link->dest_.sin_family = AF_INET;
  link->dest_.sin_port = any.sin_port;
  link->dest_.sin_addr = group;
  return link;
}

UdpLink::UdpLink(const UdpLinkConfig& config, UdpLinkRole role, int robot, int robots, int nodes)
    : config_(config), role_(role), robot_(robot), robots_(robots), nodes_(nodes) {
  const int payload = std::max(AdmmWire::EncodedBytes(LinkDirection::kToRobot),
                               AdmmWire::EncodedBytes(LinkDirection::kToCoordinator));
  tx_capacity_ = rx_capacity_ = kHeaderBytes + kNameBytes + payload;
  tx_ = std::make_unique<std::uint8_t[]>(Uz(tx_capacity_));
  rx_ = std::make_unique<std::uint8_t[]>(Uz(rx_capacity_ + 1));  // one more: a datagram too long shows
  const int most = std::max(Values(LinkDirection::kToRobot, nodes), Values(LinkDirection::kToCoordinator, nodes));
  scratch_ = std::make_unique<double[]>(Uz(most));
  mail_ = std::make_unique<Mailbox[]>(Uz(2 * kMaxRobots));
  for (int d = 0; d < 2; ++d) {
    for (int i = 0; i < robots; ++i) {
      const auto dir = static_cast<LinkDirection>(d);
      mail_[Uz(Index(dir, i))].values = std::make_unique<double[]>(Uz(Values(dir, nodes)));
      std::snprintf(names_[Uz(Index(dir, i))].data(), kNameBytes, "%s_%s_%d", config.channel_prefix.c_str(),
                    kDirectionName[d], i);
    }
  }
}

UdpLink::~UdpLink() {
  if (fd_ >= 0) ::close(fd_);
}

std::string UdpLink::Channel(LinkDirection d, int robot) const { return names_[Uz(Index(d, robot))].data(); }

const LinkCounts& UdpLink::counts(LinkDirection d) const noexcept { return counts_[Uz(static_cast<int>(d))]; }

bool UdpLink::Listens(LinkDirection d, int robot) const noexcept {
  return role_ == UdpLinkRole::kCoordinator ? d == LinkDirection::kToCoordinator
                                            : d == LinkDirection::kToRobot && robot == robot_;
}

UdpLink::Mailbox& UdpLink::Mail(LinkDirection d, int robot) noexcept { return mail_[Uz(Index(d, robot))]; }

void UdpLink::Send(LinkDirection d, const IterateStamp& s, const double* values, int count) noexcept {
  if (s.robot < 0 || s.robot >= robots_ || count != Values(d, nodes_)) return;
  LinkCounts& c = counts_[Uz(static_cast<int>(d))];
  ++c.sent;
  const char* name = names_[Uz(Index(d, s.robot))].data();
  const int name_bytes = static_cast<int>(std::strlen(name)) + 1;
  const std::uint32_t magic = htonl(kMagicShort), seq = htonl(++datagram_seq_);
  std::memcpy(tx_.get(), &magic, 4);
  std::memcpy(tx_.get() + 4, &seq, 4);
  std::memcpy(tx_.get() + kHeaderBytes, name, Uz(name_bytes));
  AdmmWireHeader h;
  h.seq = ++seq_[Uz(Index(d, s.robot))];
  h.sender_ns = base::MonotonicNowNs();
  h.stamp = s;
  h.nodes = nodes_;
  const int offset = kHeaderBytes + name_bytes;
  const int n = tx_wire_.Encode(d, h, values, count, tx_.get() + offset, tx_capacity_ - offset);
  if (n < 0) {
    ++c.refused_malformed;
    return;
  }
  const ssize_t sent = ::sendto(fd_, tx_.get(), Uz(offset + n), 0, reinterpret_cast<const sockaddr*>(&dest_),
                                sizeof(dest_));
  if (sent == offset + n) {
    c.bytes += sent;
  } else {
    ++c.lost;  // the local stack refused it (buffer full, no route): the receiver will miss it
  }
  last_send_ns_ = h.sender_ns;
}

void UdpLink::Take(const char* datagram, int length) noexcept {
  if (length < kHeaderBytes + 2) return;
  std::uint32_t magic = 0;
  std::memcpy(&magic, datagram, 4);
  if (ntohl(magic) != kMagicShort) return;  // another LCM framing (fragments) or not LCM: not ours
  const char* name = datagram + kHeaderBytes;
  const int room = std::min(kNameBytes, length - kHeaderBytes);
  const void* end = std::memchr(name, '\0', Uz(room));
  if (end == nullptr) return;
  const int name_bytes = static_cast<int>(static_cast<const char*>(end) - name) + 1;
  // Which of this team's channels: the names are few, compare them all.
  int which = -1;
  for (int d = 0; d < 2 && which < 0; ++d) {
    for (int i = 0; i < robots_; ++i) {
      if (std::strcmp(name, names_[Uz(Index(static_cast<LinkDirection>(d), i))].data()) == 0) {
        which = Index(static_cast<LinkDirection>(d), i);
        break;
      }
    }
  }
  if (which < 0) return;  // another channel on the group
  const auto d = static_cast<LinkDirection>(which / kMaxRobots);
  const int robot = which % kMaxRobots;
  if (!Listens(d, robot)) return;  // our own sends (multicast loopback), another robot's couplings
  LinkCounts& c = counts_[Uz(static_cast<int>(d))];
  const int count = Values(d, nodes_);
  AdmmWireHeader h;
  const auto* payload = reinterpret_cast<const std::uint8_t*>(datagram + kHeaderBytes + name_bytes);
  if (!rx_wire_.Decode(d, payload, length - kHeaderBytes - name_bytes, &h, scratch_.get(), count) ||
      h.stamp.robot != robot) {
    ++c.refused_malformed;
    return;
  }
  Mailbox& mb = Mail(d, robot);
  if (mb.full && Same(h.stamp, mb.stamp)) {
    ++c.refused_duplicate;
    return;
  }
  if (mb.full && !Later(h.stamp, mb.stamp)) {
    ++c.refused_stale;  // older than what is held (reordered)
    return;
  }
  std::memcpy(mb.values.get(), scratch_.get(), sizeof(double) * Uz(count));
  mb.stamp = h.stamp;
  mb.full = true;
  mb.delivered = false;
}

void UdpLink::Drain() noexcept {
  for (;;) {
    const ssize_t n = ::recv(fd_, rx_.get(), Uz(rx_capacity_ + 1), MSG_DONTWAIT);
    if (n < 0) return;  // EAGAIN: nothing more (or an error: the caller's deadline decides)
    if (n <= rx_capacity_) Take(reinterpret_cast<const char*>(rx_.get()), static_cast<int>(n));
  }
}

bool UdpLink::Pump(std::int64_t until_ns, LinkDirection d, int robot, const IterateStamp& s, bool exact) noexcept {
  Mailbox& mb = Mail(d, robot);
  auto ready = [&] { return mb.full && !mb.delivered && (exact ? Same(mb.stamp, s) : Later(mb.stamp, s)); };
  for (;;) {
    Drain();
    if (ready()) return true;
    const std::int64_t left = until_ns - base::MonotonicNowNs();
    if (left <= 0) return false;
    pollfd p{fd_, POLLIN, 0};
    const timespec wait{static_cast<time_t>(left / 1'000'000'000), static_cast<long>(left % 1'000'000'000)};
    if (::ppoll(&p, 1, &wait, nullptr) < 0 && errno != EINTR) return false;
  }
}

bool UdpLink::Receive(LinkDirection d, const IterateStamp& s, double* values, int count) noexcept {
  if (s.robot < 0 || s.robot >= robots_ || count != Values(d, nodes_) || !Listens(d, s.robot)) return false;
  const auto deadline_ns = static_cast<std::int64_t>(config_.deadline * 1e9);
  const std::int64_t start = std::max(last_send_ns_, std::int64_t{0});
  LinkCounts& c = counts_[Uz(static_cast<int>(d))];
  if (!Pump(std::max(start + deadline_ns, base::MonotonicNowNs()), d, s.robot, s, true)) {
    ++c.missed;
    return false;
  }
  Mailbox& mb = Mail(d, s.robot);
  std::memcpy(values, mb.values.get(), sizeof(double) * Uz(count));
  mb.delivered = true;
  ++c.accepted;
  return true;
}

bool UdpLink::WaitCoupling(double timeout_s, IterateStamp* s, double* values, int count) noexcept {
  if (role_ != UdpLinkRole::kRobot || count != Values(LinkDirection::kToRobot, nodes_)) return false;
  Mailbox& mb = Mail(LinkDirection::kToRobot, robot_);
  const std::int64_t until = base::MonotonicNowNs() + static_cast<std::int64_t>(timeout_s * 1e9);
  LinkCounts& c = counts_[Uz(static_cast<int>(LinkDirection::kToRobot))];
  if (!Pump(until, LinkDirection::kToRobot, robot_, last_coupling_, false)) return false;
  *s = mb.stamp;
  last_coupling_ = mb.stamp;
  std::memcpy(values, mb.values.get(), sizeof(double) * Uz(count));
  mb.delivered = true;
  ++c.accepted;
  return true;
}

}  // namespace aclm::firmware
