#include "aclm/firmware/core/signed_command.h"

#include <cstring>

#include <aclmlcm/lcmt_goal_command.hpp>
#include <aclmlcm/lcmt_mode_request.hpp>
#include <aclmlcm/lcmt_signed_command.hpp>

namespace aclm::firmware {

namespace {
template <typename Msg>
bool Seal(const CommandKey& key, const char* sender, std::int8_t kind, const Msg& msg, SignedCommand* c) noexcept {
  *c = SignedCommand{};
  const std::size_t len = std::strlen(sender);
  if (len >= c->sender.size()) return false;
  std::memcpy(c->sender.data(), sender, len);
  if (!ValidSenderName(c->sender.data(), c->sender.size())) return false;
  const int n = msg.encode(c->payload.data(), 0, static_cast<int>(c->payload.size()));
  if (n < 0) return false;
  c->utime = msg.utime;
  c->seq = msg.seq;
  c->kind = kind;
  c->payload_size = static_cast<std::int16_t>(n);
  SignCommand(key, c);
  return true;
}

template <typename Msg>
bool Open(const SignedCommand& c, std::int8_t kind, Msg* msg) noexcept {
  if (c.kind != kind || c.payload_size <= 0 || c.payload_size > kSignedPayloadBytes) return false;
  if (msg->decode(c.payload.data(), 0, c.payload_size) != c.payload_size) return false;
  return msg->utime == c.utime && msg->seq == c.seq;
}
}  // namespace

bool MakeSignedGoal(const CommandKey& key, const char* sender, const GoalCommand& g, SignedCommand* c) noexcept {
  aclmlcm::lcmt_goal_command m{};
  m.utime = g.utime;
  m.seq = g.seq;
  for (int i = 0; i < 3; ++i) m.position[i] = g.position[i];
  m.yaw = g.yaw;
  m.max_speed = g.max_speed;
  return Seal(key, sender, kSignedGoal, m, c);
}

bool MakeSignedMode(const CommandKey& key, const char* sender, const ModeCommand& mc, SignedCommand* c) noexcept {
  aclmlcm::lcmt_mode_request m{};
  m.utime = mc.utime;
  m.seq = mc.seq;
  m.robot = static_cast<std::int8_t>(mc.robot);
  m.request = static_cast<std::int8_t>(mc.request);
  return Seal(key, sender, kSignedMode, m, c);
}

void ToLcm(const SignedCommand& c, aclmlcm::lcmt_signed_command* out) noexcept {
  out->utime = c.utime;
  out->seq = c.seq;
  for (std::size_t i = 0; i < c.sender.size(); ++i) out->sender[i] = static_cast<std::int8_t>(c.sender[i]);
  out->kind = c.kind;
  out->payload_size = c.payload_size;
  for (std::size_t i = 0; i < c.payload.size(); ++i) out->payload[i] = c.payload[i];
  for (std::size_t i = 0; i < c.mac.size(); ++i) out->mac[i] = c.mac[i];
}

void FromLcm(const aclmlcm::lcmt_signed_command& in, SignedCommand* c) noexcept {
  c->utime = in.utime;
  c->seq = in.seq;
  for (std::size_t i = 0; i < c->sender.size(); ++i) c->sender[i] = static_cast<char>(in.sender[i]);
  c->kind = in.kind;
  c->payload_size = in.payload_size;
  for (std::size_t i = 0; i < c->payload.size(); ++i) c->payload[i] = in.payload[i];
  for (std::size_t i = 0; i < c->mac.size(); ++i) c->mac[i] = in.mac[i];
}

bool DecodeSignedGoal(const SignedCommand& c, GoalCommand* g) noexcept {
  aclmlcm::lcmt_goal_command m{};
  if (!Open(c, kSignedGoal, &m)) return false;
  g->utime = m.utime;
  g->seq = m.seq;
  for (int i = 0; i < 3; ++i) g->position[i] = m.position[i];
  g->yaw = m.yaw;
  g->max_speed = m.max_speed;
  return true;
}

bool DecodeSignedMode(const SignedCommand& c, ModeCommand* mc) noexcept {
  aclmlcm::lcmt_mode_request m{};
  if (!Open(c, kSignedMode, &m)) return false;
  mc->utime = m.utime;
  mc->seq = m.seq;
  mc->robot = m.robot;
  mc->request = m.request;
  return true;
}

}  // namespace aclm::firmware
