// A study: learning compared over seeds, with and without pretraining (docs/studies.md). A study
// file (YAML) names tasks, seeds, the training steps, settings shared by every run and named
// conditions (each a set of settings of sac/settings.h, and optionally a pretraining); it expands
// into runs, one per (task, condition, seed), each an ordinary `ntk_sac train` run directory.
//
// Paired design: within a seed every condition trains with the same seed, so conditions of one
// architecture start from the same initial critic (the agent's, and the one pretraining starts
// from) and see the same environment episodes; the difference between conditions is the effect.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "ntk_sac/sac/config.h"

namespace ntk_sac::study {

/// Algorithm 1 before training (`ntk_sac collect` then `ntk_sac pretrain`); a field left at NaN
/// (or 0 for the counts) comes from the task preset config/tasks/<task>.yaml, then the defaults.
struct Pretraining {
  bool enabled = false;
  int episodes = 100;                    ///< random-policy episodes collected
  double a = 0, b = 0, mu = 0, lr = 0;   ///< 0: the preset's
  int epochs = 0, batch = 0, num_u = 0;  ///< 0: the preset's
  std::string describe() const;          ///< "none" or "episodes 100, epochs 100, lr 1e-08, ..."
};

struct Condition {
  std::string name;
  std::map<std::string, std::string> settings;  ///< setting -> value text (sac/settings.h)
  Pretraining pretraining;
};

struct StudyFile {
  std::string name;
  std::vector<std::string> tasks;
  std::vector<std::uint64_t> seeds;
  std::int64_t steps = 0;
  std::map<std::string, std::string> settings;  ///< shared by every condition
  std::vector<Condition> conditions;
  std::string baseline;  ///< condition the others are compared with (the first if not given)
  /// (condition, reference): further paired differences the report gives, e.g. FFN pretrained
  /// against FFN beside both against the MLP baseline. Reporting only: runs do not depend on it.
  std::vector<std::pair<std::string, std::string>> pairs;
  std::map<std::string, double> thresholds;  ///< per task: return for "steps to threshold"
  std::string text;                          ///< the file as read
};

/// One run of a study: its settings resolved, its place in the study directory.
struct Run {
  std::string id;  ///< task/condition/seedS, also its directory under the study directory
  std::string task, condition;
  std::uint64_t seed = 0;
  sac::TrainConfig config;  ///< out: <study dir>/<id>/train
  Pretraining pretraining;
};

/// Reads and checks a study file: unknown keys, settings or tasks, bad values, conditions that
/// differ only by name; the error names the key and its line. Throws std::invalid_argument.
StudyFile parse_study(const std::string& text, const std::string& source = "study file");
StudyFile load_study(const std::string& path);

/// Every run (tasks x seeds x conditions, in that order: whole pairs first), its directory under
/// `dir`.
std::vector<Run> expand(const StudyFile& study, const std::string& dir);

/// Makes `dir` the study's directory: creates it and records the file (study.yaml), or checks
/// that the one recorded there is the same study; throws std::invalid_argument otherwise.
void claim_directory(const StudyFile& study, const std::string& dir);

}  // namespace ntk_sac::study
