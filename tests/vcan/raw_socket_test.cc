// Raw AF_CAN sockets on vcan: the kernel behaviour the SocketCAN backend relies on
// (CAN_RAW_FILTER, CAN_RAW_ERR_FILTER, SO_TIMESTAMP, own-message loopback, non-blocking
// reads, frame-size checks), checked against the real Linux CAN stack.
//
// Runs only where AF_CAN works: under qemu via tests/vcan/vcan_harness.py on machines whose
// kernel has no CAN, natively where the host has vcan. Interfaces come from
// ACLM_VCAN_IFACES (space separated, set by the harness; default "vcan0 vcan1").
//
// Absence of a frame is proved without timing: frames on one interface reach every socket
// in send order, and each receiver is served in the same pass over the receiver lists, so
// once a later "sentinel" frame has arrived, an earlier frame that was not queued never
// will be. Waits for a frame that must arrive use a generous poll() timeout (kWaitMs) that
// only turns a lost frame into a failure instead of a hang; nothing asserts on time.

#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <array>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "aclm/testing/alloc_guard.h"

namespace {

constexpr int kWaitMs = 10000;  // a frame that must arrive: wait this long before failing

std::vector<std::string> Interfaces() {
  std::vector<std::string> names;
  const char* env = std::getenv("ACLM_VCAN_IFACES");
  std::istringstream in(env != nullptr ? env : "vcan0 vcan1");
  for (std::string name; in >> name;) {
    names.push_back(name);
  }
  return names;
}

std::string Iface(std::size_t i) {
  const std::vector<std::string> names = Interfaces();
  return i < names.size() ? names[i] : "vcan" + std::to_string(i);
}

class CanSocket {
 public:
  CanSocket() = default;
  explicit CanSocket(int fd) : fd_(fd) {}
  CanSocket(CanSocket&& other) noexcept : fd_(std::exchange(other.fd_, -1)) {}
  CanSocket& operator=(CanSocket&& other) noexcept {
    std::swap(fd_, other.fd_);
    return *this;
  }
  CanSocket(const CanSocket&) = delete;
  CanSocket& operator=(const CanSocket&) = delete;
  ~CanSocket() {
    if (fd_ >= 0) {
      close(fd_);
    }
  }
  int fd() const { return fd_; }

 private:
  int fd_ = -1;
};

// A non-blocking CAN_RAW socket bound to `iface` ("" binds to every CAN interface).
// Returns fd -1 and records a test failure with the reason on error.
CanSocket OpenRaw(const std::string& iface) {
  const int fd = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    ADD_FAILURE() << "socket(PF_CAN, SOCK_RAW, CAN_RAW): " << std::strerror(errno)
                  << " (this test needs a kernel with CAN: run it through "
                     "tests/vcan/vcan_harness.py)";
    return CanSocket();
  }
  CanSocket s(fd);
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  if (!iface.empty()) {
    const unsigned index = if_nametoindex(iface.c_str());
    if (index == 0) {
      ADD_FAILURE() << "no interface " << iface << ": " << std::strerror(errno);
      return CanSocket();
    }
    addr.can_ifindex = static_cast<int>(index);
  }
  if (bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    ADD_FAILURE() << "bind to " << (iface.empty() ? "all" : iface) << ": "
                  << std::strerror(errno);
    return CanSocket();
  }
  return s;
}

can_frame Frame(canid_t id, std::initializer_list<std::uint8_t> data) {
  can_frame f{};
  f.can_id = id;
  f.len = static_cast<std::uint8_t>(data.size());
  std::size_t i = 0;
  for (const std::uint8_t b : data) {
    f.data[i++] = b;
  }
  return f;
}

bool Send(const CanSocket& s, const can_frame& f) {
  const ssize_t n = write(s.fd(), &f, sizeof(f));
  if (n != static_cast<ssize_t>(sizeof(f))) {
    ADD_FAILURE() << "write of frame 0x" << std::hex << f.can_id << " returned " << std::dec
                  << n << ": " << std::strerror(errno);
    return false;
  }
  return true;
}

struct Received {
  can_frame frame{};
  int ifindex = 0;
  int msg_flags = 0;
  std::optional<timeval> timestamp;
};

