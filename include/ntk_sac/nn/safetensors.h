// Checkpoints in the safetensors format (docs/checkpoints.md): an 8-byte little-endian header
// length N, N bytes of JSON {"name": {"dtype", "shape", "data_offsets"}, "__metadata__": {...}},
// then the raw little-endian tensor data. Tensor names and shapes are those of the PyTorch modules
// the networks mirror, so `load_state_dict` takes them.
#pragma once

#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "ntk_sac/nn/network.h"

namespace ntk_sac::nn {

/// A checkpoint that cannot be read or does not fit: the message names the file and the problem.
struct CheckpointError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

enum class DType { kF32, kF64, kU8 };

struct Tensor {
  DType dtype = DType::kF32;
  std::vector<std::int64_t> shape;
  std::vector<unsigned char> bytes;  ///< little-endian element data
  std::size_t numel() const;
};

class SafeTensors {
 public:
  std::map<std::string, std::string> metadata;  ///< "__metadata__": string values only
  std::string source;                           ///< file it was read from (for messages)

  void add(const std::string& name, const std::vector<std::int64_t>& shape, const float* data);
  void add(const std::string& name, const std::vector<std::int64_t>& shape, const double* data);
  /// Bytes (U8), e.g. 8-bit frames; read back only as bytes.
  void add(const std::string& name, const std::vector<std::int64_t>& shape,
           const std::uint8_t* data);
  void read(const std::string& name, const std::vector<std::int64_t>& shape,
            std::uint8_t* dst) const;
  bool contains(const std::string& name) const { return tensors_.count(name) != 0; }
  const std::map<std::string, Tensor>& tensors() const { return tensors_; }
  /// Copies tensor `name` into dst (converting F64 <-> F32), checking it exists with `shape`.
  template <typename T>
  void read(const std::string& name, const std::vector<std::int64_t>& shape, T* dst) const;
  /// metadata[key], or a CheckpointError naming the file and the key.
  const std::string& meta(const std::string& key) const;

  /// Every parameter of `net` under `prefix`, e.g. "Q1." -> "Q1.0.weight".
  template <typename T>
  void add_network(const Network<T>& net, const std::string& prefix);
  /// Loads every parameter of `net` from tensors under `prefix`; names and shapes must match, no
  /// other tensor may be under `prefix`, and every value must be finite (the error names the
  /// tensor and the index).
  template <typename T>
  void read_network(Network<T>& net, const std::string& prefix) const;

 private:
  friend SafeTensors parse_safetensors(const std::string& file, const std::string& source);
  std::map<std::string, Tensor> tensors_;
};

/// Writes atomically: a temporary file in the same directory, flushed, then renamed over `path`,
/// so an interrupted save never destroys the previous checkpoint.
void save_safetensors(const std::string& path, const SafeTensors& st);
/// Reads and validates a file by the format's rules: a regular file (never a FIFO or device);
/// a header that starts with '{' and is padded with spaces only; unique keys; F32/F64 tensors
/// whose shapes and data_offsets are non-negative JSON integers, whose byte counts fit, and whose
/// offsets tile the data section exactly (in offset order, no gap, no overlap); only dtype,
/// shape and data_offsets per tensor; string metadata. Throws CheckpointError naming the file
/// and what is wrong.
SafeTensors load_safetensors(const std::string& path);
/// The same checks on a file's bytes; `source` names it in errors.
SafeTensors parse_safetensors(const std::string& file, const std::string& source);

}  // namespace ntk_sac::nn
