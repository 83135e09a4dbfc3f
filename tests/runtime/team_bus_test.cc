// The team bus in shared memory (firmware/runtime/team_bus.h): who may open it, and that its
// futex words wake a waiter in another process.
#include "aclm/firmware/runtime/team_bus.h"
#include "aclm/firmware/plan/team_forming.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <string>

#include <gtest/gtest.h>

#include "aclm/firmware/runtime/lockstep.h"

namespace aclm::firmware {
namespace {

std::string Name(const char* what) { return std::string("aclm-test-bus-") + what + "-" + std::to_string(::getpid()); }

TEST(TeamBus, EachPartTakesItsPlaceOnceAndOtherOptionsAreRefused) {
  std::string error;
  const std::string name = Name("places");
  auto owner = TeamBusMapping::Create(name, 2, 4, &error);
  ASSERT_TRUE(owner) << error;
  const std::uint64_t h = TeamFileHash("scenario=a\n");
  auto sim = TeamBusMapping::Open(name, 2, h, RuntimeRole::kSim, -1, &error);
  ASSERT_TRUE(sim) << error;
  EXPECT_FALSE(TeamBusMapping::Open(name, 2, h, RuntimeRole::kSim, -1, &error));
  EXPECT_NE(error.find("the sim part is already running on it"), std::string::npos) << error;
  EXPECT_FALSE(TeamBusMapping::Open(name, 2, TeamFileHash("scenario=b\n"), RuntimeRole::kCoordinator, -1, &error));
  EXPECT_NE(error.find("other options"), std::string::npos) << error;
  EXPECT_FALSE(TeamBusMapping::Open(name, 3, h, RuntimeRole::kCoordinator, -1, &error));
  EXPECT_NE(error.find("its team has 2 robots, this scenario 3"), std::string::npos) << error;
  auto r0 = TeamBusMapping::Open(name, 2, h, RuntimeRole::kRobot, 0, &error);
  ASSERT_TRUE(r0) << error;
  auto r1 = TeamBusMapping::Open(name, 2, h, RuntimeRole::kRobot, 1, &error);
  ASSERT_TRUE(r1) << error;
  EXPECT_FALSE(TeamBusMapping::Open(name, 2, h, RuntimeRole::kRobot, 1, &error));
  EXPECT_NE(error.find("the robot 1 part is already running on it"), std::string::npos) << error;
  // The same memory in every mapping.
  r0->bus()->robot[0].mode.store(7);
  EXPECT_EQ(sim->bus()->robot[0].mode.load(), 7);
  EXPECT_EQ(owner->bus()->robots, 2);
}

TEST(TeamBus, AFormedTeamTakesNoPart) {
  std::string error;
  const std::string name = Name("formed");
  auto owner = TeamBusMapping::Create(name, 1, 3, &error);
  ASSERT_TRUE(owner) << error;
  const std::uint64_t h = TeamFileHash("x");
  auto sim = TeamBusMapping::Open(name, 1, h, RuntimeRole::kSim, -1, &error);
  ASSERT_TRUE(sim) << error;
  for (int k = 0; k < 3; ++k) owner->bus()->ready.Arrive();
  EXPECT_FALSE(TeamBusMapping::Open(name, 1, h, RuntimeRole::kRobot, 0, &error));
  EXPECT_NE(error.find("its team is formed and running"), std::string::npos) << error;
}

TEST(TeamBus, BadNamesMissingBusesAndStrangersAreRefusedWithTheReason) {
  std::string error;
  EXPECT_FALSE(TeamBusMapping::Create("a/b", 2, 4, &error));
  EXPECT_NE(error.find("team bus name 'a/b'"), std::string::npos) << error;
  EXPECT_FALSE(TeamBusMapping::Create(Name("size"), 0, 2, &error));
  EXPECT_NE(error.find("0 robots"), std::string::npos) << error;
  EXPECT_FALSE(TeamBusMapping::Open(Name("none"), 2, 1, RuntimeRole::kSim, -1, &error));
  EXPECT_NE(error.find("cannot be opened"), std::string::npos) << error;
  EXPECT_NE(error.find("aclm launch"), std::string::npos) << error;
  const std::string name = Name("twice");
  auto owner = TeamBusMapping::Create(name, 2, 4, &error);
  ASSERT_TRUE(owner) << error;
  EXPECT_FALSE(TeamBusMapping::Create(name, 2, 4, &error));
  EXPECT_NE(error.find("cannot be created"), std::string::npos) << error;
  // A shared-memory object of another size: not this build's bus.
  const std::string stranger = Name("stranger");
  const int fd = ::shm_open(("/" + stranger).c_str(), O_RDWR | O_CREAT | O_EXCL, 0600);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::ftruncate(fd, 4096), 0);
  ::close(fd);
  EXPECT_FALSE(TeamBusMapping::Open(stranger, 2, 1, RuntimeRole::kSim, -1, &error));
  EXPECT_NE(error.find("another build of aclm"), std::string::npos) << error;
  ::shm_unlink(("/" + stranger).c_str());
  // The creator removes the bus when it ends.
  owner.reset();
  EXPECT_FALSE(TeamBusMapping::Open(name, 2, 1, RuntimeRole::kSim, -1, &error));
}

// --hal can in lockstep: a robot counts once per period, whether it sent itself or the
// stepper counted it for a process that is gone; a robot that sent is not counted again, and
// the next period starts with every robot to count.
TEST(TeamBus, ACanRobotIsCountedOncePerPeriodWhoeverCountsIt) {
  std::string error;
  const std::string name = Name("can");
  auto owner = TeamBusMapping::Create(name, 3, 5, &error);
  ASSERT_TRUE(owner) << error;
  CanLockstepPorts& can = owner->bus()->can;
  EXPECT_EQ(can.sent.remaining(), 3u);
  EXPECT_EQ(can.started.remaining(), 3u);
  const std::uint32_t tick = owner->bus()->tick.generation();  // period 1 (generation 0)
  can.Sent(0, tick);
  can.Sent(0, tick);  // the stepper's count for a lost robot 0 after it sent: no second count
  EXPECT_EQ(can.sent.remaining(), 2u);
  can.Sent(2, tick);  // robot 2 is lost: the stepper counts it,
  can.Sent(2, tick);  // again on its next 20 ms slice
  EXPECT_EQ(can.sent.remaining(), 1u);
  can.Sent(1, tick);
  EXPECT_EQ(can.sent.remaining(), 0u);
  // The next period.
  can.sent.Reset(3);
  owner->bus()->tick.Signal();
  const std::uint32_t next = owner->bus()->tick.generation();
  ASSERT_NE(next, tick);
  can.Sent(2, next);
  can.Sent(0, next);
  can.Sent(1, next);
  EXPECT_EQ(can.sent.remaining(), 0u);
}

TEST(TeamBus, ItsFutexesWakeAWaiterInAnotherProcess) {
  std::string error;
  const std::string name = Name("futex");
  auto owner = TeamBusMapping::Create(name, 1, 2, &error);
  ASSERT_TRUE(owner) << error;
  TeamBus* bus = owner->bus();
  const std::uint32_t seen = bus->tick.generation();
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    // The child maps the bus itself, waits for the parent's tick and answers on `ready`.
    std::string e;
    auto mine = TeamBusMapping::Open(name, 1, 5, RuntimeRole::kRobot, 0, &e);
    if (!mine) ::_exit(2);
    const timespec dl = LockstepDeadline(10.0);
    if (mine->bus()->tick.WaitForChange(seen, &dl) != base::RtStatus::kOk) ::_exit(3);
    mine->bus()->ready.Arrive();
    ::_exit(0);
  }
  bus->tick.Signal();
  bus->ready.Arrive();
  const timespec dl = LockstepDeadline(10.0);
  EXPECT_EQ(bus->ready.Wait(&dl), base::RtStatus::kOk);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
}

}  // namespace
}  // namespace aclm::firmware
