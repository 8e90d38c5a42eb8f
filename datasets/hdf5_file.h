// HDF5 access for datasets: a small RAII layer over the HDF5 C API that reports HDF5's real cause.
//
// Every failing call throws afb::Error "<file>: <what was tried>: <HDF5's own message>", e.g.
// "x.hdf5: cannot read 'observations': data error detected by Fletcher32 checksum". The cause
// comes from HDF5's error stack, captured by an H5Eset_auto2 callback that is installed once per
// thread (this HDF5 build keeps error state per thread): do all HDF5 I/O on one thread.
//
// Written arrays are chunked, byte-shuffled, gzip-compressed and Fletcher32-checksummed, so a
// damaged chunk fails loudly at read time instead of returning wrong numbers. Booleans are
// written as h5py writes numpy bool: an HDF5 enum over int8 with FALSE=0, TRUE=1.
//
// A file's declared shapes and dtypes are not trusted: every read first checks (CheckSize) that
// the dataset's raw bytes fit in the file (or, for a compressed dataset, in what its stored
// chunks can expand to) and stay under kMaxDatasetBytes, so a damaged or hostile header gives
// one line "<file>: 'observations' declares 400000000 x 29 float32 (46.4 GB) but the file holds
// 2.5 KB" instead of a multi-gigabyte allocation.
#pragma once

#include <hdf5.h>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace afb::data {

// The most afbench reads of one dataset (stored or in memory): 8 GiB, far above any D4RL
// array (the largest are a few hundred MB).
inline constexpr int64_t kMaxDatasetBytes = int64_t{8} << 30;
// How far a compressed dataset may expand beyond its stored chunks. Deflate cannot exceed about
// 1032x; this leaves room for other filters while still bounding a forged shape.
inline constexpr int64_t kMaxCompressionRatio = 4096;

// What kind of elements a stored dataset holds.
enum class H5Kind { kFloat, kInteger, kBool, kEnum, kString, kOther };

struct H5DatasetInfo {
  std::string key;             // "infos/qpos"
  std::vector<int64_t> shape;  // {} for a scalar
  std::string dtype;           // "float32", "float64", "bool", "int64", "uint8", "string", ...
  H5Kind kind = H5Kind::kOther;
  bool chunked = false;
  bool gzip = false;
  bool fletcher32 = false;
  int64_t element_bytes = 0;  // size of one stored element (H5Tget_size of the file type)
  int64_t storage_bytes = 0;  // bytes allocated in the file (H5Dget_storage_size)
  bool compressed = false;    // a filter that can shrink data (anything but shuffle, Fletcher32)
  bool external = false;      // raw data outside this file (external or virtual storage)

  // Product of the shape, saturating at INT64_MAX (a forged shape cannot overflow it).
  int64_t num_elements() const;
  // num_elements() * element_bytes, saturating.
  int64_t num_bytes() const;
};

// An owned HDF5 identifier, closed with the matching H5?close on destruction.
class H5Id {
 public:
  using Closer = herr_t (*)(hid_t);
  H5Id() = default;
  H5Id(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  H5Id(H5Id&& other) noexcept;
  H5Id& operator=(H5Id&& other) noexcept;
  H5Id(const H5Id&) = delete;
  H5Id& operator=(const H5Id&) = delete;
  ~H5Id() { Reset(); }

  hid_t get() const { return id_; }
  // Gives up ownership without closing.
  hid_t Release() { return std::exchange(id_, H5I_INVALID_HID); }
  void Reset();

 private:
  hid_t id_ = H5I_INVALID_HID;
  Closer closer_ = nullptr;
};

class Hdf5File {
 public:
  // Opens an existing file read-only. Throws "<path>: cannot open HDF5 file: <cause>".
  static Hdf5File OpenRead(const std::string& path);
  // Creates (truncates) a file for writing.
  static Hdf5File Create(const std::string& path);

