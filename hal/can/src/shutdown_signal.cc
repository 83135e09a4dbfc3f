#include "aclm/hal/can/shutdown_signal.h"

#include <csignal>

namespace aclm::hal::can {

namespace {

volatile std::sig_atomic_t g_shutdown = 0;

extern "C" void OnShutdownSignal(int /*signo*/) { g_shutdown = 1; }

}  // namespace

void InstallShutdownSignalHandlers() noexcept {
  struct sigaction sa {};
  sa.sa_handler = OnShutdownSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;
  (void)sigaction(SIGTERM, &sa, nullptr);
  (void)sigaction(SIGINT, &sa, nullptr);
}

bool ShutdownRequested() noexcept { return g_shutdown != 0; }
void RequestShutdown() noexcept { g_shutdown = 1; }
void ClearShutdownRequest() noexcept { g_shutdown = 0; }

}  // namespace aclm::hal::can
