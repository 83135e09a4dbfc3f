#include "aclm/hal/can/transport.h"

#include <fcntl.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstddef>
#include <cstring>
#include <ctime>
#include <vector>

namespace aclm::hal::can {

namespace {

TransportStatus FromErrno(int e) noexcept {
  switch (e) {
    case EAGAIN: return TransportStatus::kWouldBlock;
    case ENOBUFS: return TransportStatus::kNoBuffers;
    case ENETDOWN:
    case ENXIO:
    case ENODEV: return TransportStatus::kNetDown;
    case EPIPE:
    case ECONNRESET:
    case ENOTCONN: return TransportStatus::kClosed;
    default: return TransportStatus::kError;
  }
}

std::string Errno(const char* what, const std::string& iface) {
  return std::string(what) + " (" + iface + "): " + std::strerror(errno);
}

// The abstract address of unix bus `interface` ("unix:NAME" → "\0aclm-can:NAME").
socklen_t UnixCanAddress(const std::string& interface, sockaddr_un* a) noexcept {
  *a = sockaddr_un{};
  a->sun_family = AF_UNIX;
  const std::string path = std::string("aclm-can:") + interface.substr(sizeof(kUnixCanPrefix) - 1);
  std::memcpy(a->sun_path + 1, path.data(), path.size());  // sun_path[0] = 0: abstract
  return static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + 1 + path.size());
}

bool UnixCanNameValid(const std::string& interface) noexcept {
  return IsUnixCanName(interface) && interface.size() > sizeof(kUnixCanPrefix) - 1 && interface.size() < IFNAMSIZ;
}

}  // namespace

FdCanTransport::FdCanTransport(int fd) noexcept : fd_(fd) {
  if (fd_ >= 0) {
    const int flags = fcntl(fd_, F_GETFL, 0);
    if (flags >= 0) (void)fcntl(fd_, F_SETFL, flags | O_NONBLOCK);
    const int on = 1;
    (void)setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof(on));
  }
}

FdCanTransport::~FdCanTransport() {
  if (fd_ >= 0) close(fd_);
}

TransportStatus FdCanTransport::Send(const can_frame& frame) noexcept {
  if (fd_ < 0) return TransportStatus::kClosed;
  if (inject_count_ > 0) {
    --inject_count_;
    return inject_status_;
  }
  const ssize_t n = send(fd_, &frame, sizeof(frame), MSG_DONTWAIT | MSG_NOSIGNAL);
  if (n == static_cast<ssize_t>(sizeof(frame))) return TransportStatus::kOk;
  if (n < 0) {
    last_errno_ = errno;
    return FromErrno(errno);
  }
  return TransportStatus::kError;
}

TransportStatus FdCanTransport::Receive(can_frame* frame, std::int64_t* kernel_stamp_ns) noexcept {
  if (fd_ < 0) return TransportStatus::kClosed;
  // Receive into a buffer larger than a classic frame so that a CAN FD frame or garbage of
  // another size is seen (and refused) as such instead of being silently truncated.
  alignas(can_frame) unsigned char buf[sizeof(canfd_frame)];
  alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec)) * 2];
  iovec iov{buf, sizeof(buf)};
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = control;
  msg.msg_controllen = sizeof(control);
  const ssize_t n = recvmsg(fd_, &msg, MSG_DONTWAIT);
  if (n < 0) {
    last_errno_ = errno;
    return FromErrno(errno);
  }
  if (n == 0) return TransportStatus::kClosed;
  *kernel_stamp_ns = 0;
  for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
      timespec ts;
      std::memcpy(&ts, CMSG_DATA(c), sizeof(ts));
      *kernel_stamp_ns = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
    }
  }
  if (n != static_cast<ssize_t>(sizeof(can_frame))) return TransportStatus::kBadFrame;
  std::memcpy(frame, buf, sizeof(can_frame));
  if (frame->can_dlc > CAN_MAX_DLEN) return TransportStatus::kBadFrame;
  return TransportStatus::kOk;
}

bool IsUnixCanName(const std::string& interface) noexcept {
  return interface.compare(0, sizeof(kUnixCanPrefix) - 1, kUnixCanPrefix) == 0;
}

std::unique_ptr<UnixCanListener> UnixCanListener::Listen(const std::string& interface, std::string* error) {
  auto fail = [&](std::string msg, int fd) -> std::unique_ptr<UnixCanListener> {
    if (fd >= 0) close(fd);
    if (error != nullptr) *error = std::move(msg);
    return nullptr;
  };
  if (!UnixCanNameValid(interface)) {
    return fail("bad unix bus name '" + interface + "' (unix:NAME, at most " + std::to_string(IFNAMSIZ - 1) +
                " characters)", -1);
  }
  const int fd = socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
  if (fd < 0) return fail(Errno("socket(AF_UNIX, SOCK_SEQPACKET)", interface), -1);
  sockaddr_un a;
  const socklen_t n = UnixCanAddress(interface, &a);
  if (bind(fd, reinterpret_cast<sockaddr*>(&a), n) != 0) {
    return fail(Errno("bind", interface) + (errno == EADDRINUSE ? " (another emulator listens on it)" : ""), fd);
  }
  if (listen(fd, 1) != 0) return fail(Errno("listen", interface), fd);
  return std::unique_ptr<UnixCanListener>(new UnixCanListener(fd, interface));
}

