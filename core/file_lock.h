// An exclusive lock on a file (flock) for the life of the object. The kernel releases it when
// the process ends, however it ends, so a lock is never left stale. The holder writes its pid
// into the file, so that the process that finds it taken can say who holds it.
#pragma once

#include <string>

namespace afb {

class FileLock {
 public:
  enum class Mode {
    kTry,   // do not wait: held() is false when another process holds it
    kWait,  // block until the other process lets it go
  };
  // Locks `path`, made (with its folder) if missing. A file that cannot be opened is afb::Error.
  FileLock(const std::string& path, Mode mode);
  ~FileLock();
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;
  FileLock(FileLock&& other) noexcept;
  FileLock& operator=(FileLock&& other) noexcept;

  bool held() const { return fd_ >= 0; }
  // When not held: the pid the holder wrote ("?" when it wrote none).
  const std::string& holder() const { return holder_; }

 private:
  int fd_ = -1;
  std::string holder_;
};

}  // namespace afb
