// Per-frame cost of slot association (SORT and hard match) with ~20 tracked slots.
#include <benchmark/benchmark.h>

#include <random>

#include "vipsodom/perception/hungarian.h"
#include "vipsodom/perception/polygon_iou.h"
#include "vipsodom/perception/slot_tracker.h"

namespace {

using vipsodom::perception::MetricSlot;

// Two facing rows of perpendicular slots (2.5 m × 5 m), `count` in total.
std::vector<MetricSlot> slotRows(int count) {
  std::vector<MetricSlot> slots;
  for (int i = 0; i < count; ++i) {
    const double x = 2.5 * (i / 2);
    const double side = i % 2 == 0 ? -1.0 : 1.0;
    const double y = 2.5 * side;
    MetricSlot s;
    s.corners = {Eigen::Vector2d(x, y), Eigen::Vector2d(x + 2.5, y),
                 Eigen::Vector2d(x + 2.5, y + 5.0 * side), Eigen::Vector2d(x, y + 5.0 * side)};
    slots.push_back(s);
  }
  return slots;
}

std::vector<std::vector<MetricSlot>> noisyFrames(const std::vector<MetricSlot>& slots, int n) {
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.05);
  std::vector<std::vector<MetricSlot>> frames(n, slots);
  for (auto& frame : frames) {
    for (auto& s : frame) {
      for (auto& c : s.corners) c += Eigen::Vector2d(noise(rng), noise(rng));
    }
  }
  return frames;
}

void associationBenchmark(benchmark::State& state,
                          vipsodom::perception::SlotAssociation association) {
  const int num_slots = static_cast<int>(state.range(0));
  const auto frames = noisyFrames(slotRows(num_slots), 64);
  vipsodom::perception::SlotTrackerOptions options;
  options.association = association;
  auto tracker = vipsodom::perception::makeSlotAssociator(options);
  double t = 0.0;
  for (int i = 0; i < 5; ++i, t += 0.1) tracker->associate(frames[i], t);  // confirm tracks
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(tracker->associate(frames[i++ % frames.size()], t));
    t += 0.1;
  }
  state.counters["tracks"] = static_cast<double>(tracker->activeTracks().size());
}

void BM_SlotAssociationSort(benchmark::State& state) {
  associationBenchmark(state, vipsodom::perception::SlotAssociation::kSort);
}
void BM_SlotAssociationHardMatch(benchmark::State& state) {
  associationBenchmark(state, vipsodom::perception::SlotAssociation::kHardMatch);
}
BENCHMARK(BM_SlotAssociationSort)->Arg(10)->Arg(20)->Arg(40)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_SlotAssociationHardMatch)->Arg(20)->Unit(benchmark::kMicrosecond);

void BM_SlotPolygonIoU(benchmark::State& state) {
  const auto slots = slotRows(2);
  MetricSlot moved = slots[0];
  for (auto& c : moved.corners) c += Eigen::Vector2d(0.3, 0.1);
  for (auto _ : state) benchmark::DoNotOptimize(vipsodom::perception::slotIoU(slots[0], moved));
}
BENCHMARK(BM_SlotPolygonIoU);

void BM_HungarianSquare(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> value(0.0, 1.0);
  Eigen::MatrixXd cost(n, n);
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) cost(r, c) = value(rng);
  }
  for (auto _ : state) benchmark::DoNotOptimize(vipsodom::perception::solveAssignment(cost));
}
BENCHMARK(BM_HungarianSquare)->Arg(20)->Arg(100)->Unit(benchmark::kMicrosecond);

}  // namespace
