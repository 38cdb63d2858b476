// Algorithm 1: unsupervised pretraining of both heads of a double critic by plain SGD ascent on
// J_SUR (or the exact Eq. 9), with progress per epoch and the NTK metrics before and after. The
// library entry point for the CLI (`ntk_sac pretrain`) and the ROS pretraining node alike.
#pragma once

#include <atomic>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "ntk_sac/pretrain/critic_io.h"
#include "ntk_sac/pretrain/experience.h"
#include "ntk_sac/pretrain/ntk.h"
#include "ntk_sac/pretrain/pixel_experience.h"
#include "ntk_sac/sac/config.h"

namespace ntk_sac::pretrain {

enum class Objective { kSurrogate, kExact };
/// Precision of the pretraining arithmetic: kAuto picks double when mu < 1e-4 (test_pretrain's
/// FiniteDifferenceAccuracy measures why), float otherwise.
enum class Precision { kAuto, kFloat, kDouble };

Objective parse_objective(const std::string& s);  ///< "surrogate" | "exact"
Precision parse_precision(const std::string& s);  ///< "auto" | "float" | "double"
std::string to_string(Objective o);
std::string to_string(Precision p);

struct PretrainConfig {
  // Objective (Table A.1 / section 4.1 defaults: mu 1e-4, a = b = 1, lambda 1e-6, 100 epochs).
  double a = 1;
  double b = 1;
  double mu = 1e-4;
  double lr = 1e-6;  ///< lambda: theta <- theta + lambda grad J
  int epochs = 100;
  /// Not given by the paper: 1024, pytorch_sac's SAC batch.
  int batch = 1024;
  int num_u = 1;  ///< U draws averaged per step (the paper: 1)
  std::uint64_t seed = 0;
  Objective objective = Objective::kSurrogate;
  Precision precision = Precision::kAuto;
  // Critic (ignored when init_path is set: the file's architecture is used).
  std::vector<int> hidden{1024, 1024};
  nn::ActivationKind activation = nn::ActivationKind::kReLU;
  std::string init_path;  ///< start from this critic instead of a fresh initialisation
  // NTK probe: probe_n state-action pairs sampled with probe_seed across the whole experience
  // (probe_seed < 0: the first probe_n, consecutive steps of one episode), as `ntk_sac ntk --n
  // probe_n --shuffle probe_seed` computes them.
  int probe_n = 64;
  std::int64_t probe_seed = 0;
  /// Saved after the initialisation and after every epoch (atomically), so a diverged or
  /// cancelled run leaves its last finite epoch. Empty: not saved.
  std::string out_path;
  std::string task;                             ///< expected task; empty: the experience's
  std::map<std::string, std::string> metadata;  ///< extra metadata written to the checkpoint

