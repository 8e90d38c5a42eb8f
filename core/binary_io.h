// Binary files with a magic number, a format version and a checksum.
//
// Layout: magic (8 bytes) | version (u32) | payload size (u64) | payload | checksum (u64).
// Load() rejects a wrong magic, a version mismatch, a truncated file and a checksum mismatch,
// each with one line naming the file. Used for weights, checkpoints and planner caches.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "core/error.h"

namespace afb {

// 64-bit checksum of a byte range (word-wise multiply-mix; not cryptographic).
uint64_t Checksum64(const void* data, size_t size);

class BinaryWriter {
 public:
  template <typename T>
  void Put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    PutBytes(&v, sizeof(T));
  }
  template <typename T>
  void PutArray(const T* v, size_t n) {
    static_assert(std::is_trivially_copyable_v<T>);
    Put<uint64_t>(n);
    PutBytes(v, n * sizeof(T));
  }
  template <typename T>
  void PutVector(const std::vector<T>& v) {
    PutArray(v.data(), v.size());
  }
  void PutString(std::string_view s) { PutArray(s.data(), s.size()); }
  void PutBytes(const void* p, size_t n) {
    const size_t at = buf_.size();
    buf_.resize(at + n);
    if (n) std::memcpy(buf_.data() + at, p, n);
  }
  const std::string& bytes() const { return buf_; }

 private:
  std::string buf_;
};

class BinaryReader {
 public:
  // `what` names the source in error messages (usually the file path).
  BinaryReader(std::string_view data, std::string what) : data_(data), what_(std::move(what)) {}

  template <typename T>
  T Get() {
    static_assert(std::is_trivially_copyable_v<T>);
    T v;
    GetBytes(&v, sizeof(T));
    return v;
  }
  // Reads an array written by PutArray into out (resized); checks the count against max_count.
  template <typename T>
  void GetVector(std::vector<T>* out, uint64_t max_count = UINT64_MAX) {
    const uint64_t n = Get<uint64_t>();
    if (n > max_count || n > Remaining() / sizeof(T))
      Fail("{}: corrupt file: array of {} elements does not fit ({} bytes left)", what_, n,
           Remaining());
    out->resize(n);
    GetBytes(out->data(), n * sizeof(T));
  }
  // Reads an array of exactly `n` elements into dst.
  template <typename T>
  void GetArrayExact(T* dst, uint64_t n) {
    const uint64_t stored = Get<uint64_t>();
    if (stored != n) Fail("{}: expected an array of {} elements, file has {}", what_, n, stored);
    GetBytes(dst, n * sizeof(T));
  }
  std::string GetString() {
    std::vector<char> v;
    GetVector(&v);
    return std::string(v.begin(), v.end());
  }
  void GetBytes(void* p, size_t n) {
    if (n > Remaining())
      Fail("{}: truncated or corrupt: needed {} more bytes, {} left", what_, n, Remaining());
    if (n) std::memcpy(p, data_.data() + pos_, n);
    pos_ += n;
  }
  size_t Remaining() const { return data_.size() - pos_; }
  const std::string& what() const { return what_; }

 private:
  std::string_view data_;
  size_t pos_ = 0;
  std::string what_;
};

// Writes magic|version|size|payload|checksum atomically to path. magic must be 8 characters.
void SaveBinaryFile(const std::string& path, std::string_view magic, uint32_t version,
                    const std::string& payload);

// Reads and verifies a file written by SaveBinaryFile; returns the payload.
// `kind` names the file type for messages ("checkpoint", "policy weights").
std::string LoadBinaryFile(const std::string& path, std::string_view magic, uint32_t version,
                           std::string_view kind);

}  // namespace afb