// Waits (poll, up to kWaitMs) for one frame; nullopt on timeout or error.
std::optional<Received> Receive(const CanSocket& s, int wait_ms = kWaitMs) {
  pollfd p{s.fd(), POLLIN, 0};
  const int ready = poll(&p, 1, wait_ms);
  if (ready <= 0) {
    return std::nullopt;
  }
  Received r;
  sockaddr_can addr{};
  iovec iov{&r.frame, sizeof(r.frame)};
  alignas(cmsghdr) std::array<char, CMSG_SPACE(sizeof(timeval)) * 2> control{};
  msghdr msg{};
  msg.msg_name = &addr;
  msg.msg_namelen = sizeof(addr);
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = control.data();
  msg.msg_controllen = control.size();
  const ssize_t n = recvmsg(s.fd(), &msg, 0);
  if (n != static_cast<ssize_t>(sizeof(can_frame))) {
    ADD_FAILURE() << "recvmsg returned " << n << ": " << std::strerror(errno);
    return std::nullopt;
  }
  r.ifindex = addr.can_ifindex;
  r.msg_flags = msg.msg_flags;
  for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMP) {
      timeval tv{};
      std::memcpy(&tv, CMSG_DATA(c), sizeof(tv));
      r.timestamp = tv;
    }
  }
  return r;
}

// True if nothing is queued right now (non-blocking read says EAGAIN).
bool QueueEmpty(const CanSocket& s) {
  can_frame f{};
  const ssize_t n = read(s.fd(), &f, sizeof(f));
  return n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK);
}

// Receives frames until one with `sentinel_id` arrives; returns the ids before and
// including it. Fails (empty result) if the sentinel never comes.
std::vector<canid_t> IdsUntil(const CanSocket& s, canid_t sentinel_id) {
  std::vector<canid_t> ids;
  for (int i = 0; i < 1000; ++i) {
    const std::optional<Received> r = Receive(s);
    if (!r) {
      ADD_FAILURE() << "sentinel 0x" << std::hex << sentinel_id << " never arrived";
      return {};
    }
    ids.push_back(r->frame.can_id);
    if (r->frame.can_id == sentinel_id) {
      return ids;
    }
  }
  ADD_FAILURE() << "too many frames before the sentinel";
  return {};
}

bool SetFilters(const CanSocket& s, const std::vector<can_filter>& filters) {
  const int rc = setsockopt(s.fd(), SOL_CAN_RAW, CAN_RAW_FILTER,
                            filters.empty() ? nullptr : filters.data(),
                            static_cast<socklen_t>(filters.size() * sizeof(can_filter)));
  if (rc != 0) {
    ADD_FAILURE() << "setsockopt(CAN_RAW_FILTER): " << std::strerror(errno);
  }
  return rc == 0;
}

constexpr canid_t kExact = CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG;

TEST(RawSocket, FrameSentOnOneSocketArrivesOnAnother) {
  const CanSocket tx = OpenRaw(Iface(0));
  const CanSocket rx = OpenRaw(Iface(0));
  ASSERT_GE(tx.fd(), 0);
  ASSERT_GE(rx.fd(), 0);
  ASSERT_TRUE(Send(tx, Frame(0x123, {0xDE, 0xAD, 0xBE, 0xEF})));
  const std::optional<Received> r = Receive(rx);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->frame.can_id, 0x123u);
  ASSERT_EQ(r->frame.len, 4);
  const std::array<std::uint8_t, 4> expected = {0xDE, 0xAD, 0xBE, 0xEF};
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(r->frame.data[i], expected[i]) << "byte " << i;
  }
  EXPECT_EQ(r->ifindex, static_cast<int>(if_nametoindex(Iface(0).c_str())));
  EXPECT_EQ(r->msg_flags & MSG_CONFIRM, 0) << "another socket's frame is not a confirmation";
  // The sender does not see its own frame unless CAN_RAW_RECV_OWN_MSGS is set; both
  // sockets were served in the same pass, so its queue is final now.
  EXPECT_TRUE(QueueEmpty(tx));
}

TEST(RawSocket, RecvOwnMsgsDeliversOwnFrameFlaggedAsConfirm) {
  const CanSocket tx = OpenRaw(Iface(0));
  ASSERT_GE(tx.fd(), 0);
  const int on = 1;
  ASSERT_EQ(setsockopt(tx.fd(), SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &on, sizeof(on)), 0);
  ASSERT_TRUE(Send(tx, Frame(0x321, {0x01})));
  const std::optional<Received> r = Receive(tx);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->frame.can_id, 0x321u);
  EXPECT_NE(r->msg_flags & MSG_CONFIRM, 0);
}

