#pragma once
// Reads a fuzz input as a script: bytes taken in order, 0 once the input is used up (so every
// input is a complete script). The harnesses only.
#include <cstddef>
#include <cstdint>

namespace aclm::fuzz {

class Bytes {
 public:
  Bytes(const std::uint8_t* p, std::size_t n) : p_(p), n_(n) {}
  bool empty() const { return i_ >= n_; }
  std::uint8_t U8() { return i_ < n_ ? p_[i_++] : 0; }
  std::uint16_t U16() { return static_cast<std::uint16_t>(U8() | (U8() << 8)); }
  double Unit() { return static_cast<double>(U8()) / 255.0; }               // 0 … 1
  double Signed(double scale) { return (2.0 * Unit() - 1.0) * scale; }      // −scale … scale

 private:
  const std::uint8_t* p_;
  std::size_t n_;
  std::size_t i_ = 0;
};

}  // namespace aclm::fuzz
