#include "vipsodom/experiments/results_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>
#include <stdexcept>
#include <thread>

namespace vipsodom::experiments {
namespace fs = std::filesystem;

namespace {

std::string readAll(int fd) {
  std::string text;
  char buffer[512];
  ::lseek(fd, 0, SEEK_SET);
  ssize_t n = 0;
  while ((n = ::read(fd, buffer, sizeof(buffer))) > 0) text.append(buffer, static_cast<size_t>(n));
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  return text;
}

std::string holderText() {
  char host[256] = "unknown-host";
  ::gethostname(host, sizeof(host) - 1);
  char started[64] = "";
  const std::time_t now = std::time(nullptr);
  std::strftime(started, sizeof(started), "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  return "pid " + std::to_string(::getpid()) + " on " + host + " since " + started;
}

}  // namespace

ResultsLock ResultsLock::acquire(const fs::path& folder, double wait_s) {
  fs::create_directories(folder);
  const fs::path file = folder / kResultsLockFile;
  const int fd = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error(file.string() + ": cannot open: " + std::strerror(errno));
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(std::max(0.0, wait_s));
  while (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    if (errno != EWOULDBLOCK && errno != EINTR) {
      const std::string why = std::strerror(errno);
      ::close(fd);
      throw std::runtime_error(file.string() + ": cannot lock: " + why);
    }
    if (std::chrono::steady_clock::now() >= deadline) {
      const std::string holder = readAll(fd);
      ::close(fd);
      throw std::runtime_error(folder.string() + " is in use by another sweep (" +
                               (holder.empty() ? std::string("holder unknown") : holder) +
                               "; lock file " + file.string() +
                               "); wait for it, or use --wait SECONDS");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  // Ours now. Text left in the file is from a holder that ended without unlocking cleanly.
  const std::string stale = readAll(fd);
  const std::string text = holderText() + "\n";
  if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, text.data(), text.size(), 0) < 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    throw std::runtime_error(file.string() + ": cannot write the holder: " + why);
  }
  return ResultsLock(fd, file, stale);
}

ResultsLock::ResultsLock(int fd, fs::path file, std::string stale_holder)
    : fd_(fd), file_(std::move(file)), stale_holder_(std::move(stale_holder)) {}

ResultsLock::ResultsLock(ResultsLock&& other) noexcept
    : fd_(other.fd_), file_(std::move(other.file_)), stale_holder_(std::move(other.stale_holder_)) {
  other.fd_ = -1;
}

ResultsLock::~ResultsLock() {
  if (fd_ < 0) return;
  // Empty the holder text before unlocking: a non-empty file found later means a holder died.
  [[maybe_unused]] const int truncated = ::ftruncate(fd_, 0);
  ::flock(fd_, LOCK_UN);
  ::close(fd_);
}

}  // namespace vipsodom::experiments
