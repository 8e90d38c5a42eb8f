#include "core/binary_io.h"

#include "core/atomic_file.h"
#include "core/rng.h"

namespace afb {

uint64_t Checksum64(const void* data, size_t size) {
  const auto* p = static_cast<const unsigned char*>(data);
  uint64_t h = 0x243f6a8885a308d3ULL ^ size;
  size_t i = 0;
  for (; i + 8 <= size; i += 8) {
    uint64_t w;
    std::memcpy(&w, p + i, 8);
    h = Mix64(h ^ w);
  }
  uint64_t tail = 0;
  for (size_t k = 0; i < size; ++i, ++k) tail |= static_cast<uint64_t>(p[i]) << (8 * k);
  return Mix64(h ^ tail);
}

namespace {
constexpr size_t kHeader = 8 + sizeof(uint32_t) + sizeof(uint64_t);
}

void SaveBinaryFile(const std::string& path, std::string_view magic, uint32_t version,
                    const std::string& payload) {
  AFB_CHECK_EQ(magic.size(), size_t{8}, "magic must be 8 bytes");
  BinaryWriter w;
  w.PutBytes(magic.data(), 8);
  w.Put<uint32_t>(version);
  w.Put<uint64_t>(payload.size());
  w.PutBytes(payload.data(), payload.size());
  w.Put<uint64_t>(Checksum64(payload.data(), payload.size()));
  WriteFileAtomic(path, w.bytes());
}

std::string LoadBinaryFile(const std::string& path, std::string_view magic, uint32_t version,
                           std::string_view kind) {
  const std::string data = ReadFile(path);
  if (data.size() < kHeader + sizeof(uint64_t))
    Fail("{}: not a valid {} file (only {} bytes)", path, kind, data.size());
  if (std::string_view(data.data(), 8) != magic)
    Fail("{}: not a {} file (magic '{}', expected '{}')", path, kind,
         std::string_view(data.data(), 8), magic);
  uint32_t file_version;
  uint64_t size;
  std::memcpy(&file_version, data.data() + 8, sizeof(file_version));
  std::memcpy(&size, data.data() + 12, sizeof(size));
  if (file_version != version)
    Fail(
        "{}: {} format version {} is not supported (this afbench reads version {}); "
        "regenerate the file with this version",
        path, kind, file_version, version);
  if (data.size() != kHeader + size + sizeof(uint64_t))
    Fail("{}: truncated {} file ({} bytes, header promises {})", path, kind, data.size(),
         kHeader + size + sizeof(uint64_t));
  uint64_t stored;
  std::memcpy(&stored, data.data() + kHeader + size, sizeof(stored));
  if (stored != Checksum64(data.data() + kHeader, size))
    Fail("{}: corrupted {} file (checksum mismatch)", path, kind);
  return data.substr(kHeader, size);
}

}  // namespace afb
