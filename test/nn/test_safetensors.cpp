// Checkpoints: bit-exact round trip, PyTorch names, every malformed-file case, atomic saves.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <limits>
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

  // A file of `header` (JSON text, as is) and `data`.
  std::string craft(const std::string& name, const std::string& header,
                    const std::string& data = std::string(8, '\0')) const {
    std::string b(8, '\0');
    const std::uint64_t n = header.size();
    std::memcpy(b.data(), &n, 8);
    return write(name, b + header + data);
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

TEST_F(Checkpoint, BytesRoundTripAndAreNeverReadAsFloats) {
  std::vector<std::uint8_t> frames(2 * 3 * 5);
  for (std::size_t i = 0; i < frames.size(); ++i) frames[i] = std::uint8_t(i * 37);
  SafeTensors st;
  st.add("replay.frames", {2, 3, 5}, frames.data());
  save_safetensors(path_, st);
  const SafeTensors back = load_safetensors(path_);
  std::vector<std::uint8_t> read(frames.size());
  back.read("replay.frames", {2, 3, 5}, read.data());
  EXPECT_EQ(read, frames);
  float f[30];
  EXPECT_THROW(back.read("replay.frames", {2, 3, 5}, f), CheckpointError);
  EXPECT_THROW(back.read("replay.frames", {6, 5}, read.data()), CheckpointError);
  SafeTensors floats;
  floats.add("x", {2}, f);
  EXPECT_THROW(floats.read("x", {2}, read.data()), CheckpointError);
}

TEST_F(Checkpoint, ShapeWhoseByteCountWrapsIsRefused) {
  // 2^62 x 4 elements of 4 bytes wrap to 0 bytes in 64 bits.
  expect_error(
      craft("wrap.safetensors",
            R"({"t":{"dtype":"F32","shape":[4611686018427387904,4],"data_offsets":[0,0]}})", ""),
      "too large");
}

TEST_F(Checkpoint, OverlappingOrGappedOffsetsAreRefused) {
  const std::string data(16, '\0');
  // Sizes add up to the data section, but both tensors read the same bytes.
  expect_error(craft("alias.safetensors",
                     R"({"a":{"dtype":"F32","shape":[4],"data_offsets":[0,16]},)"
                     R"("b":{"dtype":"F32","shape":[0],"data_offsets":[16,16]},)"
                     R"("c":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})",
                     data + std::string(8, '\0')),
               "overlap");
  expect_error(
      craft("gap.safetensors", R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[8,16]}})", data),
      "byte 0");
  // Out of order in the header is fine as long as the offsets tile the data section.
  const auto ok = craft("tiled.safetensors",
                        R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[8,16]},)"
                        R"("b":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})",
                        data);
  EXPECT_EQ(load_safetensors(ok).tensors().size(), 2u);
}

TEST_F(Checkpoint, ShapesAndOffsetsMustBeNonNegativeIntegers) {
  expect_error(craft("frac_shape.safetensors",
                     R"({"a":{"dtype":"F32","shape":[2.5],"data_offsets":[0,8]}})"),
               "integer");
  expect_error(craft("frac_offset.safetensors",
                     R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8.0]}})"),
               "integer");
  expect_error(
      craft("neg.safetensors", R"({"a":{"dtype":"F32","shape":[-2],"data_offsets":[0,8]}})"),
      "integer");
  expect_error(
      craft("text.safetensors", R"({"a":{"dtype":"F32","shape":["2"],"data_offsets":[0,8]}})"),
      "integer");
}

TEST_F(Checkpoint, DuplicateKeysAreRefused) {
  expect_error(craft("dup.safetensors", R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},)"
                                        R"("a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})"),
               "'a' appears twice");
  expect_error(
      craft("dup_meta.safetensors", R"({"__metadata__":{"k":"1","k":"2"},)"
                                    R"("a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})"),
      "'k' appears twice");
  expect_error(craft("dup_field.safetensors",
                     R"({"a":{"dtype":"F32","shape":[2],"shape":[2],"data_offsets":[0,8]}})"),
               "'shape' appears twice");
}

