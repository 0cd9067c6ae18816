#include "vipsodom/graph/key.h"

#include <cctype>
#include <stdexcept>

namespace vipsodom {

Symbol::Symbol(char chr, std::uint64_t index) : chr_(chr), index_(index) {
  if (index > kMaxIndex) {
    throw std::invalid_argument("Symbol index " + std::to_string(index) + " exceeds 2^56-1");
  }
}

Symbol::Symbol(Key key) : chr_(static_cast<char>(key >> kIndexBits)), index_(key & kMaxIndex) {}

Symbol Symbol::parse(const std::string& text) {
  if (text.size() < 2 || !std::isalpha(static_cast<unsigned char>(text[0]))) {
    throw std::invalid_argument("bad key '" + text + "': expected a letter and an index, e.g. x3");
  }
  for (std::size_t i = 1; i < text.size(); ++i) {
    if (!std::isdigit(static_cast<unsigned char>(text[i]))) {
      throw std::invalid_argument("bad key '" + text +
                                  "': expected a letter and an index, e.g. x3");
    }
  }
  return Symbol(text[0], std::stoull(text.substr(1)));
}

Key Symbol::key() const {
  return (static_cast<std::uint64_t>(static_cast<unsigned char>(chr_)) << kIndexBits) | index_;
}

std::string Symbol::string() const { return std::string(1, chr_) + std::to_string(index_); }

std::string keyToString(Key key) {
  const Symbol symbol(key);
  if (std::isprint(static_cast<unsigned char>(symbol.chr()))) return symbol.string();
  return std::to_string(key);
}

std::string keysToString(const std::vector<Key>& keys) {
  std::string out = "{";
  for (std::size_t i = 0; i < keys.size(); ++i) {
    if (i) out += ", ";
    out += keyToString(keys[i]);
  }
  return out + "}";
}

}  // namespace vipsodom
