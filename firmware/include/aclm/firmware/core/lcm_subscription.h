#pragma once
// One LCM subscription as an RAII object, on LCM's C API (lcm_subscribe / lcm_unsubscribe):
// the only way this project subscribes. Publishing and handle()/handleTimeout() stay on
// lcm::LCM (they are plain calls into the C library).
//
// Why not lcm::LCM::subscribe: under -fsanitize=undefined (the asan preset) the C++ wrapper's
// dispatch (`LCMMHSubscription<...>::cb_func` in lcm-cpp-impl.hpp, LCM 1.3.1 from Debian, GCC 12)
// dereferences a pointer that is not its subscription — null, 0x1 or the lcm_t* — and the
// process stops or segfaults (docs/reliability.md, "LCM under the sanitizers"). The same
// program with -fno-sanitize=vptr, or without sanitizers, is dispatched correctly, and so is a
// plain C callback, which is what this class registers: there is no polymorphic object
// between the library and the handler.
//
// Use:
//   lcm::LCM lcm(url);
//   LcmSubscription<aclmlcm::lcmt_command_ack> acks(lcm, kChannelAck, &Waiter::OnAck, &waiter);
//   LcmSubscription<LcmBytes> raw(lcm, kChannelGoal, [&](const LcmBytes& b) { ... });
//   while (...) lcm.handleTimeout(50);
// The subscription must not outlive the lcm::LCM (declare it after; it unsubscribes in its
// destructor) and is neither copied nor moved (the C library holds its address). Create and
// destroy it on the thread that calls handle(), or before that thread starts / after it ends:
// LCM 1.3's subscribe and handle are not meant to race.
//
// Allocation: the constructor may allocate (the std::function, LCM's own subscription record);
// dispatching a message allocates nothing here (a decode of a message with only fixed-size
// arrays, one call through the std::function).

#include <lcm/lcm-cpp.hpp>
#include <lcm/lcm.h>

#include <cstdint>
#include <functional>
#include <string>
#include <type_traits>
#include <utility>

namespace aclm::firmware {

// A received message as bytes, for handlers that decode it themselves (e.g. to answer a message
// that does not decode instead of dropping it): LcmSubscription<LcmBytes>.
struct LcmBytes {
  const void* data = nullptr;
  std::uint32_t size = 0;
  std::int64_t recv_utime = 0;  // LCM's receive time, µs
  const char* channel = "";     // valid during the call only
};

// Msg: an lcm-gen C++ type (decoded; a message that does not decode is counted in
// decode_failures() and not delivered), or LcmBytes (delivered as received).
template <typename Msg>
class LcmSubscription {
 public:
  using Handler = std::function<void(const Msg&)>;

  // `channel` is a regular expression, as in lcm_subscribe. A failed subscription (an LCM that
  // is not good()) leaves ok() false and never calls the handler.
  LcmSubscription(lcm::LCM& lcm, const std::string& channel, Handler handler)
      : lcm_(lcm.getUnderlyingLCM()), handler_(std::move(handler)) {
    if (lcm_ != nullptr && handler_) sub_ = lcm_subscribe(lcm_, channel.c_str(), &LcmSubscription::OnMessage, this);
  }

  // A member function of `object` (which must outlive the subscription).
  template <typename C>
  LcmSubscription(lcm::LCM& lcm, const std::string& channel, void (C::*method)(const Msg&), C* object)
      : LcmSubscription(lcm, channel, Handler([method, object](const Msg& m) { (object->*method)(m); })) {}

  ~LcmSubscription() {
    if (sub_ != nullptr) (void)lcm_unsubscribe(lcm_, sub_);
  }

  LcmSubscription(const LcmSubscription&) = delete;
  LcmSubscription& operator=(const LcmSubscription&) = delete;
  LcmSubscription(LcmSubscription&&) = delete;
  LcmSubscription& operator=(LcmSubscription&&) = delete;

  [[nodiscard]] bool ok() const { return sub_ != nullptr; }
  [[nodiscard]] std::int64_t delivered() const { return delivered_; }
  [[nodiscard]] std::int64_t decode_failures() const { return decode_failures_; }

 private:
  // The C callback (lcm_msg_handler_t); user_data is the LcmSubscription registered above.
  static void OnMessage(const lcm_recv_buf_t* rbuf, const char* channel, void* user_data) {
    auto* self = static_cast<LcmSubscription*>(user_data);
    if constexpr (std::is_same_v<Msg, LcmBytes>) {
      const LcmBytes bytes{rbuf->data, rbuf->data_size, rbuf->recv_utime, channel};
      ++self->delivered_;
      self->handler_(bytes);
    } else {
      Msg msg;
      if (msg.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) {
        ++self->decode_failures_;
        return;
      }
      // lcm-gen's decoders store doubles through int64_t pointers (lcm_coretypes.h): under
      // strict aliasing GCC may read a double field from before the decode. The barrier makes
      // the compiler assume `msg` was rewritten here, so the handler reads what was decoded.
      asm volatile("" : : "r"(&msg) : "memory");
      ++self->delivered_;
      self->handler_(msg);
    }
  }

  lcm_t* lcm_ = nullptr;
  lcm_subscription_t* sub_ = nullptr;
  Handler handler_;
  std::int64_t delivered_ = 0;
  std::int64_t decode_failures_ = 0;
};

}  // namespace aclm::firmware
