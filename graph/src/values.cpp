#include "vipsodom/graph/values.h"

#include <algorithm>

namespace vipsodom {

Values::Values(const Values& other) { *this = other; }

Values& Values::operator=(const Values& other) {
  if (this == &other) return *this;
  entries_.clear();
  for (const auto& [key, e] : other.entries_) insert(key, e.type->name, e.block.get());
  return *this;
}

void Values::insert(Key key, const std::string& type_name, const double* data) {
  if (exists(key)) {
    throw ValuesError("Values::insert: key " + keyToString(key) + " already exists (type " +
                      entries_.at(key).type->name + ")");
  }
  const VariableType& type = VariableTypeRegistry::global().get(type_name);
  Entry e;
  e.type = &type;
  e.block.reset(new double[type.ambient_size]);
  std::copy(data, data + type.ambient_size, e.block.get());
  entries_.emplace(key, std::move(e));
}

void Values::update(Key key, const double* data) {
  const Entry& e = entry(key);
  std::copy(data, data + e.type->ambient_size, e.block.get());
}

void Values::erase(Key key) {
  if (entries_.erase(key) == 0) {
    throw ValuesError("Values::erase: no variable with key " + keyToString(key));
  }
}

std::vector<Key> Values::keys() const {
  std::vector<Key> out;
  out.reserve(entries_.size());
  for (const auto& [key, e] : entries_) out.push_back(key);
  return out;
}

const Values::Entry& Values::entry(Key key) const {
  const auto it = entries_.find(key);
  if (it == entries_.end()) {
    throw ValuesError("no variable with key " + keyToString(key) + " in Values (" +
                      std::to_string(entries_.size()) + " variables)");
  }
  return it->second;
}

const VariableType& Values::type(Key key) const { return *entry(key).type; }

double* Values::mutableData(Key key) { return entry(key).block.get(); }

double* Values::mutableData(Key key, const std::string& expected_type) {
  return const_cast<double*>(static_cast<const Values*>(this)->data(key, expected_type));
}

const double* Values::data(Key key) const { return entry(key).block.get(); }

const double* Values::data(Key key, const std::string& expected_type) const {
  const Entry& e = entry(key);
  if (e.type->name != expected_type) {
    throw ValuesError("variable " + keyToString(key) + " has type " + e.type->name +
                      ", accessed as " + expected_type);
  }
  return e.block.get();
}

void Values::retract(Key key, const Eigen::VectorXd& delta) {
  const Entry& e = entry(key);
  if (delta.size() != e.type->tangent_size) {
    throw ValuesError("retract of " + keyToString(key) + ": delta has size " +
                      std::to_string(delta.size()) + ", tangent size of " + e.type->name + " is " +
                      std::to_string(e.type->tangent_size));
  }
  const Eigen::VectorXd moved = e.type->plus(e.block.get(), delta);
  std::copy(moved.data(), moved.data() + moved.size(), e.block.get());
}

Eigen::VectorXd Values::localCoordinates(Key key, const Values& other) const {
  const Entry& e = entry(key);
  return e.type->minus(other.data(key, e.type->name), e.block.get());
}

void Values::updateFrom(const Values& other, const std::vector<Key>& keys) {
  for (Key key : keys) update(key, other.data(key, type(key).name));
}

}  // namespace vipsodom