  /// Throws std::invalid_argument naming the first bad value.
  void validate() const;
  bool use_double() const;
};

/// Table A.1's presets and the rest, from config/tasks/<task>.yaml (keys mu, a, b, lr, epochs,
/// batch, num_u). Only the keys present are applied. Returns false if there is no file for `task`;
/// throws std::invalid_argument (naming the file) for one that cannot be read or has another key,
/// and for a `task` that is not a task name (tasks::is_task_name: never a path).
bool apply_task_preset(const std::string& task, PretrainConfig& config,
                       const std::string& config_dir = {});
/// The preset file's text applied to `config` (as apply_task_preset; `source` names it in errors).
void apply_preset_text(const std::string& text, const std::string& source, PretrainConfig& config);

/// The hyperparameters a caller gives explicitly (a flag of `ntk_sac pretrain`, a field of the
/// PretrainCritic service): set ones are used as they are, 0 included.
struct ExplicitHyperparameters {
  std::optional<double> a, b, mu, lr;
  std::optional<int> epochs, batch, num_u;
};

/// The one precedence rule of `ntk_sac pretrain` and pretrain_node: for each of a, b, mu, lr,
/// epochs, batch and num_u, the explicit value, else the task preset's (if use_preset and
/// config/tasks/<task>.yaml has the key), else PretrainConfig's default. Sets only those seven
/// fields of `config`. Returns whether a preset file was read; throws as apply_task_preset().
bool resolve_hyperparameters(const std::string& task, const ExplicitHyperparameters& given,
                             PretrainConfig& config, bool use_preset = true,
                             const std::string& config_dir = {});
/// Where presets are read from (sac/config.h).
using sac::config_directory;

struct HeadStats {
  double j = 0;              ///< mean objective over the epoch's steps
  double mean_diagonal = 0;  ///< of the NTK on the probe batch at the epoch's end
  double mean_abs_off_diagonal = 0;
};

struct EpochProgress {
  int epoch = 0;  ///< 1-based; 0 = the initial critic
  int epochs = 0;
  std::int64_t steps = 0;  ///< SGD steps so far, per head
  double seconds = 0;      ///< since the start
  std::array<HeadStats, 2> heads;
};

struct PretrainResult {
  enum class Status { kDone, kDiverged, kCancelled };
  Status status = Status::kDone;
  std::string message;
  std::array<NtkMetrics, 2> before, after;  ///< per head, on the probe batch
  /// The NTK of each head on the probe batch (as saved, float32) before and after: what
  /// `ntk_sac ntk --critic <file> --n probe_n` computes on the files; kernel_heatmap() draws them.
  std::array<nn::MatrixD, 2> kernel_before, kernel_after;
  std::vector<EpochProgress> history;
  double seconds = 0;
  std::int64_t steps = 0;           ///< SGD steps of both heads together
  std::int64_t steps_per_head = 0;  ///< SGD steps of each head in the epochs completed
  std::string checkpoint;           ///< out_path if written
  PretrainConfig config;            ///< as run (architecture of an init file filled in)
  std::int64_t pairs = 0;
  std::string probe;  ///< how the probe was chosen (describe_probe), e.g. "random 64 of 10000 ..."
  bool ok() const { return status == Status::kDone; }
};

using ProgressCallback = std::function<void(const EpochProgress&)>;

/// Pretrains both heads independently (own initialisation, own U draws, own minibatch order).
/// Throws std::invalid_argument for a bad config, an init file that cannot be read or is not a
/// valid critic file, or an experience that does not fit the critic (before any work);
/// nn::CheckpointError for an unwritable output.
/// Divergence (a non-finite objective, gradient or parameter) and cancellation are reported in
/// the result; the last finite epoch is then what out_path holds.
PretrainResult pretrain(const Experience& experience, const PretrainConfig& config,
                        const ProgressCallback& progress = {},
                        const std::atomic<bool>* cancel = nullptr);

/// Algorithm 1 on SAC+AE's pixel critic (pixel_critic.h) over all its parameters, encoder
/// included: per minibatch of pairs one SGD ascent step on J_SUR = J_1 + J_2 with one U over
/// every parameter (the heads share the encoder, so they step together; J_k is each head's
/// Eq. 12). config.hidden gives the ReLU Q trunks (SAC-AE's; activation must be relu), the
/// encoder is SAC-AE's with the experience's frame stack and image size; init_path must be a
/// pixel critic of that architecture; the NTK probe is that of pixel_ntk(). HeadStats::j is J_k.
/// Throws std::invalid_argument before any work as pretrain() does, and for a state critic as
/// init_path, the exact objective or another activation.
PretrainResult pretrain_pixels(const PixelExperience& experience, const PretrainConfig& config,
                               const ProgressCallback& progress = {},
                               const std::atomic<bool>* cancel = nullptr);

nlohmann::json to_json(const NtkMetrics& m);
nlohmann::json to_json(const PretrainConfig& c);
nlohmann::json to_json(const PretrainResult& r);

}  // namespace ntk_sac::pretrain
