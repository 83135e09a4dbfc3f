#include "hqp_json.h"

#include <limits>
#include <stdexcept>

namespace aclm::control::testing {

void ProblemFromJson(const nlohmann::json& j, HqpProblem* pb) {
  const int n = j.at("n").get<int>();
  pb->Reset(n);
  const double inf = std::numeric_limits<double>::infinity();
  for (const auto& lev : j.at("levels")) {
    if (!pb->BeginLevel()) throw std::runtime_error("too many levels");
    const auto& A = lev.at("A");
    const auto& b = lev.at("b");
    int r0 = pb->AddEqRows(static_cast<int>(A.size()));
    if (r0 < 0) throw std::runtime_error("too many equality rows");
    for (std::size_t i = 0; i < A.size(); ++i) {
      for (int c = 0; c < n; ++c) pb->A(r0 + static_cast<int>(i), c) = A[i][static_cast<std::size_t>(c)].get<double>();
      pb->b(r0 + static_cast<int>(i)) = b[i].get<double>();
    }
    const auto& C = lev.at("C");
    const auto& l = lev.at("l");
    const auto& u = lev.at("u");
    r0 = pb->AddIneqRows(static_cast<int>(C.size()));
    if (r0 < 0) throw std::runtime_error("too many inequality rows");
    for (std::size_t i = 0; i < C.size(); ++i) {
      for (int c = 0; c < n; ++c) pb->C(r0 + static_cast<int>(i), c) = C[i][static_cast<std::size_t>(c)].get<double>();
      pb->l(r0 + static_cast<int>(i)) = l[i].is_null() ? -inf : l[i].get<double>();
      pb->u(r0 + static_cast<int>(i)) = u[i].is_null() ? inf : u[i].get<double>();
    }
  }
}

}  // namespace aclm::control::testing