TEST_F(Checkpoint, HeaderTricksAreRefused) {
  const std::string entry = R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})";
  EXPECT_NO_THROW(load_safetensors(craft("spaces.safetensors", entry + "   ")));
  expect_error(craft("nul.safetensors", entry + std::string(3, '\0')), "padding");
  expect_error(craft("bom.safetensors", "\xEF\xBB\xBF" + entry), "'{'");
  expect_error(craft("lead.safetensors", " " + entry), "'{'");
  expect_error(craft("unknown_field.safetensors",
                     R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8],"x":1}})"),
               "unknown field 'x'");
}

TEST_F(Checkpoint, NonFiniteWeightsAreRefusedNamingTensorAndIndex) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const float snan = std::numeric_limits<float>::signaling_NaN();
  for (float bad : {nan, inf, -inf, snan}) {
    auto net = net_;
    net.parameters()[16 * 6 + 3] = bad;  // Q1.0.bias[3]
    SafeTensors st;
    st.add_network(net, "Q1.");
    save_safetensors(path_, st);
    const SafeTensors loaded = load_safetensors(path_);
    auto into = make_mlp<float>({6, {16, 16}, 1, ActivationKind::kReLU});
    try {
      loaded.read_network(into, "Q1.");
      ADD_FAILURE() << "no error for " << bad;
    } catch (const CheckpointError& e) {
      EXPECT_NE(std::string(e.what()).find("'Q1.0.bias'"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("index 3"), std::string::npos) << e.what();
    }
  }
  // A finite F64 value that float cannot hold becomes inf on conversion: refused too.
  auto net_d = make_mlp<double>({6, {16, 16}, 1, ActivationKind::kReLU});
  net_d.parameters()[0] = 1e300;
  SafeTensors st;
  st.add_network(net_d, "Q1.");
  save_safetensors(path_, st);
  auto into = make_mlp<float>({6, {16, 16}, 1, ActivationKind::kReLU});
  EXPECT_THROW(load_safetensors(path_).read_network(into, "Q1."), CheckpointError);
}

TEST_F(Checkpoint, OnlyRegularFilesAreOpened) {
  expect_error(dir_.string(), "not a regular file");
  const std::string fifo = (dir_ / "fifo.safetensors").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  auto load = std::async(std::launch::async, [&] {
    try {
      load_safetensors(fifo);
    } catch (const CheckpointError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  });
  const bool returned = load.wait_for(std::chrono::seconds(10)) == std::future_status::ready;
  if (!returned) {  // blocked opening the FIFO: give it a writer so that the test can end
    const int fd = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK);
    if (fd >= 0) ::close(fd);
  }
  EXPECT_TRUE(returned) << "load_safetensors blocked on a FIFO";
  EXPECT_NE(load.get().find("not a regular file"), std::string::npos);
}

TEST(NetworkLimits, AllocationFailureLeavesTheNetworkAsItWas) {
  auto net = make_mlp<float>({6, {16}, 16, ActivationKind::kReLU});
  const VectorF before = net.parameters();
  const int layers = net.num_layers();
  // 17 x 2^30 parameters (68 GiB): the allocation fails; the network must stay whole.
  EXPECT_THROW(net.add(std::make_unique<Linear<float>>(16, 1 << 30)), std::bad_alloc);
  EXPECT_EQ(net.num_layers(), layers);
  EXPECT_EQ(VectorF(net.parameters()), before);
  net.add(std::make_unique<ReLU<float>>(16));
  EXPECT_EQ(net.num_layers(), layers + 1);
  EXPECT_EQ(VectorF(net.parameters()), before);
}

TEST(NetworkLimits, ParameterCountAndDepthAreBounded) {
  try {
    make_mlp<float>({30, {256, 100000000}, 1, ActivationKind::kReLU});
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("25800007937 parameters"), std::string::npos) << what;  // estimate
    EXPECT_NE(what.find("GiB"), std::string::npos) << what;
    EXPECT_NE(what.find(std::to_string(kMaxMlpParameters)), std::string::npos) << what;
  }
  EXPECT_THROW(make_mlp<float>({5, std::vector<int>(kMaxMlpHiddenLayers + 1, 8), 1}),
               std::invalid_argument);
  EXPECT_EQ(make_mlp<float>({5, std::vector<int>(kMaxMlpHiddenLayers, 8), 1}).num_layers(),
            2 * kMaxMlpHiddenLayers + 1);
}

}  // namespace
}  // namespace ntk_sac::nn
