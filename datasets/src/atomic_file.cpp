#include "vipsodom/datasets/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <sstream>
#include <stdexcept>

namespace vipsodom::datasets {
namespace fs = std::filesystem;

namespace {

constexpr const char* kTemporaryMarker = ".tmp.";

std::runtime_error osError(const fs::path& path, const std::string& what) {
  return std::runtime_error(path.string() + ": " + what + ": " + std::strerror(errno));
}

// Owns a file descriptor; closing is explicit where its result matters.
class FileDescriptor {
 public:
  explicit FileDescriptor(int fd) : fd_(fd) {}
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;
  ~FileDescriptor() {
    if (fd_ >= 0) ::close(fd_);
  }
  int get() const { return fd_; }
  int release() {
    const int fd = fd_;
    fd_ = -1;
    return fd;
  }

 private:
  int fd_;
};

void writeAll(int fd, const std::string& content, const fs::path& temporary) {
  const char* data = content.data();
  std::size_t remaining = content.size();
  while (remaining > 0) {
    const ssize_t written = ::write(fd, data, remaining);
    if (written < 0) {
      if (errno == EINTR) continue;
      throw osError(temporary, "write failed");
    }
    data += written;
    remaining -= static_cast<std::size_t>(written);
  }
}

// Makes the rename durable; failure here is not fatal for correctness of the content.
void syncDirectory(const fs::path& directory) {
  const int fd = ::open(directory.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

}  // namespace

void writeFileAtomically(const fs::path& path, const std::string& content) {
  const fs::path directory = path.has_parent_path() ? path.parent_path() : fs::path(".");
  if (!fs::is_directory(directory)) {
    throw std::runtime_error(path.string() + ": directory '" + directory.string() +
                             "' does not exist");
  }
  // pid + per-process counter: concurrent writers (processes or threads) never share a file.
  static std::atomic<unsigned> counter{0};
  const fs::path temporary =
      directory / ("." + path.filename().string() + kTemporaryMarker + std::to_string(::getpid()) +
                   "." + std::to_string(counter++));
  FileDescriptor fd(::open(temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644));
  if (fd.get() < 0) throw osError(temporary, "cannot create temporary file");
  try {
    writeAll(fd.get(), content, temporary);
    if (::fsync(fd.get()) != 0) throw osError(temporary, "fsync failed");
    if (::close(fd.release()) != 0) throw osError(temporary, "close failed");
    if (::rename(temporary.c_str(), path.c_str()) != 0) {
      throw osError(path, "cannot replace with the written file");
    }
  } catch (...) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    throw;
  }
  syncDirectory(directory);
}

void writeFileAtomically(const fs::path& path, const std::function<void(std::ostream&)>& produce) {
  // Produce everything in memory first: an exception in `produce` then touches no file at all.
  std::ostringstream buffer;
  produce(buffer);
  writeFileAtomically(path, buffer.str());
}

bool isAtomicWriteTemporary(const fs::path& path) {
  const std::string name = path.filename().string();
  return name.size() > 1 && name[0] == '.' && name.find(kTemporaryMarker) != std::string::npos;
}

}  // namespace vipsodom::datasets
