// FactorGraph: an ordered container of factors, addressed by stable handles, indexed by key
// and by kind.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "vipsodom/graph/factor.h"

namespace vipsodom {

using FactorHandle = std::uint64_t;  // never reused within one graph

class FactorGraph {
 public:
  FactorHandle add(std::shared_ptr<Factor> factor);
  // Returns false if the handle is not (or no longer) in the graph.
  bool remove(FactorHandle handle);
  bool contains(FactorHandle handle) const { return factors_.count(handle) > 0; }
  // Throws std::out_of_range for an unknown handle.
  const std::shared_ptr<Factor>& at(FactorHandle handle) const;

  std::size_t size() const { return factors_.size(); }
  bool empty() const { return factors_.empty(); }
  void clear();
  // Handles in insertion order.
  std::vector<FactorHandle> handles() const;
  std::vector<FactorHandle> factorsTouching(Key key) const;
  std::vector<FactorHandle> factorsOfKind(const std::string& kind) const;
  // Every key used by some factor.
  std::set<Key> keys() const;

  // Σ ½ρ(‖W r‖²) over all factors; and the same per kind.
  double error(const Values& values) const;
  std::map<std::string, double> errorByKind(const Values& values) const;

  const std::map<FactorHandle, std::shared_ptr<Factor>>& factors() const { return factors_; }

 private:
  FactorHandle next_handle_ = 0;
  std::map<FactorHandle, std::shared_ptr<Factor>> factors_;
  std::multimap<Key, FactorHandle> by_key_;
};

}  // namespace vipsodom
