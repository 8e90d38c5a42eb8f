// Parameter files: round trip; truncated, corrupted and mismatching files rejected.
#include "algos/nn/serialize.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "algos/nn/mlp.h"
#include "core/atomic_file.h"

namespace afb::nn {
namespace {

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("afb_nn_" + name)).string();
}

struct Net {
  ParamStore<float> ps;
  Mlp<float> mlp;
  explicit Net(std::vector<int> sizes) : mlp(&ps, "mlp", sizes, Activation::kRelu) {
    ps.Allocate();
  }
};

void ExpectThrowContaining(const std::function<void()>& f, const std::string& text) {
  try {
    f();
    ADD_FAILURE() << "no error; expected one containing '" << text << "'";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
  }
}

TEST(SerializeTest, RoundTrip) {
  Net a({3, 8, 2}), b({3, 8, 2});
  Rng rng(1);
  a.mlp.Init(&a.ps, rng);
  const std::string path = TempPath("roundtrip.afb");
  SaveParams(path, "mlp 3-8-2", a.ps);
  LoadParams(path, "mlp 3-8-2", &b.ps);
  for (int64_t i = 0; i < a.ps.size(); ++i) ASSERT_EQ(a.ps.params()[i], b.ps.params()[i]) << i;
  std::filesystem::remove(path);
}

TEST(SerializeTest, RejectsTruncatedCorruptedAndMismatched) {
  Net a({3, 8, 2});
  Rng rng(2);
  a.mlp.Init(&a.ps, rng);
  const std::string path = TempPath("damaged.afb");
  SaveParams(path, "mlp 3-8-2", a.ps);
  const std::string good = ReadFile(path);
  // truncated
  WriteFileAtomic(path, good.substr(0, good.size() - 9));
  ExpectThrowContaining([&] { LoadParams(path, "mlp 3-8-2", &a.ps); }, "truncated");
  // one flipped byte in the payload
  std::string bad = good;
  bad[bad.size() / 2] ^= 0x10;
  WriteFileAtomic(path, bad);
  ExpectThrowContaining([&] { LoadParams(path, "mlp 3-8-2", &a.ps); }, "checksum");
  // wrong magic
  bad = good;
  bad[0] = 'X';
  WriteFileAtomic(path, bad);
  ExpectThrowContaining([&] { LoadParams(path, "mlp 3-8-2", &a.ps); }, "not a");
  // another architecture
  WriteFileAtomic(path, good);
  ExpectThrowContaining([&] { LoadParams(path, "mlp 3-9-2", &a.ps); }, "this network is");
  Net other({3, 9, 2});
  ExpectThrowContaining([&] { LoadParams(path, "mlp 3-8-2", &other.ps); }, "expects");
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace afb::nn
