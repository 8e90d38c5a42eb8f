#include "suite/core/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "suite/core/error.h"

namespace afb {
namespace {

std::string ParentDir(const std::string& path) {
  std::filesystem::path p(path);
  auto parent = p.parent_path();
  return parent.empty() ? std::string(".") : parent.string();
}

void FsyncPath(const std::string& path, bool directory) {
  int fd = ::open(path.c_str(), directory ? (O_RDONLY | O_DIRECTORY) : O_RDONLY);
  if (fd < 0) Fail("cannot open {} to sync it: {}", path, std::strerror(errno));
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (rc != 0) Fail("fsync failed for {}: {}", path, std::strerror(err));
}

std::string TmpName(const std::string& path) {
  return fmt::format("{}.tmp.{}", path, static_cast<long>(::getpid()));
}

}  // namespace

void MakeDirs(const std::string& path) {
  if (path.empty()) return;
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  if (ec) Fail("cannot create folder {}: {}", path, ec.message());
}

void WriteFileAtomic(const std::string& path, std::string_view bytes) {
  MakeDirs(ParentDir(path));
  const std::string tmp = TmpName(path);
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) Fail("cannot write {}: {}", tmp, std::strerror(errno));
  size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      Fail("cannot write {}: {}", tmp, std::strerror(err));
    }
    written += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    Fail("cannot finish writing {}: {}", tmp, std::strerror(err));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    Fail("cannot rename {} to {}: {}", tmp, path, std::strerror(err));
  }
  FsyncPath(ParentDir(path), /*directory=*/true);
}

std::string ReadFile(const std::string& path) {
  int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) Fail("cannot read {}: {}", path, std::strerror(errno));
  std::string out;
  char buf[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof(buf));
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      Fail("cannot read {}: {}", path, std::strerror(err));
    }
    if (n == 0) break;
    out.append(buf, static_cast<size_t>(n));
  }
  ::close(fd);
  return out;
}

AtomicPath::AtomicPath(std::string path) : path_(std::move(path)), tmp_(TmpName(path_)) {
  MakeDirs(ParentDir(path_));
}

AtomicPath::~AtomicPath() {
  if (!committed_) ::unlink(tmp_.c_str());
}

void AtomicPath::Commit() {
  FsyncPath(tmp_, /*directory=*/false);
  if (std::rename(tmp_.c_str(), path_.c_str()) != 0)
    Fail("cannot rename {} to {}: {}", tmp_, path_, std::strerror(errno));
  committed_ = true;
  FsyncPath(ParentDir(path_), /*directory=*/true);
}

}  // namespace afb
