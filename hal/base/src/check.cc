#include "aclm/base/check.h"
#include "aclm/base/demand_recorder.h"

#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <cstring>

namespace aclm::base {
namespace {

void WriteAll(const char* s) noexcept {
  const std::size_t n = std::strlen(s);
  std::size_t done = 0;
  while (done < n) {
    const ssize_t w = ::write(STDERR_FILENO, s + done, n - done);
    if (w <= 0) return;
    done += static_cast<std::size_t>(w);
  }
}

std::atomic<DemandRecorder> g_recorder{nullptr};

void DefaultHandler(const char* expr, const char* what, const char* file, int line) {
  char line_text[16];
  int v = line < 0 ? 0 : line;
  int i = static_cast<int>(sizeof(line_text)) - 1;
  line_text[i] = '\0';
  do {
    line_text[--i] = static_cast<char>('0' + v % 10);
    v /= 10;
  } while (v > 0 && i > 0);
  WriteAll("aclm: ACLM_DEMAND failed: ");
  WriteAll(expr);
  WriteAll(" (");
  WriteAll(what);
  WriteAll(") at ");
  WriteAll(file);
  WriteAll(":");
  WriteAll(line_text + i);
  WriteAll("\n");
  const DemandRecorder recorder = g_recorder.exchange(nullptr);
  if (recorder != nullptr) recorder(expr, what);
}

std::atomic<SafeStopHandler> g_handler{&DefaultHandler};

}  // namespace

SafeStopHandler SetSafeStopHandler(SafeStopHandler handler) noexcept {
  return g_handler.exchange(handler != nullptr ? handler : &DefaultHandler);
}

DemandRecorder SetDemandRecorder(DemandRecorder recorder) noexcept { return g_recorder.exchange(recorder); }

void DemandFailed(const char* expr, const char* what, const char* file, int line) noexcept {
  g_handler.load()(expr, what, file, line);
  std::abort();  // a handler must not return
}

}  // namespace aclm::base
