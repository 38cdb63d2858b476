// Critic files whose metadata and tensors disagree are refused before anything is allocated.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <random>

#include "common/errors.h"
#include "ntk_sac/sac/critic.h"

namespace ntk_sac::sac {
namespace {

namespace fs = std::filesystem;

class CriticFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("ntk_sac_critic_files_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    path_ = (dir_ / "critic.safetensors").string();
    spec_.obs_dim = 3;
    spec_.action_dim = 1;
    spec_.hidden = {16, 16};
    DoubleQCritic critic(spec_);
    std::mt19937_64 rng(1);
    critic.initialize(rng);
    save_critic(path_, critic);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // The saved critic file with one change, under another name.
  template <typename F>
  std::string altered(const std::string& name, F&& change) const {
    nn::SafeTensors st = nn::load_safetensors(path_);
    change(st);
    const std::string p = (dir_ / name).string();
    nn::save_safetensors(p, st);
    return p;
  }
  static std::string error_of(const std::string& file) {
    try {
      load_critic(file);
    } catch (const nn::CheckpointError& e) {
      return e.what();
    }
    return "(no error)";
  }

  fs::path dir_;
  std::string path_;
  CriticSpec spec_;
};

TEST_F(CriticFile, HiddenMetadataIsCheckedAgainstTheTensors) {
  // 256 x 100000000 would need ~100 GB: the tensors (16 x 4) say otherwise, so nothing is built.
  const auto wide =
      altered("wide.safetensors", [](auto& st) { st.metadata["hidden"] = "256,100000000"; });
  const std::string err = error_of(wide);
  EXPECT_CONTAINS(err, wide);
  EXPECT_CONTAINS(
      err, "'Q1.0.weight' has shape [16, 4], the metadata (hidden 256,100000000) needs [256, 4]");
  const auto deep = altered("deep.safetensors", [](auto& st) {
    std::string many = "16";
    for (int i = 0; i < 1000; ++i) many += ",16";
    st.metadata["hidden"] = many;
  });
  EXPECT_CONTAINS(error_of(deep), "1001 hidden layers, more than");
  EXPECT_THROW(check_critic_file(wide, spec_), nn::CheckpointError);
}

TEST_F(CriticFile, UnknownTensorsAreRefused) {
  const auto extra = altered("extra.safetensors", [](auto& st) {
    const float v[2] = {1, 2};
    st.add("Q3.0.weight", {2}, v);
  });
  EXPECT_CONTAINS(error_of(extra), "unknown tensor 'Q3.0.weight'");
  EXPECT_THROW(check_critic_file(extra, spec_), nn::CheckpointError);
  DoubleQCritic into(spec_);
  EXPECT_THROW(load_critic(extra, into), nn::CheckpointError);
  EXPECT_NO_THROW(load_critic(path_));
}

}  // namespace
}  // namespace ntk_sac::sac
