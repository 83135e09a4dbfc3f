#pragma once
// The transport seam: one CAN interface, frames as the kernel's `struct can_frame` bytes.
// Two ways to open it share all read/write code (FdCanTransport):
//   - OpenSocketCan: a SocketCAN raw socket (AF_CAN) — non-blocking, CAN_RAW_FILTER on the
//     ids this end expects, CAN_RAW_ERR_FILTER for bus-off and controller errors, kernel
//     receive timestamps (SO_TIMESTAMPNS);
//   - MakeSeqpacketPair: two connected AF_UNIX SOCK_SEQPACKET ends carrying the same 16-byte
//     frames (unit tests, benches, the emulator core on machines without AF_CAN). No
//     filtering happens there, so the backend's own id checks are exercised too.
// Send and Receive never block; they are RT calls (no allocation, no locks, no throw).
// Opening is start-up code and reports errors as text.

#include <linux/can.h>

#include <cstdint>
#include <memory>
#include <string>

namespace aclm::hal::can {

enum class [[nodiscard]] TransportStatus : std::int32_t {
  kOk = 0,
  kWouldBlock = 1,  // nothing to read, or the socket's queue is full (EAGAIN)
  kNoBuffers = 2,   // ENOBUFS: the interface's tx queue is full (txqueuelen)
  kNetDown = 3,     // ENETDOWN / ENXIO: interface down or controller bus-off
  kError = 4,       // any other errno (last_errno() has it)
  kBadFrame = 5,    // received something that is not a 16-byte can_frame
  kClosed = 6,      // the peer closed (seqpacket) or the transport is not open
};

constexpr const char* ToString(TransportStatus s) noexcept {
  switch (s) {
    case TransportStatus::kOk: return "ok";
    case TransportStatus::kWouldBlock: return "would block";
    case TransportStatus::kNoBuffers: return "no buffers (ENOBUFS)";
    case TransportStatus::kNetDown: return "network down";
    case TransportStatus::kError: return "error";
    case TransportStatus::kBadFrame: return "bad frame";
    case TransportStatus::kClosed: return "closed";
  }
  return "unknown";
}

class CanTransport {
 public:
  virtual ~CanTransport() = default;
  virtual TransportStatus Send(const can_frame& frame) noexcept = 0;
  // Non-blocking. *kernel_stamp_ns: the kernel's receive time (CLOCK_REALTIME ns), 0 if the
  // transport has none.
  virtual TransportStatus Receive(can_frame* frame, std::int64_t* kernel_stamp_ns) noexcept = 0;
  // A file descriptor that becomes readable when a frame is waiting (for epoll).
  virtual int fd() const noexcept = 0;
  virtual int last_errno() const noexcept = 0;
};

class FdCanTransport final : public CanTransport {
 public:
  // Takes ownership of `fd` (closed in the destructor). The fd is switched to non-blocking.
  explicit FdCanTransport(int fd) noexcept;
  ~FdCanTransport() override;
  FdCanTransport(const FdCanTransport&) = delete;
  FdCanTransport& operator=(const FdCanTransport&) = delete;

  TransportStatus Send(const can_frame& frame) noexcept override;
  TransportStatus Receive(can_frame* frame, std::int64_t* kernel_stamp_ns) noexcept override;
  int fd() const noexcept override { return fd_; }
  int last_errno() const noexcept override { return last_errno_; }

  // Fault injection at the seam (vcan has no bit timing, ACK or bus-off): the next `count`
  // sends fail with `status` without writing. Test and emulator use only.
  void InjectSendFailures(int count, TransportStatus status) noexcept {
    inject_count_ = count;
    inject_status_ = status;
  }

 private:
  int fd_ = -1;
  int last_errno_ = 0;
  int inject_count_ = 0;
  TransportStatus inject_status_ = TransportStatus::kNoBuffers;
};

// True if this kernel offers AF_CAN raw sockets; else false with the reason in *why.
bool SocketCanAvailable(std::string* why);

// Opens a raw CAN socket bound to `interface` (a "unix:NAME" bus: connects to its listener,
// whose absence is an error naming it; the filters do not apply there). `rx_ids`/`rx_count`: standard ids to accept
// (CAN_RAW_FILTER; rx_count 0 accepts everything). `err_mask`: CAN_RAW_ERR_FILTER mask
// (e.g. CAN_ERR_BUSOFF | CAN_ERR_CRTL | CAN_ERR_RESTARTED; 0 = no error frames).
// nullptr with *error set on failure.
std::unique_ptr<FdCanTransport> OpenSocketCan(const std::string& interface,
                                              const std::uint32_t* rx_ids, int rx_count,
                                              std::uint32_t err_mask, std::string* error);

// "unix:NAME" in place of an interface name (at most IFNAMSIZ − 1 characters in all): a bus
// that is an AF_UNIX SOCK_SEQPACKET connection to the motor emulator listening on the abstract
// address "\0aclm-can:NAME" (UnixCanListener) — the same 16-byte frames as a raw CAN socket,
// in real time, without the kernel's CAN layer: no filter (the backend's own id checks apply),
// no error frames, one peer. For machines without AF_CAN (docs/can.md, "Unix buses").
inline constexpr const char kUnixCanPrefix[] = "unix:";
bool IsUnixCanName(const std::string& interface) noexcept;

// The emulator's end of a unix bus: binds and listens at start-up; Accept waits for the one
// peer (the backend's OpenSocketCan connects) and returns the connected transport.
class UnixCanListener {
 public:
  static std::unique_ptr<UnixCanListener> Listen(const std::string& interface, std::string* error);
  ~UnixCanListener();
  UnixCanListener(const UnixCanListener&) = delete;
  UnixCanListener& operator=(const UnixCanListener&) = delete;
  // Waits up to timeout_s for the peer; nullptr and *error when none came.
  std::unique_ptr<FdCanTransport> Accept(double timeout_s, std::string* error);

 private:
  UnixCanListener(int fd, std::string name) : fd_(fd), name_(std::move(name)) {}
  int fd_ = -1;
  std::string name_;
};

// A connected pair: what one end sends, the other receives.
bool MakeSeqpacketPair(std::unique_ptr<FdCanTransport>* a, std::unique_ptr<FdCanTransport>* b,
                       std::string* error);

// Frame helpers.
inline can_frame MakeFrame(std::uint32_t id, const std::uint8_t* data, std::uint8_t len) noexcept {
  can_frame f{};
  f.can_id = id;
  f.can_dlc = len;
  for (std::uint8_t i = 0; i < len && i < CAN_MAX_DLEN; ++i) f.data[i] = data[i];
  return f;
}

}  // namespace aclm::hal::can
