#include "datasets/hdf5_file.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <limits>
#include <utility>

#include "core/error.h"

namespace afb::data {
namespace {

// --- error capture: the innermost message of HDF5's error stack, per thread ---

thread_local std::string t_last_error;
thread_local bool t_capture_installed = false;

struct Frame {
  std::string func;
  std::string desc;
};

herr_t CollectFrame(unsigned /*n*/, const H5E_error2_t* err, void* data) {
  auto* frames = static_cast<std::vector<Frame>*>(data);
  frames->push_back({err->func_name ? err->func_name : "", err->desc ? err->desc : ""});
  return 0;
}

// Walks the stack from the API call down to where it failed; keeps the innermost cause, which
// is the specific one ("truncated file: eof = ...", "file signature not found").
herr_t CaptureStack(hid_t stack, void* /*client_data*/) {
  std::vector<Frame> frames;
  H5Ewalk2(stack, H5E_WALK_DOWNWARD, CollectFrame, &frames);
  std::string msg;
  for (auto it = frames.rbegin(); it != frames.rend(); ++it) {
    if (!it->desc.empty()) {
      msg = it->desc;
      break;
    }
  }
  if (msg.empty() && !frames.empty()) msg = frames.back().func + " failed";
  t_last_error = msg;
  return 0;
}

void ClearError() { t_last_error.clear(); }

std::string Cause() { return t_last_error.empty() ? "unknown HDF5 error" : t_last_error; }

// Splits "a/b/c" into its prefixes "a", "a/b", "a/b/c".
std::vector<std::string> Prefixes(const std::string& key) {
  std::vector<std::string> out;
  size_t pos = 0;
  while (pos <= key.size()) {
    size_t slash = key.find('/', pos);
    if (slash == std::string::npos) slash = key.size();
    if (slash > pos) out.push_back(key.substr(0, slash));
    pos = slash + 1;
  }
  return out;
}

std::string ObjectPath(const std::string& key) { return key.empty() ? "/" : key; }

// Name of an HDF5 type in numpy's words; `kind` gets the element kind.
std::string TypeName(hid_t type, H5Kind* kind) {
  const H5T_class_t cls = H5Tget_class(type);
  const size_t size = H5Tget_size(type);
  switch (cls) {
    case H5T_FLOAT:
      *kind = H5Kind::kFloat;
      return fmt::format("float{}", size * 8);
    case H5T_INTEGER:
      *kind = H5Kind::kInteger;
      return fmt::format("{}int{}", H5Tget_sign(type) == H5T_SGN_NONE ? "u" : "", size * 8);
    case H5T_STRING:
      *kind = H5Kind::kString;
      return "string";
    case H5T_ENUM: {
      // h5py's numpy bool: enum over int8 with exactly FALSE=0 and TRUE=1.
      bool is_bool = H5Tget_nmembers(type) == 2 && size == 1;
      for (unsigned i = 0; is_bool && i < 2; ++i) {
        char* name = H5Tget_member_name(type, i);
        int8_t value = -1;
        H5Tget_member_value(type, i, &value);
        const std::string want = value == 0 ? "FALSE" : "TRUE";
        is_bool = name != nullptr && (value == 0 || value == 1) && want == name;
        H5free_memory(name);
      }
      *kind = is_bool ? H5Kind::kBool : H5Kind::kEnum;
      return is_bool ? "bool" : fmt::format("enum{}", size * 8);
    }
    default:
      *kind = H5Kind::kOther;
      return "other";
  }
}

// The h5py-compatible bool type: enum over int8, FALSE=0, TRUE=1.
H5Id MakeBoolType() {
  H5Id t(H5Tenum_create(H5T_NATIVE_INT8), H5Tclose);
  int8_t v = 0;
  H5Tenum_insert(t.get(), "FALSE", &v);
  v = 1;
  H5Tenum_insert(t.get(), "TRUE", &v);
  return t;
}

H5Id MakeStringType() {
  H5Id t(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(t.get(), H5T_VARIABLE);
  H5Tset_cset(t.get(), H5T_CSET_UTF8);
  return t;
}

// Reads a scalar or one-element string (variable or fixed length) from a dataset or attribute.
template <typename ReadFn>
bool ReadStringValue(hid_t file_type, ReadFn read, std::string* out) {
  if (H5Tis_variable_str(file_type) > 0) {
    H5Id mem(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(mem.get(), H5T_VARIABLE);
    H5Tset_cset(mem.get(), H5Tget_cset(file_type));
    char* ptr = nullptr;
    if (read(mem.get(), &ptr) < 0) return false;
    *out = ptr ? ptr : "";
    H5free_memory(ptr);
    return true;
  }
  // Fixed length: one byte more than stored, so a NULLPAD string ("relu" in S4) keeps its end.
  const size_t size = H5Tget_size(file_type) + 1;
  H5Id mem(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(mem.get(), size);
  H5Tset_strpad(mem.get(), H5T_STR_NULLTERM);
  std::string buf(size, '\0');
  if (read(mem.get(), buf.data()) < 0) return false;
  buf.resize(std::strlen(buf.c_str()));
  *out = buf;
  return true;
}

// a * b for non-negative a and b, saturating at INT64_MAX.
int64_t SaturatingMul(int64_t a, int64_t b) {
  int64_t out = 0;
  if (__builtin_mul_overflow(a, b, &out)) return std::numeric_limits<int64_t>::max();
  return out;
}

// "2.5 KB", "46.4 GB": decimal units, as `ls -h --si` and file managers show sizes.
std::string BytesText(int64_t bytes) {
  if (bytes < 1000) return fmt::format("{} B", bytes);
  static constexpr const char* kUnits[] = {"KB", "MB", "GB", "TB", "PB", "EB"};
  double v = static_cast<double>(bytes) / 1000.0;
  int unit = 0;
  while (v >= 999.95 && unit + 1 < 6) {
    v /= 1000.0;
    ++unit;
  }
  return fmt::format("{:.1f} {}", v, kUnits[unit]);
}

// "400000000 x 29 float32", "scalar string".
std::string DeclaredText(const H5DatasetInfo& info) {
  if (info.shape.empty()) return fmt::format("scalar {}", info.dtype);
  return fmt::format("{} {}", fmt::join(info.shape, " x "), info.dtype);
}

}  // namespace

void InstallHdf5ErrorCapture() {
  if (t_capture_installed) return;
  H5Eset_auto2(H5E_DEFAULT, CaptureStack, nullptr);
  t_capture_installed = true;
}

std::string LastHdf5Error() { return t_last_error; }

int64_t H5DatasetInfo::num_elements() const {
  int64_t n = 1;
  for (int64_t d : shape) n = SaturatingMul(n, d);
  return n;
}

int64_t H5DatasetInfo::num_bytes() const { return SaturatingMul(num_elements(), element_bytes); }

// --- H5Id ---

H5Id::H5Id(H5Id&& other) noexcept : id_(other.id_), closer_(other.closer_) {
  other.id_ = H5I_INVALID_HID;
}

H5Id& H5Id::operator=(H5Id&& other) noexcept {
  if (this != &other) {
    Reset();
    id_ = std::exchange(other.id_, H5I_INVALID_HID);
    closer_ = other.closer_;
  }
  return *this;
}

void H5Id::Reset() {
  if (id_ >= 0 && closer_ != nullptr) closer_(id_);
  id_ = H5I_INVALID_HID;
}

// --- Hdf5File: open and close ---

Hdf5File Hdf5File::OpenRead(const std::string& path) {
  InstallHdf5ErrorCapture();
  ClearError();
  const hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (id < 0) afb::Fail("{}: cannot open HDF5 file: {}", path, Cause());
  H5Id file(id, H5Fclose);
  // What the file really holds, from the OS: HDF5's own idea of its end is in the (untrusted)
  // superblock.
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) afb::Fail("{}: cannot read the file's size: {}", path, ec.message());
  return Hdf5File(path, std::move(file), static_cast<int64_t>(size));
}

Hdf5File Hdf5File::Create(const std::string& path) {
  InstallHdf5ErrorCapture();
  ClearError();
  const hid_t id = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (id < 0) afb::Fail("{}: cannot create HDF5 file: {}", path, Cause());
  return Hdf5File(path, H5Id(id, H5Fclose), /*size_on_disk=*/-1);
}

void Hdf5File::Close() {
  if (file_.get() < 0) return;
  ClearError();
  if (H5Fflush(file_.get(), H5F_SCOPE_GLOBAL) < 0) Fail("cannot flush");
  const hid_t id = file_.Release();
  if (H5Fclose(id) < 0) afb::Fail("{}: cannot close HDF5 file: {}", path_, Cause());
}

void Hdf5File::Fail(std::string_view what) const { afb::Fail("{}: {}: {}", path_, what, Cause()); }

// --- lookups ---

bool Hdf5File::Has(const std::string& key) const {
  if (key.empty()) return true;
  ClearError();
  for (const std::string& prefix : Prefixes(key)) {
    const htri_t rc = H5Lexists(file_.get(), prefix.c_str(), H5P_DEFAULT);
    if (rc < 0) Fail(fmt::format("cannot look up '{}'", prefix));
    if (rc == 0) return false;
    if (H5Oexists_by_name(file_.get(), prefix.c_str(), H5P_DEFAULT) <= 0) return false;
  }
  return true;
}

bool Hdf5File::HasDataset(const std::string& key) const {
  if (!Has(key)) return false;
  H5Id obj = OpenObject(key);
  return H5Iget_type(obj.get()) == H5I_DATASET;
}

H5Id Hdf5File::OpenObject(const std::string& key) const {
  ClearError();
  const hid_t id = H5Oopen(file_.get(), ObjectPath(key).c_str(), H5P_DEFAULT);
  if (id < 0) Fail(fmt::format("cannot open '{}'", key));
  return H5Id(id, H5Oclose);
}

H5Id Hdf5File::OpenDataset(const std::string& key) const {
  if (!Has(key)) afb::Fail("{}: missing key '{}'", path_, key);
  ClearError();
  const hid_t id = H5Dopen2(file_.get(), key.c_str(), H5P_DEFAULT);
  if (id < 0) Fail(fmt::format("cannot open dataset '{}'", key));
  return H5Id(id, H5Dclose);
}

H5DatasetInfo Hdf5File::Describe(const std::string& key) const {
  H5Id ds = OpenDataset(key);
  ClearError();
  H5DatasetInfo info;
  info.key = key;
  H5Id type(H5Dget_type(ds.get()), H5Tclose);
  H5Id space(H5Dget_space(ds.get()), H5Sclose);
  H5Id dcpl(H5Dget_create_plist(ds.get()), H5Pclose);
  if (type.get() < 0 || space.get() < 0 || dcpl.get() < 0)
    Fail(fmt::format("cannot describe '{}'", key));
  info.dtype = TypeName(type.get(), &info.kind);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) Fail(fmt::format("cannot read the shape of '{}'", key));
  std::vector<hsize_t> dims(rank);
  H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  for (const hsize_t d : dims)
    info.shape.push_back(static_cast<int64_t>(
        std::min<hsize_t>(d, static_cast<hsize_t>(std::numeric_limits<int64_t>::max()))));
  info.element_bytes = static_cast<int64_t>(H5Tget_size(type.get()));
  info.storage_bytes = static_cast<int64_t>(H5Dget_storage_size(ds.get()));
  const H5D_layout_t layout = H5Pget_layout(dcpl.get());
  info.chunked = layout == H5D_CHUNKED;
  info.external = layout == H5D_VIRTUAL || H5Pget_external_count(dcpl.get()) > 0;
  const int nfilters = H5Pget_nfilters(dcpl.get());
  for (int i = 0; i < nfilters; ++i) {
    unsigned flags = 0;
    size_t nelem = 0;
    unsigned filter_config = 0;
    const H5Z_filter_t f =
        H5Pget_filter2(dcpl.get(), i, &flags, &nelem, nullptr, 0, nullptr, &filter_config);
    info.gzip |= f == H5Z_FILTER_DEFLATE;
    info.fletcher32 |= f == H5Z_FILTER_FLETCHER32;
    info.compressed |= f != H5Z_FILTER_SHUFFLE && f != H5Z_FILTER_FLETCHER32;
  }
  return info;
}

int64_t Hdf5File::FileBytes() const {
  if (size_on_disk_ >= 0) return size_on_disk_;
  // A file being written: HDF5 knows its end.
  hsize_t size = 0;
  return H5Fget_filesize(file_.get(), &size) < 0 ? -1 : static_cast<int64_t>(size);
}

void Hdf5File::CheckSize(const H5DatasetInfo& info, int64_t memory_element_bytes) const {
  const int64_t stored = info.num_bytes();
  const std::string declared = fmt::format("{}: '{}' declares {} ({})", path_, info.key,
                                           DeclaredText(info), BytesText(stored));
  // What the file can hold: its raw bytes, or what its compressed chunks can expand to.
  const int64_t file_bytes = FileBytes();
  if (file_bytes >= 0 && !info.external) {
    if (!info.compressed && stored > file_bytes)
      afb::Fail("{} but the file holds {}", declared, BytesText(file_bytes));
    const int64_t chunk_bytes = std::min(info.storage_bytes, file_bytes);
    if (info.compressed && stored > SaturatingMul(chunk_bytes, kMaxCompressionRatio))
      afb::Fail("{} but its compressed data in the file is {} (at most {}x that unpacked)",
                declared, BytesText(chunk_bytes), kMaxCompressionRatio);
  }
  // What afbench allocates for it.
  const int64_t memory = SaturatingMul(info.num_elements(), memory_element_bytes);
  if (std::max(stored, memory) > kMaxDatasetBytes)
    afb::Fail("{}{}, more than the {} GiB afbench reads per dataset", declared,
              memory > stored ? fmt::format(", {} in memory", BytesText(memory)) : "",
              kMaxDatasetBytes >> 30);
}

std::vector<std::string> Hdf5File::ListDatasets(const std::string& group) const {
  struct Visit {
    const Hdf5File* file;
    std::string prefix;
    std::vector<std::string> keys;
  } visit{this, group.empty() ? "" : group + "/", {}};
  if (!Has(group)) return {};
  H5Id obj = OpenObject(group);
  if (H5Iget_type(obj.get()) != H5I_GROUP) return {};
  ClearError();
  const auto callback = [](hid_t g, const char* name, const H5L_info_t* /*info*/,
                           void* data) -> herr_t {
    auto* v = static_cast<Visit*>(data);
    const hid_t o = H5Oopen(g, name, H5P_DEFAULT);
    if (o < 0) return 0;  // dangling or external link: not a dataset we can read
    if (H5Iget_type(o) == H5I_DATASET) v->keys.push_back(v->prefix + name);
    H5Oclose(o);
    return 0;
  };
  if (H5Lvisit(obj.get(), H5_INDEX_NAME, H5_ITER_INC, callback, &visit) < 0)
    Fail(fmt::format("cannot list '{}'", ObjectPath(group)));
  std::sort(visit.keys.begin(), visit.keys.end());
  return visit.keys;
}

// --- reads ---

void Hdf5File::ReadFloats(const std::string& key, float* out, int64_t count) const {
  const H5DatasetInfo info = Describe(key);
  if (info.kind != H5Kind::kFloat)
    afb::Fail("{}: '{}' has dtype {}, expected float32 or float64", path_, key, info.dtype);
  CheckSize(info, sizeof(float));
  AFB_CHECK_EQ(info.num_elements(), count, "{}: '{}'", path_, key);
  H5Id ds = OpenDataset(key);
  ClearError();
  if (H5Dread(ds.get(), H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, out) < 0)
    Fail(fmt::format("cannot read '{}'", key));
}

void Hdf5File::ReadBools(const std::string& key, uint8_t* out, int64_t count) const {
  const H5DatasetInfo info = Describe(key);
  // Integers and floats go through an 8-byte temporary.
  CheckSize(info, info.kind == H5Kind::kInteger || info.kind == H5Kind::kFloat ? 8 : 1);
  AFB_CHECK_EQ(info.num_elements(), count, "{}: '{}'", path_, key);
  H5Id ds = OpenDataset(key);
  ClearError();
  const std::string what = fmt::format("cannot read '{}'", key);
  switch (info.kind) {
    case H5Kind::kBool:
    case H5Kind::kEnum: {
      // Enums convert only to enums: read the stored values through the native enum type.
      H5Id ftype(H5Dget_type(ds.get()), H5Tclose);
      H5Id mtype(H5Tget_native_type(ftype.get(), H5T_DIR_ASCEND), H5Tclose);
      const size_t size = H5Tget_size(mtype.get());
      std::vector<uint8_t> raw(static_cast<size_t>(count) * size);
      if (H5Dread(ds.get(), mtype.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, raw.data()) < 0) Fail(what);
      for (int64_t i = 0; i < count; ++i) {
        bool nonzero = false;
        for (size_t b = 0; b < size; ++b) nonzero |= raw[i * size + b] != 0;
        out[i] = nonzero ? 1 : 0;
      }
      return;
    }
    case H5Kind::kInteger: {
      std::vector<int64_t> v(count);
      if (H5Dread(ds.get(), H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
        Fail(what);
      for (int64_t i = 0; i < count; ++i) out[i] = v[i] != 0 ? 1 : 0;
      return;
    }
    case H5Kind::kFloat: {
      std::vector<double> v(count);
      if (H5Dread(ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
        Fail(what);
      for (int64_t i = 0; i < count; ++i) out[i] = v[i] != 0.0 ? 1 : 0;
      return;
    }
    default:
      afb::Fail("{}: '{}' has dtype {}, expected bool", path_, key, info.dtype);
  }
}

std::string Hdf5File::ReadString(const std::string& key) const {
  const H5DatasetInfo info = Describe(key);
  if (info.kind != H5Kind::kString || info.num_elements() != 1)
    afb::Fail("{}: '{}' is not a single string", path_, key);
  CheckSize(info);
  H5Id ds = OpenDataset(key);
  H5Id ftype(H5Dget_type(ds.get()), H5Tclose);
  ClearError();
  std::string out;
  const auto read = [&](hid_t mem, void* buf) {
    return H5Dread(ds.get(), mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf);
  };
  if (!ReadStringValue(ftype.get(), read, &out)) Fail(fmt::format("cannot read '{}'", key));
  return out;
}

int64_t Hdf5File::ReadInt(const std::string& key) const {
  const H5DatasetInfo info = Describe(key);
  if (info.kind != H5Kind::kInteger || info.num_elements() != 1)
    afb::Fail("{}: '{}' is not a single integer", path_, key);
  H5Id ds = OpenDataset(key);
  ClearError();
  int64_t v = 0;
  if (H5Dread(ds.get(), H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, &v) < 0)
    Fail(fmt::format("cannot read '{}'", key));
  return v;
}

double Hdf5File::ReadDouble(const std::string& key) const {
  const H5DatasetInfo info = Describe(key);
  if ((info.kind != H5Kind::kFloat && info.kind != H5Kind::kInteger) || info.num_elements() != 1)
    afb::Fail("{}: '{}' is not a single number", path_, key);
  H5Id ds = OpenDataset(key);
  ClearError();
  double v = 0;
  if (H5Dread(ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, &v) < 0)
    Fail(fmt::format("cannot read '{}'", key));
  return v;
}

// --- writes ---

namespace {

// Link creation that makes missing parent groups ("infos/qpos" creates "infos").
H5Id MakeLcpl() {
  H5Id lcpl(H5Pcreate(H5P_LINK_CREATE), H5Pclose);
  H5Pset_create_intermediate_group(lcpl.get(), 1);
  return lcpl;
}

// Chunked (about 1 MiB of rows per chunk), shuffle + gzip + Fletcher32 over the stored bytes.
H5Id MakeArrayDcpl(const std::vector<hsize_t>& dims, size_t element_size) {
  H5Id dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  std::vector<hsize_t> chunk = dims;
  hsize_t row_bytes = element_size;
  for (size_t d = 1; d < dims.size(); ++d) row_bytes *= std::max<hsize_t>(dims[d], 1);
  const hsize_t rows = std::max<hsize_t>(1, (hsize_t{1} << 20) / row_bytes);
  chunk[0] = std::max<hsize_t>(1, std::min(rows, dims[0]));
  for (size_t d = 1; d < chunk.size(); ++d) chunk[d] = std::max<hsize_t>(chunk[d], 1);
  H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data());
  H5Pset_shuffle(dcpl.get());
  H5Pset_deflate(dcpl.get(), 1);
  H5Pset_fletcher32(dcpl.get());
  return dcpl;
}

// Dataspace for an array; an empty first dimension gets an unlimited maximum so it can be chunked.
H5Id MakeArraySpace(const std::vector<hsize_t>& dims) {
  std::vector<hsize_t> maxdims = dims;
  if (!dims.empty() && dims[0] == 0) maxdims[0] = H5S_UNLIMITED;
  return H5Id(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), maxdims.data()),
              H5Sclose);
}

}  // namespace

void Hdf5File::WriteFloats(const std::string& key, const float* data,
                           const std::vector<int64_t>& shape) {
  AFB_CHECK(!shape.empty(), "{}: '{}' needs a shape", path_, key);
  ClearError();
  const std::vector<hsize_t> dims(shape.begin(), shape.end());
  H5Id space = MakeArraySpace(dims);
  H5Id dcpl = MakeArrayDcpl(dims, sizeof(float));
  H5Id lcpl = MakeLcpl();
  const hid_t id = H5Dcreate2(file_.get(), key.c_str(), H5T_IEEE_F32LE, space.get(), lcpl.get(),
                              dcpl.get(), H5P_DEFAULT);
  if (id < 0) Fail(fmt::format("cannot create '{}'", key));
  H5Id ds(id, H5Dclose);
  if (dims[0] > 0 && H5Dwrite(ds.get(), H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    Fail(fmt::format("cannot write '{}'", key));
}

void Hdf5File::WriteBools(const std::string& key, const uint8_t* data, int64_t count) {
  ClearError();
  for (int64_t i = 0; i < count; ++i)
    AFB_CHECK(data[i] <= 1, "{}: '{}'[{}] = {} is not 0 or 1", path_, key, i, data[i]);
  const std::vector<hsize_t> dims{static_cast<hsize_t>(count)};
  H5Id type = MakeBoolType();
  H5Id space = MakeArraySpace(dims);
  H5Id dcpl = MakeArrayDcpl(dims, 1);
  H5Id lcpl = MakeLcpl();
  const hid_t id = H5Dcreate2(file_.get(), key.c_str(), type.get(), space.get(), lcpl.get(),
                              dcpl.get(), H5P_DEFAULT);
  if (id < 0) Fail(fmt::format("cannot create '{}'", key));
  H5Id ds(id, H5Dclose);
  if (count > 0 && H5Dwrite(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    Fail(fmt::format("cannot write '{}'", key));
}

void Hdf5File::WriteScalar(const std::string& key, hid_t file_type, hid_t mem_type,
                           const void* value) {
  ClearError();
  H5Id space(H5Screate(H5S_SCALAR), H5Sclose);
  H5Id lcpl = MakeLcpl();
  const hid_t id = H5Dcreate2(file_.get(), key.c_str(), file_type, space.get(), lcpl.get(),
                              H5P_DEFAULT, H5P_DEFAULT);
  if (id < 0) Fail(fmt::format("cannot create '{}'", key));
  H5Id ds(id, H5Dclose);
  if (H5Dwrite(ds.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, value) < 0)
    Fail(fmt::format("cannot write '{}'", key));
}

void Hdf5File::WriteString(const std::string& key, std::string_view value) {
  const std::string copy(value);
  const char* ptr = copy.c_str();
  H5Id type = MakeStringType();
  WriteScalar(key, type.get(), type.get(), &ptr);
}

void Hdf5File::WriteInt(const std::string& key, int64_t value) {
  WriteScalar(key, H5T_STD_I64LE, H5T_NATIVE_INT64, &value);
}

void Hdf5File::WriteDouble(const std::string& key, double value) {
  WriteScalar(key, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &value);
}

// --- attributes ---

void Hdf5File::SetAttribute(const std::string& key, const std::string& name, int64_t value) {
  H5Id obj = OpenObject(key);
  ClearError();
  if (H5Aexists(obj.get(), name.c_str()) > 0) H5Adelete(obj.get(), name.c_str());
  H5Id space(H5Screate(H5S_SCALAR), H5Sclose);
  const hid_t id =
      H5Acreate2(obj.get(), name.c_str(), H5T_STD_I64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT);
  if (id < 0) Fail(fmt::format("cannot create attribute '{}' on '{}'", name, ObjectPath(key)));
  H5Id attr(id, H5Aclose);
  if (H5Awrite(attr.get(), H5T_NATIVE_INT64, &value) < 0)
    Fail(fmt::format("cannot write attribute '{}'", name));
}

void Hdf5File::SetAttribute(const std::string& key, const std::string& name,
                            std::string_view value) {
  H5Id obj = OpenObject(key);
  ClearError();
  if (H5Aexists(obj.get(), name.c_str()) > 0) H5Adelete(obj.get(), name.c_str());
  const std::string copy(value);
  const char* ptr = copy.c_str();
  H5Id type = MakeStringType();
  H5Id space(H5Screate(H5S_SCALAR), H5Sclose);
  const hid_t id =
      H5Acreate2(obj.get(), name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT);
  if (id < 0) Fail(fmt::format("cannot create attribute '{}' on '{}'", name, ObjectPath(key)));
  H5Id attr(id, H5Aclose);
  if (H5Awrite(attr.get(), type.get(), &ptr) < 0)
    Fail(fmt::format("cannot write attribute '{}'", name));
}

H5Id Hdf5File::OpenAttribute(const std::string& key, const std::string& name, H5T_class_t cls,
                             const char* kind) const {
  H5Id obj = OpenObject(key);
  ClearError();
  if (H5Aexists(obj.get(), name.c_str()) <= 0) return H5Id();
  H5Id attr(H5Aopen(obj.get(), name.c_str(), H5P_DEFAULT), H5Aclose);
  if (attr.get() < 0) Fail(fmt::format("cannot open attribute '{}'", name));
  H5Id type(H5Aget_type(attr.get()), H5Tclose);
  H5Id space(H5Aget_space(attr.get()), H5Sclose);
  if (type.get() < 0 || space.get() < 0)
    Fail(fmt::format("cannot describe attribute '{}' of '{}'", name, ObjectPath(key)));
  if (H5Tget_class(type.get()) != cls)
    afb::Fail("{}: attribute '{}' of '{}' is not {}", path_, name, ObjectPath(key), kind);
  // One value, of a size the file can hold: the reads below fill a single element.
  const hssize_t points = H5Sget_simple_extent_npoints(space.get());
  const int64_t file_bytes = FileBytes();
  const auto size = static_cast<int64_t>(H5Tget_size(type.get()));
  if (points != 1 || (file_bytes >= 0 && size > file_bytes))
    afb::Fail("{}: attribute '{}' of '{}' declares {} values of {} bytes, expected one value",
              path_, name, ObjectPath(key), points, size);
  return attr;
}

std::optional<int64_t> Hdf5File::GetIntAttribute(const std::string& key,
                                                 const std::string& name) const {
  H5Id attr = OpenAttribute(key, name, H5T_INTEGER, "an integer");
  if (attr.get() < 0) return std::nullopt;
  int64_t v = 0;
  if (H5Aread(attr.get(), H5T_NATIVE_INT64, &v) < 0)
    Fail(fmt::format("cannot read attribute '{}'", name));
  return v;
}

std::optional<std::string> Hdf5File::GetStringAttribute(const std::string& key,
                                                        const std::string& name) const {
  H5Id attr = OpenAttribute(key, name, H5T_STRING, "a string");
  if (attr.get() < 0) return std::nullopt;
  H5Id type(H5Aget_type(attr.get()), H5Tclose);
  std::string out;
  const auto read = [&](hid_t mem, void* buf) { return H5Aread(attr.get(), mem, buf); };
  if (!ReadStringValue(type.get(), read, &out))
    Fail(fmt::format("cannot read attribute '{}'", name));
  return out;
}

}  // namespace afb::data
