// The settings of a SAC training run, each described once (name, default, help, check). A run's
// config.yaml, the options of `ntk_sac train`, agent_node's ROS parameters and docs/settings.md
// (`ntk_sac settings --markdown`) all come from this one table.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ntk_sac/sac/config.h"

namespace ntk_sac::sac {

struct Setting {
  std::string name;   ///< YAML key and ROS parameter; the CLI option is --name with dashes
  std::string alias;  ///< a shorter CLI option (without dashes), or empty
  std::string kind;   ///< integer, number, flag, text, widths, activation or pair
  std::string help;
  bool agent = false;      ///< a setting of SacConfig (the agent), not of the run around it
  bool resumable = false;  ///< may differ when a run is resumed (steps, threads, out, progress)
  std::function<std::string(const TrainConfig&)> get;           ///< the value as text
  std::function<void(TrainConfig&, const std::string&)> parse;  ///< throws invalid_argument
  std::function<std::string(const TrainConfig&)> check;         ///< what is wrong, or "" when valid

  std::string option() const;        ///< --name-with-dashes
  std::string default_text() const;  ///< get() of a default TrainConfig
  /// Parses `value` into `config`; the error names the setting and the value.
  void set(TrainConfig& config, const std::string& value) const;
};

/// Every setting, in the order of config.yaml.
const std::vector<Setting>& train_settings();
/// The setting called `name` (or its alias; dashes count as underscores); throws
/// std::invalid_argument naming it and listing the settings.
const Setting& find_setting(const std::string& name);

/// FFN's Fourier-feature scale for `task`: `fourier: {scale: ...}` in config/tasks/<task>.yaml
/// (config_directory()), if the file has one; std::invalid_argument naming a file that cannot be
/// read or holds a bad scale.
std::optional<double> fourier_scale_preset(const std::string& task);
/// Replaces the scales that are auto and used: fourier_scale by the task's preset (an
/// invalid_argument naming the task when it has none), actor_fourier_scale by fourier_scale. A
/// training run does it before building its agent, a study for each of its runs.
void resolve_fourier_scales(TrainConfig& config);

/// The action repeat of pixel runs on `task` (PlaNet's protocol): `pixels: {action_repeat: N}` in
/// config/tasks/<task>.yaml, if the file has one; std::invalid_argument naming a bad file.
std::optional<int> pixel_action_repeat_preset(const std::string& task);
/// Replaces action_repeat 0 (auto): 1 for a state run, the task's preset for a pixel run (an
/// invalid_argument naming the task when it has none). Before a task is made for the run.
void resolve_action_repeat(TrainConfig& config);

/// The settings as a markdown table (docs/settings.md): name, CLI option, default, help.
std::string settings_markdown();

}  // namespace ntk_sac::sac
