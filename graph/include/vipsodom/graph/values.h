// Values: the current estimate of every variable, one stable double block per key.
// Ceres keeps raw pointers into these blocks, so a block never moves while its key
// exists (insert/erase of other keys does not invalidate it); copying a Values makes
// new blocks.
#pragma once

#include <Eigen/Core>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "vipsodom/graph/key.h"
#include "vipsodom/graph/variable_types.h"

namespace vipsodom {

// Thrown on access to a missing key or with the wrong type; the message names the key.
class ValuesError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Values {
 public:
  Values() = default;
  Values(const Values& other);
  Values& operator=(const Values& other);
  Values(Values&&) noexcept = default;
  Values& operator=(Values&&) noexcept = default;

  // Inserts a new variable; throws ValuesError if the key exists.
  void insert(Key key, const std::string& type_name, const double* data);
  template <class T>
  void insert(Key key, const T& value) {
    std::vector<double> block(
        VariableTypeRegistry::global().get(VariableTraits<T>::kName).ambient_size);
    VariableTraits<T>::toBlock(value, block.data());
    insert(key, VariableTraits<T>::kName, block.data());
  }
  // Overwrites an existing variable of the same type (the block stays in place).
  template <class T>
  void update(Key key, const T& value) {
    VariableTraits<T>::toBlock(value, mutableData(key, VariableTraits<T>::kName));
  }
  void update(Key key, const double* data);
  // Inserts or updates.
  template <class T>
  void set(Key key, const T& value) {
    if (exists(key)) {
      update(key, value);
    } else {
      insert(key, value);
    }
  }

  template <class T>
  T at(Key key) const {
    return VariableTraits<T>::fromBlock(data(key, VariableTraits<T>::kName));
  }

  void erase(Key key);  // throws ValuesError if missing
  bool exists(Key key) const { return entries_.count(key) > 0; }
  std::size_t size() const { return entries_.size(); }
  bool empty() const { return entries_.empty(); }
  std::vector<Key> keys() const;

  const VariableType& type(Key key) const;
  // Raw block access; the typed overloads also check the variable's type.
  double* mutableData(Key key);
  double* mutableData(Key key, const std::string& expected_type);
  const double* data(Key key) const;
  const double* data(Key key, const std::string& expected_type) const;

  // x ⊞ delta for one key (in place) and y ⊟ x (this = x) through the type's manifold.
  void retract(Key key, const Eigen::VectorXd& delta);
  Eigen::VectorXd localCoordinates(Key key, const Values& other) const;
  // Copies the listed keys' values from `other` into this (same types required).
  void updateFrom(const Values& other, const std::vector<Key>& keys);

 private:
  struct Entry {
    const VariableType* type = nullptr;
    std::unique_ptr<double[]> block;
  };
  const Entry& entry(Key key) const;
  std::map<Key, Entry> entries_;
};

}  // namespace vipsodom
