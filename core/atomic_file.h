// Atomic file writes: write <name>.tmp.<pid> beside the target, fsync, rename, fsync the folder.
// A reader sees the old file or the new one, never a torn one, even after SIGKILL.
#pragma once

#include <string>
#include <string_view>

namespace afb {

// Writes `bytes` to `path` atomically, creating parent folders. Throws afb::Error on failure.
void WriteFileAtomic(const std::string& path, std::string_view bytes);

// Reads a whole file. Throws afb::Error naming the file when it cannot be read.
std::string ReadFile(const std::string& path);

// For writers that need a path of their own (HDF5): write to tmp_path(), then Commit().
// If Commit() is never called, the destructor removes the temporary file.
class AtomicPath {
 public:
  explicit AtomicPath(std::string path);
  ~AtomicPath();
  AtomicPath(const AtomicPath&) = delete;
  AtomicPath& operator=(const AtomicPath&) = delete;

  const std::string& tmp_path() const { return tmp_; }
  const std::string& path() const { return path_; }
  // fsyncs the temporary file, renames it over path(), fsyncs the folder.
  void Commit();

 private:
  std::string path_;
  std::string tmp_;
  bool committed_ = false;
};

// Creates a folder and its parents (no error if it exists).
void MakeDirs(const std::string& path);

}  // namespace afb