TEST(RawSocket, ExactIdFilterRejectsOtherIdsAndFrameFormats) {
  const CanSocket tx = OpenRaw(Iface(0));
  const CanSocket rx = OpenRaw(Iface(0));
  ASSERT_GE(rx.fd(), 0);
  ASSERT_TRUE(SetFilters(rx, {{0x123, kExact}}));
  // Neighbouring ids, the same id as an extended frame and as a remote frame: all rejected.
  ASSERT_TRUE(Send(tx, Frame(0x122, {1})));
  ASSERT_TRUE(Send(tx, Frame(0x124, {2})));
  ASSERT_TRUE(Send(tx, Frame(0x123 | CAN_EFF_FLAG, {3})));
  ASSERT_TRUE(Send(tx, Frame(0x123 | CAN_RTR_FLAG, {})));
  ASSERT_TRUE(Send(tx, Frame(0x123, {4})));
  const std::optional<Received> r = Receive(rx);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->frame.can_id, 0x123u);
  EXPECT_EQ(r->frame.data[0], 4) << "an earlier, rejected frame got through";
  EXPECT_TRUE(QueueEmpty(rx));
}

TEST(RawSocket, MaskFilterAcceptsAnIdRange) {
  const CanSocket tx = OpenRaw(Iface(0));
  const CanSocket rx = OpenRaw(Iface(0));
  ASSERT_GE(rx.fd(), 0);
  ASSERT_TRUE(SetFilters(rx, {{0x140, 0x7F0}}));  // 0x140..0x14F
  for (const canid_t id : {0x13Fu, 0x140u, 0x150u, 0x14Fu, 0x240u, 0x14Au}) {
    ASSERT_TRUE(Send(tx, Frame(id, {0})));
  }
  EXPECT_EQ(IdsUntil(rx, 0x14A), (std::vector<canid_t>{0x140, 0x14F, 0x14A}));
  EXPECT_TRUE(QueueEmpty(rx));
}

TEST(RawSocket, SeveralFiltersAreOred) {
  const CanSocket tx = OpenRaw(Iface(0));
  const CanSocket rx = OpenRaw(Iface(0));
  ASSERT_GE(rx.fd(), 0);
  ASSERT_TRUE(SetFilters(rx, {{0x201, kExact}, {0x205, kExact}, {0x206, kExact}}));
  for (canid_t id = 0x200; id <= 0x206; ++id) {
    ASSERT_TRUE(Send(tx, Frame(id, {static_cast<std::uint8_t>(id & 0xFF)})));
  }
  EXPECT_EQ(IdsUntil(rx, 0x206), (std::vector<canid_t>{0x201, 0x205, 0x206}));
}

TEST(RawSocket, InverseFilterRejectsOnlyTheGivenId) {
  const CanSocket tx = OpenRaw(Iface(0));
  const CanSocket rx = OpenRaw(Iface(0));
  ASSERT_GE(rx.fd(), 0);
  ASSERT_TRUE(SetFilters(rx, {{0x300 | CAN_INV_FILTER, CAN_SFF_MASK}}));
  ASSERT_TRUE(Send(tx, Frame(0x300, {0})));
  ASSERT_TRUE(Send(tx, Frame(0x301, {0})));
  ASSERT_TRUE(Send(tx, Frame(0x300, {0})));
  ASSERT_TRUE(Send(tx, Frame(0x302, {0})));
  EXPECT_EQ(IdsUntil(rx, 0x302), (std::vector<canid_t>{0x301, 0x302}));
}

TEST(RawSocket, EmptyFilterListReceivesNoDataFrames) {
  const CanSocket tx = OpenRaw(Iface(0));
  const CanSocket none = OpenRaw(Iface(0));
  const CanSocket all = OpenRaw(Iface(0));
  ASSERT_GE(none.fd(), 0);
  ASSERT_GE(all.fd(), 0);
  ASSERT_TRUE(SetFilters(none, {}));
  ASSERT_TRUE(Send(tx, Frame(0x010, {0})));
  ASSERT_TRUE(Send(tx, Frame(0x011, {0})));
  EXPECT_EQ(IdsUntil(all, 0x011), (std::vector<canid_t>{0x010, 0x011}));
  EXPECT_TRUE(QueueEmpty(none));
}

