#include "ntk_sac/nn/safetensors.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "ntk_sac/support/files.h"

namespace ntk_sac::nn {
namespace {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "safetensors data is little-endian");

std::size_t element_size(DType d) { return d == DType::kU8 ? 1 : d == DType::kF32 ? 4 : 8; }
const char* dtype_name(DType d) {
  return d == DType::kU8 ? "U8" : d == DType::kF32 ? "F32" : "F64";
}

std::string shape_string(const std::vector<std::int64_t>& shape) {
  std::string s = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

std::size_t count(const std::vector<std::int64_t>& shape) {
  std::size_t n = 1;
  for (auto d : shape)
    if (d < 0 || __builtin_mul_overflow(n, std::size_t(d), &n))
      throw CheckpointError("tensor shape " + shape_string(shape) + " is too large");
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

void SafeTensors::add(const std::string& name, const std::vector<std::int64_t>& shape,
                      const std::uint8_t* data) {
  add_tensor(tensors_, name, shape, data, DType::kU8);
}

void SafeTensors::read(const std::string& name, const std::vector<std::int64_t>& shape,
                       std::uint8_t* dst) const {
  auto it = tensors_.find(name);
  if (it == tensors_.end()) fail(source, "tensor '" + name + "' is missing");
  const Tensor& t = it->second;
  if (t.dtype != DType::kU8 || t.shape != shape)
    fail(source, "tensor '" + name + "' is " + dtype_name(t.dtype) + " " + shape_string(t.shape) +
                     ", expected U8 " + shape_string(shape));
  std::memcpy(dst, t.bytes.data(), t.bytes.size());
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
  if (t.dtype == DType::kU8)
    fail(source, "tensor '" + name + "' is U8 (bytes), expected floating point");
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
    T* values = params.data() + p.offset;
    read(p.name, p.shape, values);
    // After the conversion: an F64 value beyond float's range is inf in a float network.
    for (std::size_t i = 0; i < p.size; ++i)
      if (!std::isfinite(values[i]))
        fail(source, "tensor '" + p.name + "' has a non-finite value (" +
                         std::to_string(values[i]) + ") at index " + std::to_string(i) + " (of " +
                         std::to_string(p.size) + ", row-major)");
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

namespace {

// A non-negative JSON integer (not 2.0, not "2"), or a CheckpointError naming what it is.
std::uint64_t json_count(const std::string& path, const std::string& what,
                         const nlohmann::json& v) {
  if (!v.is_number_unsigned())
    fail(path, what + " is " + v.dump() + ", not a non-negative integer");
  return v.get<std::uint64_t>();
}

struct Entry {
  std::string name;
  Tensor tensor;  // bytes still empty
  std::uint64_t begin = 0, end = 0;
};

Entry parse_entry(const std::string& path, const std::string& name, const nlohmann::json& j,
                  std::uint64_t data_size) {
  const std::string where = "tensor '" + name + "'";
  if (!j.is_object()) fail(path, where + " is not an object");
  for (const auto& [field, value] : j.items())
    if (field != "dtype" && field != "shape" && field != "data_offsets")
      fail(path, where + " has an unknown field '" + field + "'");
  if (!j.contains("dtype") || !j.contains("shape") || !j.contains("data_offsets"))
    fail(path, where + " needs dtype, shape and data_offsets");
  Entry e;
  e.name = name;
  const auto& dtype = j.at("dtype");
  if (dtype == "F32")
    e.tensor.dtype = DType::kF32;
  else if (dtype == "F64")
    e.tensor.dtype = DType::kF64;
  else if (dtype == "U8")
    e.tensor.dtype = DType::kU8;
  else
    fail(path, where + " has unsupported dtype " + dtype.dump() + " (F32, F64 or U8)");
  const auto& shape = j.at("shape");
  if (!shape.is_array()) fail(path, where + " has a shape that is not a list");
  std::uint64_t bytes = element_size(e.tensor.dtype);
  bool too_large = false;
  for (std::size_t i = 0; i < shape.size(); ++i) {
    const std::uint64_t dim = json_count(path, where + " dimension " + std::to_string(i), shape[i]);
    if (dim > std::uint64_t(INT64_MAX)) too_large = true;
    too_large = __builtin_mul_overflow(bytes, dim, &bytes) || too_large;
    e.tensor.shape.push_back(std::int64_t(std::min<std::uint64_t>(dim, INT64_MAX)));
  }
  // A product that overflows (or exceeds the file) has no bytes to back it, zero or not.
  if (too_large || bytes > data_size)
    fail(path, where + " of shape " + shape_string(e.tensor.shape) +
                   " is too large for the data section of " + std::to_string(data_size) + " bytes");
  const auto& offsets = j.at("data_offsets");
  if (!offsets.is_array() || offsets.size() != 2)
    fail(path, where + " has data_offsets that are not [begin, end]");
  e.begin = json_count(path, where + " data_offsets[0]", offsets[0]);
  e.end = json_count(path, where + " data_offsets[1]", offsets[1]);
  if (e.begin > e.end) fail(path, where + " has bad data_offsets (begin after end)");
  if (e.end > data_size)
    fail(path, "truncated: " + where + " ends at byte " + std::to_string(e.end) +
                   " of a data section of " + std::to_string(data_size));
  if (e.end - e.begin != bytes)
    fail(path, where + " of shape " + shape_string(e.tensor.shape) + " " +
                   dtype.get<std::string>() + " needs " + std::to_string(bytes) + " bytes, has " +
                   std::to_string(e.end - e.begin));
  return e;
}

// nlohmann keeps the last of duplicate keys: refuse them while parsing, at every level.
nlohmann::json parse_header(const std::string& path, const std::string& text) {
  std::vector<std::set<std::string>> keys;  // one set per open object
  auto unique_keys = [&](int, nlohmann::json::parse_event_t event, nlohmann::json& parsed) {
    using E = nlohmann::json::parse_event_t;
    if (event == E::object_start) keys.emplace_back();
    if (event == E::object_end) keys.pop_back();
    if (event == E::key && !keys.back().insert(parsed.get<std::string>()).second)
      fail(path, "corrupted header: key '" + parsed.get<std::string>() + "' appears twice");
    return true;
  };
  try {
    return nlohmann::json::parse(text, unique_keys);
  } catch (const nlohmann::json::exception& e) {
    fail(path, std::string("corrupted header (not JSON): ") + e.what());
  }
}

}  // namespace

SafeTensors load_safetensors(const std::string& path) {
  try {
    return parse_safetensors(support::read_regular_file(path), path);
  } catch (const support::FileError& e) {
    throw CheckpointError(e.what());
  }
}

SafeTensors parse_safetensors(const std::string& file, const std::string& path) {
  const std::uint64_t file_size = file.size();
  std::uint64_t length = 0;
  if (file_size < 8) fail(path, "truncated: shorter than the 8-byte header length");
  std::memcpy(&length, file.data(), 8);
  if (length > file_size - 8)
    fail(path, "truncated or not a safetensors file: header of " + std::to_string(length) +
                   " bytes in a file of " + std::to_string(file_size));
  // The format: a JSON object, UTF-8, starting with '{', padded at the end with spaces only.
  std::string text = file.substr(8, length);
  if (text.empty() || text[0] != '{')
    fail(path,
         "corrupted header (not JSON): does not start with '{' (no byte-order mark or "
         "padding before it)");
  const auto last = text.find_last_not_of(' ');
  if (text[last] != '}')
    fail(path, "corrupted header: padding after the JSON object other than spaces");
  text.resize(last + 1);
  const nlohmann::json header = parse_header(path, text);
  if (!header.is_object()) fail(path, "corrupted header: not a JSON object");

  const std::uint64_t data_size = file_size - 8 - length;
  const char* data = file.data() + 8 + length;
  SafeTensors st;
  st.source = path;
  std::vector<Entry> entries;
  for (const auto& [name, entry] : header.items()) {
    if (name == "__metadata__") {
      if (!entry.is_object()) fail(path, "__metadata__ is not an object");
      for (const auto& [k, v] : entry.items()) {
        if (!v.is_string()) fail(path, "metadata '" + k + "' is not a string");
        st.metadata[k] = v.get<std::string>();
      }
      continue;
    }
    entries.push_back(parse_entry(path, name, entry, data_size));
  }
  // The tensors tile the data section: in offset order, each starts where the last one ended.
  std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
    return a.begin != b.begin ? a.begin < b.begin : a.end < b.end;
  });
  std::uint64_t covered = 0;
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const Entry& e = entries[i];
    if (e.begin < covered)
      fail(path, "corrupted: tensor '" + e.name + "' (bytes " + std::to_string(e.begin) + "-" +
                     std::to_string(e.end) + ") and tensor '" + entries[i - 1].name + "' overlap");
    if (e.begin > covered)
      fail(path, "corrupted: tensor '" + e.name + "' starts at byte " + std::to_string(e.begin) +
                     ", the tensors before it end at byte " + std::to_string(covered));
    covered = e.end;
  }
  if (covered != data_size)
    fail(path, "corrupted: tensors cover " + std::to_string(covered) + " of " +
                   std::to_string(data_size) + " data bytes");
  for (Entry& e : entries) {
    e.tensor.bytes.assign(data + e.begin, data + e.end);
    st.tensors_[e.name] = std::move(e.tensor);
  }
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
