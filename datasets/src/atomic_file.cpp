#include "vipsodom/datasets/atomic_file.h"

#include <fcntl.h>
#include <stdio.h>  // renameat2 (glibc >= 2.28)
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

std::atomic<unsigned>& temporaryCounter() {
  static std::atomic<unsigned> counter{0};
  return counter;
}

fs::path temporarySibling(const fs::path& path) {
  const fs::path directory = path.has_parent_path() ? path.parent_path() : fs::path(".");
  return directory / ("." + path.filename().string() + kTemporaryMarker +
                      std::to_string(::getpid()) + "." + std::to_string(temporaryCounter()++));
}

}  // namespace

void writeDirectoryAtomically(const fs::path& directory,
                              const std::function<void(const fs::path&)>& fill,
                              const std::vector<std::string>& carried_over) {
  const fs::path target = directory.filename().empty() ? directory.parent_path() : directory;
  const fs::path parent = target.has_parent_path() ? target.parent_path() : fs::path(".");
  fs::create_directories(parent);
  const fs::path staging = temporarySibling(target);
  std::error_code ignored;
  try {
    if (!fs::create_directory(staging)) throw osError(staging, "cannot create staging directory");
    fill(staging);
    if (fs::is_directory(target)) {
      for (const std::string& name : carried_over) {
        if (fs::exists(target / name) && !fs::exists(staging / name))
          fs::rename(target / name, staging / name);
      }
      if (::renameat2(AT_FDCWD, staging.c_str(), AT_FDCWD, target.c_str(), RENAME_EXCHANGE) != 0) {
        // No exchange on this file system: move the old folder aside, then the new one in
        // (a reader may find no folder for an instant, never a mixed one).
        const fs::path old = temporarySibling(target);
        if (::rename(target.c_str(), old.c_str()) != 0)
          throw osError(target, "cannot move the old directory aside");
        if (::rename(staging.c_str(), target.c_str()) != 0) {
          ::rename(old.c_str(), target.c_str());
          throw osError(target, "cannot move the new directory in");
        }
        fs::remove_all(old, ignored);
      } else {
        fs::remove_all(staging, ignored);  // now holds the old content
      }
    } else if (::rename(staging.c_str(), target.c_str()) != 0) {
      throw osError(target, "cannot move the new directory in");
    }
  } catch (...) {
    fs::remove_all(staging, ignored);
    throw;
  }
  syncDirectory(parent);
}

void writeFileAtomically(const fs::path& path, const std::string& content) {
  const fs::path directory = path.has_parent_path() ? path.parent_path() : fs::path(".");
  if (!fs::is_directory(directory)) {
    throw std::runtime_error(path.string() + ": directory '" + directory.string() +
                             "' does not exist");
  }
  // pid + per-process counter: concurrent writers (processes or threads) never share a file.
  const fs::path temporary = temporarySibling(path);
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
