#pragma once
// Reading a black-box dump back (runtime/black_box.h writes it; docs/reliability.md has the
// format): the header checked field by field, every ring's complete slots ordered by record
// number and cut to the last 10 s; a printed summary (`aclm blackbox FILE`) and CSV files for
// the plot script. Not RT: allocates and uses stdio.

#include <cstdio>
#include <string>
#include <vector>

#include "aclm/firmware/runtime/black_box.h"

namespace aclm::firmware {

struct BlackBoxContents {
  BlackBoxHeader header{};
  std::vector<std::vector<WbcRecord>> wbc;  // per robot, oldest first, the last window
  std::vector<MpcRecord> mpc;               // oldest first, the last window
  std::int64_t torn = 0;                    // slots dropped: overwritten while they were copied
};

// False with `error` naming the file and the field that is wrong.
bool ReadBlackBox(const std::string& path, BlackBoxContents* out, std::string* error);

// The summary `aclm blackbox` prints: why and when, per robot the cycles, the mode changes and
// every fault kind (how often, first and last time), per MPC the solves and their outcomes.
void PrintBlackBoxSummary(const BlackBoxContents& c, std::FILE* out);

// <prefix>.wbc.csv (one row per robot cycle) and <prefix>.mpc.csv (one row per solve).
bool WriteBlackBoxCsv(const BlackBoxContents& c, const std::string& prefix, std::string* error);

}  // namespace aclm::firmware
