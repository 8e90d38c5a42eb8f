#include "core/atomic_file.h"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "core/error.h"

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

// The pid in a name TmpName(path) gave, or -1 if `name` is not exactly "<path's name>.tmp.<pid>".
long TmpNamePid(const std::string& name, const std::string& target_name) {
  const std::string prefix = target_name + ".tmp.";
  if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) return -1;
  const std::string digits = name.substr(prefix.size());
  if (digits.size() > 9 || digits[0] == '0') return -1;  // pids are below 2^22 on Linux
  for (char c : digits)
    if (c < '0' || c > '9') return -1;
  return std::stol(digits);
}

// Removes the temporary files of earlier writers of `path` that died before renaming them (a
// crash, SIGKILL): names exactly TmpName(path) of a pid that is no process (kill(pid, 0) gives
// ESRCH). Anything else beside it is left alone, as are files of live or unknown writers.
void RemoveStaleTmpFiles(const std::string& path) {
  const std::filesystem::path target(path);
  const std::string target_name = target.filename().string();
  if (target_name.empty()) return;
  std::error_code ec;
  std::filesystem::directory_iterator it(ParentDir(path), ec);
  for (; !ec && it != std::filesystem::directory_iterator(); it.increment(ec)) {
    const long pid = TmpNamePid(it->path().filename().string(), target_name);
    if (pid <= 0 || pid == static_cast<long>(::getpid())) continue;
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;
    std::error_code ignored;
    if (it->is_regular_file(ignored)) std::filesystem::remove(it->path(), ignored);
  }
  // A folder we cannot list only means nothing is cleaned up; the write itself reports errors.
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
  RemoveStaleTmpFiles(path);
  const std::string tmp = TmpName(path);
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) Fail("cannot write {}: {}", tmp, std::strerror(errno));
  // Every write, the fsync and the close are checked: a full disk (ENOSPC, EFBIG) must fail the
  // write, not leave a short file to be renamed over the good one.
  const auto fail = [&](const char* what, int err) {
    if (fd >= 0) ::close(fd);
    ::unlink(tmp.c_str());
    Fail("cannot {} {}: {}", what, path, std::strerror(err));
  };
  size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail("write", errno);
    }
    if (n == 0) fail("write", EIO);  // no progress: never loop forever
    written += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) fail("finish writing", errno);
  const int rc = ::close(fd);
  fd = -1;
  if (rc != 0) fail("finish writing", errno);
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
  RemoveStaleTmpFiles(path_);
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
