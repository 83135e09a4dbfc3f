#include "aclm/sim_hal/mujoco_handlers.h"

#include <atomic>
#include <cstring>

#include <mujoco/mujoco.h>

#include "aclm/base/check.h"

namespace aclm::sim_hal {
namespace {

std::atomic<std::int64_t> g_warnings{0};
char g_last_warning[256] = {0};
char g_last_error[256] = {0};

void OnWarning(const char* msg) {
  g_warnings.fetch_add(1, std::memory_order_relaxed);
  std::strncpy(g_last_warning, msg, sizeof(g_last_warning) - 1);
}

void OnError(const char* msg) {
  std::strncpy(g_last_error, msg, sizeof(g_last_error) - 1);
  ::aclm::base::DemandFailed("MuJoCo error", g_last_error, __FILE__, __LINE__);
}

}  // namespace

void InstallMujocoHandlers() noexcept {
  mju_user_warning = OnWarning;
  mju_user_error = OnError;
}

std::int64_t MujocoWarningCount() noexcept { return g_warnings.load(std::memory_order_relaxed); }
const char* LastMujocoWarning() noexcept { return g_last_warning; }

}  // namespace aclm::sim_hal
