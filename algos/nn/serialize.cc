#include "algos/nn/serialize.h"

#include <string_view>

namespace afb::nn {

template <typename T>
void WriteParams(const ParamStore<T>& ps, BinaryWriter* w) {
  AFB_CHECK(ps.allocated(), "WriteParams: store not allocated");
  w->Put<uint32_t>(sizeof(T));
  w->Put<uint64_t>(ps.entries().size());
  for (const auto& e : ps.entries()) {
    w->PutString(e.name);
    w->Put<int32_t>(e.slice.rows);
    w->Put<int32_t>(e.slice.cols);
  }
  w->PutArray(ps.params(), ps.size());
}

template <typename T>
void ReadParams(BinaryReader* r, ParamStore<T>* ps) {
  AFB_CHECK(ps->allocated(), "ReadParams: store not allocated");
  const auto scalar = r->Get<uint32_t>();
  if (scalar != sizeof(T))
    Fail("{}: parameters stored with {}-byte scalars, expected {}", r->what(), scalar, sizeof(T));
  const auto n = r->Get<uint64_t>();
  if (n != ps->entries().size())
    Fail("{}: file has {} parameter tensors, the network has {}", r->what(), n,
         ps->entries().size());
  for (const auto& e : ps->entries()) {
    const std::string name = r->GetString();
    const auto rows = r->Get<int32_t>();
    const auto cols = r->Get<int32_t>();
    if (name != e.name || rows != e.slice.rows || cols != e.slice.cols)
      Fail("{}: parameter '{}' ({}x{}) in the file, the network expects '{}' ({}x{})", r->what(),
           name, rows, cols, e.name, e.slice.rows, e.slice.cols);
  }
  r->GetArrayExact(ps->params(), ps->size());
}

template <typename T>
void SaveParams(const std::string& path, const std::string& config, const ParamStore<T>& ps) {
  BinaryWriter w;
  w.PutString(config);
  WriteParams(ps, &w);
  SaveBinaryFile(path, std::string_view(kParamFileMagic, 8), kParamFileVersion, w.bytes());
}

template <typename T>
void LoadParams(const std::string& path, const std::string& config, ParamStore<T>* ps) {
  const std::string payload = LoadBinaryFile(path, std::string_view(kParamFileMagic, 8),
                                             kParamFileVersion, "network parameters");
  BinaryReader r(payload, path);
  const std::string stored = r.GetString();
  if (stored != config)
    Fail("{}: parameters are for '{}', this network is '{}'", path, stored, config);
  ReadParams(&r, ps);
  if (r.Remaining()) Fail("{}: {} unexpected trailing bytes", path, r.Remaining());
}

#define AFB_INSTANTIATE(T)                                                                   \
  template void WriteParams<T>(const ParamStore<T>&, BinaryWriter*);                         \
  template void ReadParams<T>(BinaryReader*, ParamStore<T>*);                                \
  template void SaveParams<T>(const std::string&, const std::string&, const ParamStore<T>&); \
  template void LoadParams<T>(const std::string&, const std::string&, ParamStore<T>*);
AFB_INSTANTIATE(float)
AFB_INSTANTIATE(double)
#undef AFB_INSTANTIATE

}  // namespace afb::nn
