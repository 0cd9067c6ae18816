#include "vipsodom/datasets/euroc.h"

#include <filesystem>

namespace vipsodom::datasets {

namespace fs = std::filesystem;

EurocSequence readEurocSequence(const std::string& path) {
  const fs::path input(path);
  fs::path root;
  for (const fs::path& candidate : {input / "mav0", input}) {
    if (fs::is_regular_file(candidate / "imu0" / "data.csv")) {
      root = candidate;
      break;
    }
  }
  if (root.empty()) {
    throw DatasetFormatError(path, 0, "not a EuRoC sequence: no imu0/data.csv here or under mav0/");
  }
  EurocSequence sequence;
  sequence.root = fs::absolute(root).string();
  sequence.imu = readEurocImu((root / "imu0" / "data.csv").string());
  for (const char* folder : {"state_groundtruth_estimate0", "gt0"}) {
    const fs::path file = root / folder / "data.csv";
    if (fs::is_regular_file(file)) {
      sequence.ground_truth = readEurocGroundTruth(file.string());
      break;
    }
  }
  for (int index = 0;; ++index) {
    const std::string name = "cam" + std::to_string(index);
    const fs::path index_file = root / name / "data.csv";
    if (!fs::is_regular_file(index_file)) break;
    EurocCamera camera;
    camera.name = name;
    camera.image_dir = fs::absolute(root / name / "data").string();
    camera.images = readEurocImageIndex(index_file.string());
    sequence.cameras.push_back(std::move(camera));
  }
  return sequence;
}

}  // namespace vipsodom::datasets