TEST(RawSocket, ErrorFramesReachOnlySocketsWhoseErrMaskSelectsTheirClass) {
  const CanSocket tx = OpenRaw(Iface(0));
  const CanSocket busoff = OpenRaw(Iface(0));
  const CanSocket plain = OpenRaw(Iface(0));
  ASSERT_GE(busoff.fd(), 0);
  ASSERT_GE(plain.fd(), 0);
  const can_err_mask_t mask = CAN_ERR_BUSOFF;
  ASSERT_EQ(setsockopt(busoff.fd(), SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &mask, sizeof(mask)), 0);
  // Error frames as a driver reports them (class bits in can_id, CAN_ERR_DLC bytes). A raw
  // socket may send them on vcan, which is how tests inject bus errors.
  can_frame crtl = Frame(CAN_ERR_FLAG | CAN_ERR_CRTL, {0, CAN_ERR_CRTL_RX_PASSIVE, 0, 0, 0, 0, 0, 0});
  can_frame off = Frame(CAN_ERR_FLAG | CAN_ERR_BUSOFF, {0, 0, 0, 0, 0, 0, 0, 0});
  ASSERT_EQ(crtl.len, CAN_ERR_DLC);
  ASSERT_TRUE(Send(tx, crtl));
  ASSERT_TRUE(Send(tx, off));
  ASSERT_TRUE(Send(tx, Frame(0x042, {0})));  // sentinel, a data frame every socket takes
  EXPECT_EQ(IdsUntil(busoff, 0x042), (std::vector<canid_t>{CAN_ERR_FLAG | CAN_ERR_BUSOFF, 0x042}));
  // Default err_mask is 0: no error frame at all.
  EXPECT_EQ(IdsUntil(plain, 0x042), (std::vector<canid_t>{0x042}));
}

TEST(RawSocket, SoTimestampDeliversKernelReceiveTime) {
  const CanSocket tx = OpenRaw(Iface(0));
  const CanSocket rx = OpenRaw(Iface(0));
  ASSERT_GE(rx.fd(), 0);
  const int on = 1;
  ASSERT_EQ(setsockopt(rx.fd(), SOL_SOCKET, SO_TIMESTAMP, &on, sizeof(on)), 0);
  timespec before{};
  timespec after{};
  ASSERT_EQ(clock_gettime(CLOCK_REALTIME, &before), 0);
  ASSERT_TRUE(Send(tx, Frame(0x0AA, {0x55})));
  const std::optional<Received> r = Receive(rx);
  ASSERT_EQ(clock_gettime(CLOCK_REALTIME, &after), 0);
  ASSERT_TRUE(r.has_value());
  ASSERT_TRUE(r->timestamp.has_value()) << "no SCM_TIMESTAMP control message";
  // An ordering check, not a timing one: the stamp lies between the send and the
  // receive, up to the microsecond truncation of struct timeval (slack 1e-3 s).
  const double stamp = static_cast<double>(r->timestamp->tv_sec) +
                       1e-6 * static_cast<double>(r->timestamp->tv_usec);
  const double t0 = static_cast<double>(before.tv_sec) + 1e-9 * static_cast<double>(before.tv_nsec);
  const double t1 = static_cast<double>(after.tv_sec) + 1e-9 * static_cast<double>(after.tv_nsec);
  constexpr double kSlackS = 1e-3;
  EXPECT_GE(stamp, t0 - kSlackS);
  EXPECT_LE(stamp, t1 + kSlackS);
  // Reported, not asserted (docs/vcan.md): send call to kernel receive stamp.
  std::printf("[vcan-metric] raw_socket_send_to_rx_stamp %.1f us\n", 1e6 * (stamp - t0));
}

TEST(RawSocket, EmptyNonBlockingReadSaysEagain) {
  const CanSocket rx = OpenRaw(Iface(0));
  ASSERT_GE(rx.fd(), 0);
  ASSERT_TRUE(SetFilters(rx, {{0x7FF, kExact}}));  // nothing else here sends 0x7FF
  can_frame f{};
  errno = 0;
  EXPECT_EQ(read(rx.fd(), &f, sizeof(f)), -1);
  EXPECT_TRUE(errno == EAGAIN || errno == EWOULDBLOCK) << std::strerror(errno);
}

TEST(RawSocket, MalformedWritesAreRefusedByTheKernel) {
  const CanSocket tx = OpenRaw(Iface(0));
  ASSERT_GE(tx.fd(), 0);
  can_frame f = Frame(0x123, {1, 2, 3});
  errno = 0;
  EXPECT_EQ(write(tx.fd(), &f, 10), -1) << "a write that is not sizeof(can_frame)";
  EXPECT_EQ(errno, EINVAL);
  f.len = 9;  // more than CAN_MAX_DLEN in a classic frame
  errno = 0;
  EXPECT_EQ(write(tx.fd(), &f, sizeof(f)), -1);
  EXPECT_EQ(errno, EINVAL);
}

