#include "vipsodom/perception/slot_json.h"

#include <boost/property_tree/json_parser.hpp>
#include <boost/property_tree/ptree.hpp>
#include <stdexcept>

namespace vipsodom::perception {
namespace {

namespace pt = boost::property_tree;

template <typename T>
T field(const pt::ptree& node, const std::string& key, const std::string& where) {
  const auto child = node.get_child_optional(key);
  if (!child) throw std::invalid_argument(where + ": missing field '" + key + "'");
  const auto value = child->get_value_optional<T>();
  if (!value) {
    throw std::invalid_argument(where + ": field '" + key + "' is not a number ('" + child->data() +
                                "')");
  }
  return *value;
}

const pt::ptree& childOf(const pt::ptree& node, const std::string& key, const std::string& where) {
  const auto child = node.get_child_optional(key);
  if (!child) throw std::invalid_argument(where + ": missing field '" + key + "'");
  return *child;
}

MetricSlot readSlot(const pt::ptree& slot_node, const std::string& where) {
  const pt::ptree& points = childOf(slot_node, "points", where);
  if (points.size() != 4) {
    throw std::invalid_argument(where + ": expected 4 points, found " +
                                std::to_string(points.size()));
  }
  std::array<Eigen::Vector2d, 4> p;
  std::array<bool, 4> visible{};
  std::array<double, 4> score{};
  int k = 0;
  for (const auto& entry : points) {
    const std::string at = where + " point " + std::to_string(k);
    p[k] =
        Eigen::Vector2d(field<double>(entry.second, "x", at), field<double>(entry.second, "y", at));
    visible[k] = field<int>(entry.second, "visibility", at) != 0;
    score[k] = field<double>(entry.second, "scores", at);
    ++k;
  }
  static constexpr int kFileIndex[4] = {0, 3, 2, 1};  // entrance p0, p3 first
  MetricSlot slot;
  for (int c = 0; c < 4; ++c) {
    slot.corners[c] = p[kFileIndex[c]];
    slot.corner_visible[c] = visible[kFileIndex[c]];
  }
  slot.confidence = 0.5 * (score[0] + score[3]);
  slot.occupancy = field<int>(slot_node, "parkability", where) != 0 ? SlotOccupancy::kVacant
                                                                    : SlotOccupancy::kOccupied;
  slot.type = SlotType::kPerpendicular;
  return slot;
}

}  // namespace

std::vector<SlotJsonFrame> readSlotJson(const std::string& path) {
  pt::ptree root;
  try {
    pt::read_json(path, root);
  } catch (const pt::json_parser_error& e) {
    throw std::runtime_error("cannot read slot json '" + path + "': " + e.message() + " (line " +
                             std::to_string(e.line()) + ")");
  }
  const pt::ptree& frames = childOf(root, "frame", path);
  std::vector<SlotJsonFrame> out;
  out.reserve(frames.size());
  int f = 0;
  for (const auto& frame_entry : frames) {
    const std::string where = path + ": frame " + std::to_string(f);
    SlotJsonFrame frame;
    frame.timestamp_us = field<std::int64_t>(frame_entry.second, "timestamp_us", where);
    frame.t_s = 1e-6 * static_cast<double>(frame.timestamp_us);
    if (!out.empty() && frame.timestamp_us < out.back().timestamp_us) {
      throw std::invalid_argument(where + ": timestamp_us decreases");
    }
    // "slots" is a list of lists of slots (in the recording always exactly one inner
    // list); all inner lists are flattened.
    int s = 0;
    for (const auto& group : childOf(frame_entry.second, "slots", where)) {
      for (const auto& slot_entry : group.second) {
        frame.slots_b.push_back(readSlot(slot_entry.second, where + " slot " + std::to_string(s)));
        ++s;
      }
    }
    out.push_back(std::move(frame));
    ++f;
  }
  return out;
}

}  // namespace vipsodom::perception
