#include "vipsodom/graph/factor_graph.h"

#include <stdexcept>

namespace vipsodom {

FactorHandle FactorGraph::add(std::shared_ptr<Factor> factor) {
  if (!factor) throw std::invalid_argument("FactorGraph::add: null factor");
  const FactorHandle handle = next_handle_++;
  for (Key key : factor->keys()) by_key_.emplace(key, handle);
  factors_.emplace(handle, std::move(factor));
  return handle;
}

bool FactorGraph::remove(FactorHandle handle) {
  const auto it = factors_.find(handle);
  if (it == factors_.end()) return false;
  for (Key key : it->second->keys()) {
    auto [begin, end] = by_key_.equal_range(key);
    for (auto k = begin; k != end; ++k) {
      if (k->second == handle) {
        by_key_.erase(k);
        break;
      }
    }
  }
  factors_.erase(it);
  return true;
}

const std::shared_ptr<Factor>& FactorGraph::at(FactorHandle handle) const {
  const auto it = factors_.find(handle);
  if (it == factors_.end()) {
    throw std::out_of_range("FactorGraph: no factor with handle " + std::to_string(handle));
  }
  return it->second;
}

void FactorGraph::clear() {
  factors_.clear();
  by_key_.clear();
}

std::vector<FactorHandle> FactorGraph::handles() const {
  std::vector<FactorHandle> out;
  out.reserve(factors_.size());
  for (const auto& [handle, factor] : factors_) out.push_back(handle);
  return out;
}

std::vector<FactorHandle> FactorGraph::factorsTouching(Key key) const {
  std::set<FactorHandle> unique;  // a factor may list a key twice
  auto [begin, end] = by_key_.equal_range(key);
  for (auto it = begin; it != end; ++it) unique.insert(it->second);
  return {unique.begin(), unique.end()};
}

std::vector<FactorHandle> FactorGraph::factorsOfKind(const std::string& kind) const {
  std::vector<FactorHandle> out;
  for (const auto& [handle, factor] : factors_) {
    if (factor->kind() == kind) out.push_back(handle);
  }
  return out;
}

std::set<Key> FactorGraph::keys() const {
  std::set<Key> out;
  for (const auto& [key, handle] : by_key_) out.insert(key);
  return out;
}

double FactorGraph::error(const Values& values) const {
  double total = 0.0;
  for (const auto& [handle, factor] : factors_) total += factor->error(values);
  return total;
}

std::map<std::string, double> FactorGraph::errorByKind(const Values& values) const {
  std::map<std::string, double> out;
  for (const auto& [handle, factor] : factors_) out[factor->kind()] += factor->error(values);
  return out;
}

}  // namespace vipsodom
