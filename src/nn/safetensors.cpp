#include "ntk_sac/nn/safetensors.h"

#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace ntk_sac::nn {
namespace {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "safetensors data is little-endian");

std::size_t element_size(DType d) { return d == DType::kF32 ? 4 : 8; }
const char* dtype_name(DType d) { return d == DType::kF32 ? "F32" : "F64"; }

std::string shape_string(const std::vector<std::int64_t>& shape) {
  std::string s = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

std::size_t count(const std::vector<std::int64_t>& shape) {
  std::size_t n = 1;
  for (auto d : shape) n *= std::size_t(d);
  return n;
}

template <typename T>
void add_tensor(std::map<std::string, Tensor>& tensors, const std::string& name,
                const std::vector<std::int64_t>& shape, const T* data, DType dtype) {
  Tensor t;
  t.dtype = dtype;
  t.shape = shape;
  t.bytes.resize(count(shape) * sizeof(T));
  std::memcpy(t.bytes.data(), data, t.bytes.size());
  tensors[name] = std::move(t);
}

[[noreturn]] void fail(const std::string& file, const std::string& what) {
  throw CheckpointError(file + ": " + what);
}

}  // namespace

std::size_t Tensor::numel() const { return count(shape); }

void SafeTensors::add(const std::string& name, const std::vector<std::int64_t>& shape,
                      const float* data) {
  add_tensor(tensors_, name, shape, data, DType::kF32);
}

void SafeTensors::add(const std::string& name, const std::vector<std::int64_t>& shape,
                      const double* data) {
  add_tensor(tensors_, name, shape, data, DType::kF64);
}

template <typename T>
void SafeTensors::read(const std::string& name, const std::vector<std::int64_t>& shape,
                       T* dst) const {
  auto it = tensors_.find(name);
  if (it == tensors_.end()) fail(source, "tensor '" + name + "' is missing");
  const Tensor& t = it->second;
  if (t.shape != shape)
    fail(source, "tensor '" + name + "' has shape " + shape_string(t.shape) + ", expected " +
                     shape_string(shape));
  const std::size_t n = t.numel();
  if (t.dtype == DType::kF32) {
    const auto* src = reinterpret_cast<const float*>(t.bytes.data());
    for (std::size_t i = 0; i < n; ++i) dst[i] = T(src[i]);
  } else {
    const auto* src = reinterpret_cast<const double*>(t.bytes.data());
    for (std::size_t i = 0; i < n; ++i) dst[i] = T(src[i]);
  }
}

const std::string& SafeTensors::meta(const std::string& key) const {
  auto it = metadata.find(key);
  if (it == metadata.end()) fail(source, "metadata key '" + key + "' is missing");
  return it->second;
}

template <typename T>
void SafeTensors::add_network(const Network<T>& net, const std::string& prefix) {
  const auto params = net.parameters();
  for (const auto& p : net.named_parameters(prefix)) add(p.name, p.shape, params.data() + p.offset);
}

template <typename T>
void SafeTensors::read_network(Network<T>& net, const std::string& prefix) const {
  auto params = net.parameters();
  std::size_t expected = 0;
  for (const auto& p : net.named_parameters(prefix)) {
    read(p.name, p.shape, params.data() + p.offset);
    ++expected;
  }
  std::size_t present = 0;
  for (const auto& [name, t] : tensors_)
    if (name.compare(0, prefix.size(), prefix) == 0) ++present;
  if (present != expected)
    fail(source, std::to_string(present) + " tensors under '" + prefix + "', the network has " +
                     std::to_string(expected));
}

void save_safetensors(const std::string& path, const SafeTensors& st) {
  nlohmann::json header = nlohmann::json::object();
  if (!st.metadata.empty()) header["__metadata__"] = st.metadata;
  std::size_t offset = 0;
  for (const auto& [name, t] : st.tensors()) {
    header[name] = {{"dtype", dtype_name(t.dtype)},
                    {"shape", t.shape},
                    {"data_offsets", {offset, offset + t.bytes.size()}}};
    offset += t.bytes.size();
  }
  std::string text = header.dump();
  text.append((8 - text.size() % 8) % 8, ' ');  // the format pads the header to 8 bytes
  const std::uint64_t length = text.size();

  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) fail(path, std::string("cannot write (") + std::strerror(errno) + ")");
    out.write(reinterpret_cast<const char*>(&length), 8);
    out.write(text.data(), std::streamsize(text.size()));
    for (const auto& [name, t] : st.tensors())
      out.write(reinterpret_cast<const char*>(t.bytes.data()), std::streamsize(t.bytes.size()));
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      fail(path, "write failed (disk full?)");
    }
  }
  // Data must be on disk before the rename makes it the checkpoint.
  if (int fd = ::open(tmp.c_str(), O_RDONLY); fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(tmp.c_str());
    fail(path, "cannot replace (" + why + ")");
  }
}

