// Checkpoints: bit-exact round trip, PyTorch names, every malformed-file case, atomic saves.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include "ntk_sac/nn/mlp.h"
#include "ntk_sac/nn/safetensors.h"

namespace ntk_sac::nn {
namespace {

namespace fs = std::filesystem;

class Checkpoint : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("ntk_sac_st_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    std::mt19937_64 rng(42);
    net_.initialize(Init::kOrthogonal, rng);
    net_.parameters() += VectorF::Random(Eigen::Index(net_.num_parameters()));  // nonzero biases
    st_.metadata["activation"] = "relu";
    st_.add_network(net_, "Q1.");
    path_ = (dir_ / "critic.safetensors").string();
    save_safetensors(path_, st_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string bytes() const {
    std::ifstream in(path_, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), {}};
  }
  std::string write(const std::string& name, const std::string& content) const {
    const auto p = (dir_ / name).string();
    std::ofstream(p, std::ios::binary) << content;
    return p;
  }
  void expect_error(const std::string& file, const std::string& fragment) const {
    try {
      load_safetensors(file);
      FAIL() << "no error for " << file;
    } catch (const CheckpointError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(file), std::string::npos) << what;
      EXPECT_NE(what.find(fragment), std::string::npos) << what;
    }
  }

  fs::path dir_;
  Network<float> net_ = make_mlp<float>({6, {16, 16}, 1, ActivationKind::kReLU});
  SafeTensors st_;
  std::string path_;
};

TEST_F(Checkpoint, RoundTripIsBitExact) {
  const SafeTensors loaded = load_safetensors(path_);
  auto other = make_mlp<float>({6, {16, 16}, 1, ActivationKind::kReLU});
  loaded.read_network(other, "Q1.");
  EXPECT_EQ(std::memcmp(other.parameters().data(), net_.parameters().data(),
                        net_.num_parameters() * sizeof(float)),
            0);
  EXPECT_EQ(loaded.meta("activation"), "relu");
  // Saving what was loaded gives the same file, byte for byte.
  const std::string first = bytes();
  save_safetensors(path_, loaded);
  EXPECT_EQ(bytes(), first);
}

TEST_F(Checkpoint, HeaderFollowsTheFormat) {
  const std::string b = bytes();
  std::uint64_t n = 0;
  std::memcpy(&n, b.data(), 8);
  ASSERT_LE(8 + n, b.size());
  EXPECT_EQ(n % 8, 0u);
  const std::string header = b.substr(8, n);
  EXPECT_NE(header.find("\"Q1.0.weight\":{\"data_offsets\""), std::string::npos) << header;
  EXPECT_NE(header.find("\"shape\":[16,6]"), std::string::npos) << header;
  EXPECT_NE(header.find("\"dtype\":\"F32\""), std::string::npos);
  EXPECT_EQ(b.size() - 8 - n, net_.num_parameters() * sizeof(float));
}

TEST_F(Checkpoint, MissingFile) {
  expect_error((dir_ / "none.safetensors").string(), "cannot open");
}

TEST_F(Checkpoint, Truncated) {
  const std::string b = bytes();
  expect_error(write("short.safetensors", b.substr(0, 5)), "truncated");
  expect_error(write("cut_header.safetensors", b.substr(0, 40)), "truncated");
  expect_error(write("cut_data.safetensors", b.substr(0, b.size() - 7)), "truncated");
}

TEST_F(Checkpoint, CorruptedHeader) {
  std::string b = bytes();
  b[8] = '#';  // the opening brace of the JSON header
  expect_error(write("bad_json.safetensors", b), "not JSON");
}

TEST_F(Checkpoint, WrongSizeForShape) {
  std::string b = bytes();
  const auto at = b.find("[16,6]");
  ASSERT_NE(at, std::string::npos);
  b.replace(at, 6, "[16,7]");
  expect_error(write("bad_shape.safetensors", b), "needs");
}

TEST_F(Checkpoint, MismatchedArchitecture) {
  const SafeTensors loaded = load_safetensors(path_);
  auto wider = make_mlp<float>({6, {32, 16}, 1, ActivationKind::kReLU});
  try {
    loaded.read_network(wider, "Q1.");
    FAIL();
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find(path_), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("Q1.0.weight"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("[32, 6]"), std::string::npos) << e.what();
  }
  auto deeper = make_mlp<float>({6, {16, 16, 16}, 1, ActivationKind::kReLU});
  EXPECT_THROW(loaded.read_network(deeper, "Q1."), CheckpointError);
  auto shallower = make_mlp<float>({6, {16}, 1, ActivationKind::kReLU});
  EXPECT_THROW(loaded.read_network(shallower, "Q1."), CheckpointError);
  EXPECT_THROW(loaded.read_network(net_, "Q2."), CheckpointError);  // missing head
  EXPECT_THROW(loaded.meta("hidden"), CheckpointError);
}

TEST_F(Checkpoint, FailedSaveKeepsThePreviousCheckpoint) {
  const std::string before = bytes();
  // The temporary file cannot be created inside a directory that is read-only... as root that
  // is not enforced, so make the rename fail instead: the target is a non-empty directory.
  const auto blocked = (dir_ / "blocked").string();
  fs::create_directories(blocked + "/inside");
  EXPECT_THROW(save_safetensors(blocked, st_), CheckpointError);
  EXPECT_TRUE(fs::is_directory(blocked + "/inside"));
  EXPECT_THROW(save_safetensors((dir_ / "no_such_dir" / "x.safetensors").string(), st_),
               CheckpointError);
  EXPECT_EQ(bytes(), before);
  for (const auto& entry : fs::directory_iterator(dir_))  // no temporary files left behind
    EXPECT_EQ(entry.path().string().find(".tmp."), std::string::npos) << entry.path();
}

TEST_F(Checkpoint, DoublePrecisionTensorsConvert) {
  auto net_d = make_mlp<double>({6, {16, 16}, 1, ActivationKind::kReLU});
  net_d.copy_parameters_from(net_);
  SafeTensors st;
  st.add_network(net_d, "Q1.");
  save_safetensors(path_, st);
  auto back = make_mlp<float>({6, {16, 16}, 1, ActivationKind::kReLU});
  load_safetensors(path_).read_network(back, "Q1.");
  EXPECT_EQ(back.parameters(), net_.parameters());
}

}  // namespace
}  // namespace ntk_sac::nn
