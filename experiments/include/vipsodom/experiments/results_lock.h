// An exclusive lock on a results folder, so that two sweeps never compute the same runs
// twice into one folder. The lock is an flock(2) on `<folder>/.vipsodom-sweep.lock`, which
// the kernel releases when the holder dies (a SIGKILLed sweep leaves no stuck lock); the
// file's text names the holder (pid, host, start time) for the message of the sweep refused.
// A lock file whose holder is gone is stale and simply taken over (reported).
#pragma once

#include <filesystem>
#include <string>

namespace vipsodom::experiments {

inline constexpr const char* kResultsLockFile = ".vipsodom-sweep.lock";

class ResultsLock {
 public:
  // Takes the lock on `folder` (created if needed). If another process holds it: waits up to
  // `wait_s` seconds (0 = not at all), then throws std::runtime_error naming the holder.
  static ResultsLock acquire(const std::filesystem::path& folder, double wait_s = 0.0);
  ResultsLock(ResultsLock&& other) noexcept;
  ResultsLock& operator=(ResultsLock&&) = delete;
  ResultsLock(const ResultsLock&) = delete;
  ~ResultsLock();

  // The text of a stale lock file this lock replaced ("" if none): who died holding it.
  const std::string& staleHolder() const { return stale_holder_; }

 private:
  ResultsLock(int fd, std::filesystem::path file, std::string stale_holder);
  int fd_ = -1;
  std::filesystem::path file_;
  std::string stale_holder_;
};

}  // namespace vipsodom::experiments