SafeTensors load_safetensors(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) fail(path, std::string("cannot open (") + std::strerror(errno) + ")");
  const std::uint64_t file_size = std::uint64_t(in.tellg());
  in.seekg(0);
  std::uint64_t length = 0;
  if (file_size < 8 || !in.read(reinterpret_cast<char*>(&length), 8))
    fail(path, "truncated: shorter than the 8-byte header length");
  if (length > file_size - 8)
    fail(path, "truncated or not a safetensors file: header of " + std::to_string(length) +
                   " bytes in a file of " + std::to_string(file_size));
  std::string text(length, '\0');
  in.read(text.data(), std::streamsize(length));
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    fail(path, std::string("corrupted header (not JSON): ") + e.what());
  }
  if (!header.is_object()) fail(path, "corrupted header: not a JSON object");

  const std::uint64_t data_size = file_size - 8 - length;
  std::vector<unsigned char> data(data_size);
  in.read(reinterpret_cast<char*>(data.data()), std::streamsize(data_size));
  if (!in) fail(path, "read error in the tensor data");

  SafeTensors st;
  st.source = path;
  std::uint64_t covered = 0;
  for (const auto& [name, entry] : header.items()) {
    if (name == "__metadata__") {
      for (const auto& [k, v] : entry.items()) {
        if (!v.is_string()) fail(path, "metadata '" + k + "' is not a string");
        st.metadata[k] = v.get<std::string>();
      }
      continue;
    }
    try {
      const std::string dtype = entry.at("dtype").get<std::string>();
      DType d;
      if (dtype == "F32")
        d = DType::kF32;
      else if (dtype == "F64")
        d = DType::kF64;
      else
        fail(path, "tensor '" + name + "' has unsupported dtype " + dtype);
      Tensor t;
      t.dtype = d;
      t.shape = entry.at("shape").get<std::vector<std::int64_t>>();
      for (auto dim : t.shape)
        if (dim < 0) fail(path, "tensor '" + name + "' has a negative dimension");
      const auto offsets = entry.at("data_offsets").get<std::vector<std::uint64_t>>();
      if (offsets.size() != 2 || offsets[0] > offsets[1])
        fail(path, "tensor '" + name + "' has bad data_offsets");
      if (offsets[1] > data_size)
        fail(path, "truncated: tensor '" + name + "' ends at byte " + std::to_string(offsets[1]) +
                       " of a data section of " + std::to_string(data_size));
      if (offsets[1] - offsets[0] != t.numel() * element_size(d))
        fail(path, "tensor '" + name + "' of shape " + shape_string(t.shape) + " " + dtype +
                       " needs " + std::to_string(t.numel() * element_size(d)) + " bytes, has " +
                       std::to_string(offsets[1] - offsets[0]));
      t.bytes.assign(data.begin() + std::ptrdiff_t(offsets[0]),
                     data.begin() + std::ptrdiff_t(offsets[1]));
      covered += t.bytes.size();
      if (d == DType::kF32)
        st.add(name, t.shape, reinterpret_cast<const float*>(t.bytes.data()));
      else
        st.add(name, t.shape, reinterpret_cast<const double*>(t.bytes.data()));
    } catch (const nlohmann::json::exception& e) {
      fail(path, "corrupted header entry '" + name + "': " + e.what());
    }
  }
  if (covered != data_size)
    fail(path, "corrupted: tensors cover " + std::to_string(covered) + " of " +
                   std::to_string(data_size) + " data bytes");
  return st;
}

template void SafeTensors::read<float>(const std::string&, const std::vector<std::int64_t>&,
                                       float*) const;
template void SafeTensors::read<double>(const std::string&, const std::vector<std::int64_t>&,
                                        double*) const;
template void SafeTensors::add_network<float>(const Network<float>&, const std::string&);
template void SafeTensors::add_network<double>(const Network<double>&, const std::string&);
template void SafeTensors::read_network<float>(Network<float>&, const std::string&) const;
template void SafeTensors::read_network<double>(Network<double>&, const std::string&) const;

}  // namespace ntk_sac::nn
