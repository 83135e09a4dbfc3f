// The team bus in shared memory (runtime/team_bus.h).
#include "aclm/firmware/runtime/team_bus.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstring>
#include <new>

namespace aclm::firmware {

const char* ToString(RuntimeRole r) noexcept {
  switch (r) {
    case RuntimeRole::kTeam: return "team";
    case RuntimeRole::kSim: return "sim";
    case RuntimeRole::kCoordinator: return "coordinator";
    case RuntimeRole::kRobot: return "robot";
  }
  return "?";
}

namespace {
std::string ShmName(const std::string& name) { return name.empty() || name[0] == '/' ? name : "/" + name; }
bool ValidName(const std::string& name) {
  if (name.empty() || name.size() > 200) return false;
  for (const char c : name) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.')) return false;
  }
  return true;
}
}  // namespace

std::unique_ptr<TeamBusMapping> TeamBusMapping::Create(const std::string& name, int robots, int parts,
                                                       std::string* error) {
  if (!ValidName(name)) {
    *error = "team bus name '" + name + "' must be 1-200 characters of letters, digits, '-', '_' and '.'";
    return nullptr;
  }
  if (robots < 1 || robots > hal::kMaxRobots) {
    *error = "team bus: " + std::to_string(robots) + " robots (1-" + std::to_string(hal::kMaxRobots) + ")";
    return nullptr;
  }
  const std::string shm = ShmName(name);
  const int fd = ::shm_open(shm.c_str(), O_RDWR | O_CREAT | O_EXCL, 0600);
  if (fd < 0) {
    *error = "team bus /dev/shm" + shm + " cannot be created: " + std::strerror(errno) +
             (errno == EEXIST ? " (another team runs under this name, or a killed one left it: remove it)" : "");
    return nullptr;
  }
  void* p = MAP_FAILED;
  if (::ftruncate(fd, static_cast<off_t>(sizeof(TeamBus))) == 0) {
    p = ::mmap(nullptr, sizeof(TeamBus), PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  }
  const int err = errno;
  ::close(fd);
  if (p == MAP_FAILED) {
    ::shm_unlink(shm.c_str());
    *error = "team bus /dev/shm" + shm + ": " + std::strerror(err);
    return nullptr;
  }
  std::unique_ptr<TeamBusMapping> m(new TeamBusMapping());
  m->name_ = name;
  m->owner_ = true;
  m->bus_ = new (p) TeamBus();
  m->bus_->robots = robots;
  m->bus_->ready.Reset(static_cast<std::uint32_t>(parts));
  m->bus_->can.Reset(robots);
  return m;
}

std::unique_ptr<TeamBusMapping> TeamBusMapping::Open(const std::string& name, int robots, std::uint64_t options_hash,
                                                     RuntimeRole part, int robot, std::string* error) {
  if (!ValidName(name)) {
    *error = "team bus name '" + name + "' must be 1-200 characters of letters, digits, '-', '_' and '.'";
    return nullptr;
  }
  const std::string shm = ShmName(name);
  const int fd = ::shm_open(shm.c_str(), O_RDWR, 0);
  if (fd < 0) {
    *error = "team bus /dev/shm" + shm + " cannot be opened: " + std::strerror(errno) +
             (errno == ENOENT ? " (start the team with aclm launch, which creates it)" : "");
    return nullptr;
  }
  struct stat st {};
  void* p = MAP_FAILED;
  if (::fstat(fd, &st) == 0 && static_cast<std::size_t>(st.st_size) == sizeof(TeamBus)) {
    p = ::mmap(nullptr, sizeof(TeamBus), PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  }
  ::close(fd);
  if (p == MAP_FAILED) {
    *error = "team bus /dev/shm" + shm + " is " + std::to_string(st.st_size) + " bytes, this build's bus " +
             std::to_string(sizeof(TeamBus)) + ": a bus of another build of aclm";
    return nullptr;
  }
  auto* bus = static_cast<TeamBus*>(p);
  std::string why;
  if (bus->magic != kTeamBusMagic) {
    why = "it is not a team bus";
  } else if (bus->size != sizeof(TeamBus)) {
    why = "it is a bus of another build of aclm";
  } else if (bus->robots != robots) {
    why = "its team has " + std::to_string(bus->robots) + " robots, this scenario " + std::to_string(robots);
  } else {
    std::uint64_t expected = 0;
    if (!bus->options_hash.compare_exchange_strong(expected, options_hash, std::memory_order_acq_rel) &&
        expected != options_hash) {
      why = "its other parts run with other options (scenario, seed, duration, noise, ...): every part must run the same";
    }
  }
  const std::uint32_t bit = PartBit(part, robot);
  const std::string who = part == RuntimeRole::kRobot ? "robot " + std::to_string(robot) : ToString(part);
  if (why.empty() && bit == 0) why = "the whole team in one process has no place on a bus";
  if (why.empty() && bus->ready.remaining() == 0) why = "its team is formed and running: no part can join it now";
  if (why.empty() && (bus->parts_joined.fetch_or(bit, std::memory_order_acq_rel) & bit) != 0) {
    why = "the " + who + " part is already running on it";
  }
  if (!why.empty()) {
    ::munmap(p, sizeof(TeamBus));
    *error = "team bus /dev/shm" + shm + " refused: " + why;
    return nullptr;
  }
  std::unique_ptr<TeamBusMapping> m(new TeamBusMapping());
  m->name_ = name;
  m->bus_ = bus;
  return m;
}

TeamBusMapping::~TeamBusMapping() {
  if (bus_ != nullptr) {
    if (owner_) bus_->~TeamBus();
    ::munmap(bus_, sizeof(TeamBus));
  }
  if (owner_) ::shm_unlink(ShmName(name_).c_str());
}

}  // namespace aclm::firmware