  Hdf5File(Hdf5File&&) noexcept = default;
  Hdf5File& operator=(Hdf5File&&) noexcept = default;
  ~Hdf5File() = default;

  const std::string& path() const { return path_; }

  // True if a dataset or group exists at `key` ("infos/qpos"; "" is the root group).
  bool Has(const std::string& key) const;
  bool HasDataset(const std::string& key) const;
  // Shape, dtype and storage of a dataset.
  H5DatasetInfo Describe(const std::string& key) const;
  // Keys of every dataset below `group` (recursive, "a/b" paths, sorted), relative to the root.
  std::vector<std::string> ListDatasets(const std::string& group = "") const;
  // Throws "<path>: '<key>' declares <shape> <dtype> (<size>) but ..." unless the declared
  // shape fits in the file (raw bytes <= file size; compressed: <= stored chunks x
  // kMaxCompressionRatio) and in kMaxDatasetBytes, counting memory_element_bytes per element if
  // the reader converts to a wider type. Call it before allocating for a dataset; every
  // Read* below does.
  void CheckSize(const H5DatasetInfo& info, int64_t memory_element_bytes = 0) const;

  // --- reads; `count` must equal the dataset's element count ---
  // Any float dtype, converted to float32 by HDF5.
  void ReadFloats(const std::string& key, float* out, int64_t count) const;
  // bool enum, any integer or float dtype; nonzero -> 1.
  void ReadBools(const std::string& key, uint8_t* out, int64_t count) const;
  // Scalar (or one-element) values.
  std::string ReadString(const std::string& key) const;
  int64_t ReadInt(const std::string& key) const;
  double ReadDouble(const std::string& key) const;

  // --- writes; arrays are chunked + shuffle + gzip + Fletcher32; parent groups are created ---
  void WriteFloats(const std::string& key, const float* data, const std::vector<int64_t>& shape);
  void WriteBools(const std::string& key, const uint8_t* data, int64_t count);
  // Scalars (HDF5 cannot chunk a scalar, so these are stored contiguous).
  void WriteString(const std::string& key, std::string_view value);
  void WriteInt(const std::string& key, int64_t value);
  void WriteDouble(const std::string& key, double value);

  // --- attributes on a dataset or group ("" = root) ---
  void SetAttribute(const std::string& key, const std::string& name, int64_t value);
  void SetAttribute(const std::string& key, const std::string& name, std::string_view value);
  std::optional<int64_t> GetIntAttribute(const std::string& key, const std::string& name) const;
  std::optional<std::string> GetStringAttribute(const std::string& key,
                                                const std::string& name) const;

  // Flushes and closes; throws with HDF5's cause if that fails. The destructor closes quietly.
  void Close();

 private:
  Hdf5File(std::string path, H5Id file, int64_t size_on_disk)
      : path_(std::move(path)), file_(std::move(file)), size_on_disk_(size_on_disk) {}
  H5Id OpenDataset(const std::string& key) const;
  H5Id OpenObject(const std::string& key) const;
  // The file's size on disk (-1 if unknown).
  int64_t FileBytes() const;
  [[noreturn]] void Fail(std::string_view what) const;
  // The attribute `name` of object `key` if it exists (else an invalid id), checked to be of
  // class cls ("an integer", "a string" name it in the error).
  H5Id OpenAttribute(const std::string& key, const std::string& name, H5T_class_t cls,
                     const char* kind) const;
  // A scalar dataset (contiguous: HDF5 cannot chunk a scalar) of file_type from mem_type data.
  void WriteScalar(const std::string& key, hid_t file_type, hid_t mem_type, const void* value);

  std::string path_;
  H5Id file_;
  int64_t size_on_disk_ = -1;  // the file's size when opened for reading; -1 when created
};

// The message of the last HDF5 error on this thread ("" if none), e.g. "file signature not found".
std::string LastHdf5Error();
// Installs the error-capturing callback for this thread (idempotent; Hdf5File calls it).
void InstallHdf5ErrorCapture();

}  // namespace afb::data
