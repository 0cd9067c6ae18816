// Keys name the variables of a factor graph. A Symbol packs a character (the variable's
// role) and an index into one 64-bit Key and prints as e.g. "x7", so that every error
// message and debug print speaks in keys a person can read.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace vipsodom {

using Key = std::uint64_t;

class Symbol {
 public:
  static constexpr int kIndexBits = 56;
  static constexpr std::uint64_t kMaxIndex = (std::uint64_t{1} << kIndexBits) - 1;

  // Throws std::invalid_argument if index does not fit in 56 bits.
  Symbol(char chr, std::uint64_t index);
  explicit Symbol(Key key);

  // Parses "x12"; throws std::invalid_argument naming the text on bad input.
  static Symbol parse(const std::string& text);

  char chr() const { return chr_; }
  std::uint64_t index() const { return index_; }
  Key key() const;
  operator Key() const { return key(); }  // NOLINT: implicit like GTSAM's Symbol
  std::string string() const;

 private:
  char chr_;
  std::uint64_t index_;
};

// Readable form of any key ("x7").
std::string keyToString(Key key);
std::string keysToString(const std::vector<Key>& keys);

// Shorthands of the VIPS state: pose, speed-and-biases, inverse depth, parking slot.
inline Key X(std::uint64_t i) { return Symbol('x', i).key(); }
inline Key V(std::uint64_t i) { return Symbol('v', i).key(); }
inline Key L(std::uint64_t j) { return Symbol('l', j).key(); }
inline Key S(std::uint64_t k) { return Symbol('s', k).key(); }

}  // namespace vipsodom