TEST(RawSocket, SocketBoundToAllInterfacesSeesWhichOneAFrameCameFrom) {
  ASSERT_GE(Interfaces().size(), 2u) << "needs two vcan interfaces";
  const CanSocket tx1 = OpenRaw(Iface(1));
  const CanSocket any = OpenRaw("");
  ASSERT_GE(tx1.fd(), 0);
  ASSERT_GE(any.fd(), 0);
  ASSERT_TRUE(SetFilters(any, {{0x5A5, kExact}}));
  ASSERT_TRUE(Send(tx1, Frame(0x5A5, {7})));
  const std::optional<Received> r = Receive(any);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->ifindex, static_cast<int>(if_nametoindex(Iface(1).c_str())));
}

TEST(RawSocket, InterfacesAreSeparateBuses) {
  ASSERT_GE(Interfaces().size(), 2u) << "needs two vcan interfaces";
  const CanSocket tx1 = OpenRaw(Iface(1));
  const CanSocket tx0 = OpenRaw(Iface(0));
  const CanSocket rx0 = OpenRaw(Iface(0));
  ASSERT_GE(rx0.fd(), 0);
  ASSERT_TRUE(Send(tx1, Frame(0x111, {1})));  // other bus: never seen on Iface(0)
  ASSERT_TRUE(Send(tx0, Frame(0x222, {2})));
  // Different devices are not ordered with respect to each other, so this can only check
  // that the first frame on Iface(0) is its own and, below, that 0x111 is not queued.
  EXPECT_EQ(IdsUntil(rx0, 0x222), (std::vector<canid_t>{0x222}));
  EXPECT_TRUE(QueueEmpty(rx0));
}

TEST(RawSocket, BurstArrivesCompleteAndInOrder) {
  const CanSocket tx = OpenRaw(Iface(0));
  const CanSocket rx = OpenRaw(Iface(0));
  ASSERT_GE(rx.fd(), 0);
  constexpr int kFrames = 64;  // about 19 motors x 3 ticks; fits the default receive buffer
  for (int i = 0; i < kFrames; ++i) {
    ASSERT_TRUE(Send(tx, Frame(0x400 + static_cast<canid_t>(i % 16),
                               {static_cast<std::uint8_t>(i), static_cast<std::uint8_t>(~i)})));
  }
  for (int i = 0; i < kFrames; ++i) {
    const std::optional<Received> r = Receive(rx);
    ASSERT_TRUE(r.has_value()) << "frame " << i << " lost";
    EXPECT_EQ(r->frame.can_id, 0x400 + static_cast<canid_t>(i % 16));
    EXPECT_EQ(r->frame.data[0], static_cast<std::uint8_t>(i));
    EXPECT_EQ(r->frame.data[1], static_cast<std::uint8_t>(~i));
  }
  EXPECT_TRUE(QueueEmpty(rx));
}

TEST(RawSocket, SendAndReceivePathDoesNotAllocate) {
  const CanSocket tx = OpenRaw(Iface(0));
  const CanSocket rx = OpenRaw(Iface(0));
  ASSERT_GE(rx.fd(), 0);
  ASSERT_TRUE(SetFilters(rx, {{0x600, 0x7F0}}));
  constexpr int kRounds = 32;
  int received = 0;
  aclm::testing::AllocGuard guard;
  for (int i = 0; i < kRounds; ++i) {
    can_frame out{};
    out.can_id = 0x600 + static_cast<canid_t>(i % 16);
    out.len = 8;
    out.data[0] = static_cast<std::uint8_t>(i);
    if (write(tx.fd(), &out, sizeof(out)) != static_cast<ssize_t>(sizeof(out))) {
      break;
    }
    pollfd p{rx.fd(), POLLIN, 0};
    if (poll(&p, 1, kWaitMs) != 1) {
      break;
    }
    can_frame in{};
    if (read(rx.fd(), &in, sizeof(in)) == static_cast<ssize_t>(sizeof(in)) &&
        in.can_id == out.can_id && in.data[0] == out.data[0]) {
      ++received;
    }
  }
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_EQ(received, kRounds) << "every round trip must complete";
}

}  // namespace
