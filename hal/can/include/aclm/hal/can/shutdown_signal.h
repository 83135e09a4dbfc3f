#pragma once
// SIGTERM / SIGINT → "send exit frames and stop". The handler only sets an atomic flag
// (async-signal-safe); the CAN backend checks it at the start of every tick and, when set,
// sends exit-motor-mode frames to every motor and becomes inactive.

namespace aclm::hal::can {

// Installs handlers for SIGTERM and SIGINT (start-up code; idempotent).
void InstallShutdownSignalHandlers() noexcept;
bool ShutdownRequested() noexcept;
// Sets the flag as the handler would (tests) / clears it.
void RequestShutdown() noexcept;
void ClearShutdownRequest() noexcept;

}  // namespace aclm::hal::can