UnixCanListener::~UnixCanListener() {
  if (fd_ >= 0) close(fd_);
}

std::unique_ptr<FdCanTransport> UnixCanListener::Accept(double timeout_s, std::string* error) {
  pollfd p{fd_, POLLIN, 0};
  const int ms = timeout_s <= 0.0 ? 0 : static_cast<int>(timeout_s * 1e3);
  const int r = poll(&p, 1, ms);
  if (r <= 0) {
    if (error != nullptr) {
      *error = r == 0 ? name_ + ": no peer connected within " + std::to_string(timeout_s) + " s"
                      : Errno("poll", name_);
    }
    return nullptr;
  }
  const int c = accept4(fd_, nullptr, nullptr, SOCK_CLOEXEC);
  if (c < 0) {
    if (error != nullptr) *error = Errno("accept", name_);
    return nullptr;
  }
  return std::make_unique<FdCanTransport>(c);
}

bool SocketCanAvailable(std::string* why) {
  const int s = socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (s < 0) {
    if (why != nullptr) *why = std::string("socket(AF_CAN, SOCK_RAW, CAN_RAW): ") + std::strerror(errno);
    return false;
  }
  close(s);
  return true;
}

std::unique_ptr<FdCanTransport> OpenSocketCan(const std::string& interface, const std::uint32_t* rx_ids,
                                              int rx_count, std::uint32_t err_mask, std::string* error) {
  auto fail = [&](std::string msg, int fd) -> std::unique_ptr<FdCanTransport> {
    if (fd >= 0) close(fd);
    if (error != nullptr) *error = std::move(msg);
    return nullptr;
  };
  if (IsUnixCanName(interface)) {
    if (!UnixCanNameValid(interface)) {
      return fail("bad unix bus name '" + interface + "' (unix:NAME, at most " + std::to_string(IFNAMSIZ - 1) +
                  " characters)", -1);
    }
    const int ufd = socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
    if (ufd < 0) return fail(Errno("socket(AF_UNIX, SOCK_SEQPACKET)", interface), -1);
    sockaddr_un a;
    const socklen_t n = UnixCanAddress(interface, &a);
    if (connect(ufd, reinterpret_cast<sockaddr*>(&a), n) != 0) {
      return fail(Errno("connect", interface) + " (is aclm-motor-emulator listening on it? start it first)", ufd);
    }
    return std::make_unique<FdCanTransport>(ufd);  // non-blocking from here (its constructor)
  }
  if (interface.empty() || interface.size() >= IFNAMSIZ) return fail("bad interface name '" + interface + "'", -1);
  const int fd = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) return fail(Errno("socket(AF_CAN)", interface), -1);
  const unsigned int index = if_nametoindex(interface.c_str());
  if (index == 0) return fail(Errno("if_nametoindex", interface), fd);
  if (rx_count > 0) {
    std::vector<can_filter> filters(static_cast<std::size_t>(rx_count));
    for (int i = 0; i < rx_count; ++i) {
      // Standard data frames with exactly this id (EFF and RTR bits must be clear).
      filters[static_cast<std::size_t>(i)].can_id = rx_ids[i] & CAN_SFF_MASK;
      filters[static_cast<std::size_t>(i)].can_mask = CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG;
    }
    if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(),
                   static_cast<socklen_t>(filters.size() * sizeof(can_filter))) != 0) {
      return fail(Errno("setsockopt(CAN_RAW_FILTER)", interface), fd);
    }
  }
  const can_err_mask_t mask = err_mask;
  if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &mask, sizeof(mask)) != 0) {
    return fail(Errno("setsockopt(CAN_RAW_ERR_FILTER)", interface), fd);
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(index);
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    return fail(Errno("bind", interface), fd);
  }
  return std::make_unique<FdCanTransport>(fd);
}

bool MakeSeqpacketPair(std::unique_ptr<FdCanTransport>* a, std::unique_ptr<FdCanTransport>* b,
                       std::string* error) {
  int sv[2];
  if (socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, sv) != 0) {
    if (error != nullptr) *error = std::string("socketpair(AF_UNIX, SOCK_SEQPACKET): ") + std::strerror(errno);
    return false;
  }
  *a = std::make_unique<FdCanTransport>(sv[0]);
  *b = std::make_unique<FdCanTransport>(sv[1]);
  return true;
}

}  // namespace aclm::hal::can
