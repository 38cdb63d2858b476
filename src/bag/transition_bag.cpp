#include "ntk_sac/bag/transition_bag.h"

#include <ntk_sac/Transition.h>
#include <ros/serialization.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <optional>
#include <set>

#include "ntk_sac/support/files.h"
#include "ntk_sac/tasks/task.h"

namespace ntk_sac::bag {
namespace {

namespace fs = std::filesystem;
using Msg = ntk_sac::Transition;

const std::string& msg_type() {
  static const std::string t = ros::message_traits::DataType<Msg>::value();
  return t;
}
const std::string& msg_md5() {
  static const std::string m = ros::message_traits::MD5Sum<Msg>::value();
  return m;
}

// Checks each message against the first one read (task and dimensions) and the task's spec.
class Validator {
 public:
  explicit Validator(std::string task) : task_(std::move(task)) {}
  void check(const std::string& bag, std::int64_t index, const Msg& m) {
    auto fail = [&](const std::string& what) {
      throw BagError(bag + ": message " + std::to_string(index) + " " + what);
    };
    if (m.task.empty()) fail("has no task name");
    if (!tasks::is_task_name(m.task))
      fail("is of task '" + m.task + "', which is not a task name (" + tasks::kTaskNameRule + ")");
    if (task_.empty()) task_ = m.task;
    if (m.task != task_)
      fail("is of task '" + m.task + "', expected '" + task_ + "' (" +
           (from_option_ ? "as requested" : "as the first message") + ")");
    if (obs_dim_ < 0) {
      obs_dim_ = int(m.observation.size());
      action_dim_ = int(m.action.size());
      try {
        const auto spec = tasks::task_spec(m.task);
        if (spec.obs_dim != obs_dim_ || spec.action_dim != action_dim_)
          fail("has obs " + std::to_string(obs_dim_) + " and action " +
               std::to_string(action_dim_) + " values, but task " + m.task + " has obs " +
               std::to_string(spec.obs_dim) + " and action " + std::to_string(spec.action_dim));
      } catch (const std::invalid_argument&) {
        // A task this build does not know: only consistency between messages is checked.
      }
      if (obs_dim_ == 0 || action_dim_ == 0) fail("has an empty observation or action");
    }
    if (int(m.observation.size()) != obs_dim_ || int(m.next_observation.size()) != obs_dim_ ||
        int(m.action.size()) != action_dim_)
      fail("has inconsistent dimensions: observation " + std::to_string(m.observation.size()) +
           ", next_observation " + std::to_string(m.next_observation.size()) + ", action " +
           std::to_string(m.action.size()) + "; expected " + std::to_string(obs_dim_) + ", " +
           std::to_string(obs_dim_) + ", " + std::to_string(action_dim_));
    for (float v : m.observation)
      if (!std::isfinite(v)) fail("has a non-finite observation");
    for (float v : m.action)
      if (!std::isfinite(v)) fail("has a non-finite action");
    for (float v : m.next_observation)
      if (!std::isfinite(v)) fail("has a non-finite next_observation");
    if (!std::isfinite(m.reward)) fail("has a non-finite reward");
  }
  void set_requested(bool r) { from_option_ = r; }

 private:
  std::string task_;
  bool from_option_ = false;
  int obs_dim_ = -1, action_dim_ = -1;
};

std::string topics_of(rosbag::Bag& bag) {
  rosbag::View all(bag);
  std::string s;
  for (const auto* c : all.getConnections())
    s += (s.empty() ? "" : ", ") + c->topic + " (" + c->datatype + ")";
  return s.empty() ? "none" : s;
}

void check_connection(const std::string& path, const std::string& topic,
                      const std::string& datatype, const std::string& md5) {
  if (datatype != msg_type())
    throw BagError(path + ": topic " + topic + " carries " + datatype + ", expected " + msg_type());
  if (md5 != "*" && md5 != msg_md5())
    throw BagError(path + ": topic " + topic + " has another definition of " + msg_type() +
                   " (md5 " + md5 + ", this build " + msg_md5() + ")");
}

// ---- The bag v2.0 records, read with bounds on every length --------------------------------

struct Record {
  std::map<std::string, std::string> header;
  const char* begin = nullptr;  // the record's first byte
  const char* data = nullptr;
  std::size_t size = 0;
  bool complete = true;  // false: its data runs past the end of the region
};

std::uint32_t u32(const char* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);  // little-endian on every platform ROS 1 supports
  return v;
}
std::uint64_t u64(const std::string& s) {
  std::uint64_t v = 0;
  std::memcpy(&v, s.data(), std::min<std::size_t>(8, s.size()));
  return v;
}

// Reads the record at `p` within [p, end) and advances `p` past it; nullopt if even its header is
// cut off or malformed (a field without '=').
std::optional<Record> read_record(const char*& p, const char* end) {
  const auto avail = std::size_t(end - p);
  if (avail < 4) return std::nullopt;
  const std::size_t hlen = u32(p);
  if (avail < 8 + hlen) return std::nullopt;
  Record r;
  r.begin = p;
  for (const char *f = p + 4, *fend = p + 4 + hlen; f < fend;) {
    if (fend - f < 4) return std::nullopt;
    const std::size_t flen = u32(f);
    if (std::size_t(fend - f - 4) < flen) return std::nullopt;
    const std::string field(f + 4, flen);
    const auto eq = field.find('=');
    if (eq == std::string::npos) return std::nullopt;
    r.header[field.substr(0, eq)] = field.substr(eq + 1);
    f += 4 + flen;
  }
  const std::size_t dlen = u32(p + 4 + hlen);
  r.data = p + 8 + hlen;
  r.size = std::min(dlen, avail - 8 - hlen);
  r.complete = r.size == dlen;
  p = r.data + r.size;
  return r;
}

int op_of(const Record& r) {
  const auto it = r.header.find("op");
  return it == r.header.end() || it->second.size() != 1 ? -1
                                                        : static_cast<unsigned char>(it->second[0]);
}
constexpr int kMessageOp = 0x02, kFileHeaderOp = 0x03, kIndexOp = 0x04, kChunkOp = 0x05,
              kChunkInfoOp = 0x06, kConnectionOp = 0x07;

// A header field of exactly `bytes` bytes (a binary integer), or nullopt.
std::optional<std::string> binary_field(const Record& r, const char* name, std::size_t bytes) {
  const auto it = r.header.find(name);
  if (it == r.header.end() || it->second.size() != bytes) return std::nullopt;
  return it->second;
}

// The fields of a connection record's data (itself a record header: topic, type, md5sum, ...).
std::optional<std::map<std::string, std::string>> connection_fields(const Record& r) {
  std::string wrapped(8 + r.size, '\0');
  const auto len = std::uint32_t(r.size);
  std::memcpy(wrapped.data(), &len, 4);
  std::memcpy(wrapped.data() + 4, r.data, r.size);
  const char* p = wrapped.data();
  const auto fields = read_record(p, wrapped.data() + wrapped.size());
  if (!fields) return std::nullopt;
  return fields->header;
}

// ---- Messages, decoded with every length bounded by the bytes left in the message -----------

// Walks the serialized ntk_sac/Transition layout; "" if every length fits, else what does not.
std::string layout_problem(const std::uint8_t* p, std::size_t size) {
  std::size_t left = size;
  std::string problem;
  auto take = [&](std::size_t n) {
    if (!problem.empty()) return false;
    if (n > left) return false;
    p += n;
    left -= n;
    return true;
  };
  auto fixed = [&](const char* what, std::size_t n) {
    if (!take(n) && problem.empty())
      problem = std::string(what) + " cut off (" + std::to_string(left) + " bytes left)";
  };
  auto array = [&](const char* what, std::size_t element) {
    if (!problem.empty()) return;
    if (left < 4) return fixed(what, 4);
    std::uint32_t n = 0;
    std::memcpy(&n, p, 4);
    take(4);
    if (std::uint64_t(n) * element > left)
      problem = std::string(what) + " of " + std::to_string(n) + " " +
                (element == 1 ? "bytes" : "values") + " in the " + std::to_string(left) +
                " bytes left of the message";
    else
      take(std::size_t(n) * element);
  };
  fixed("header", 12);  // seq, stamp
  array("frame_id", 1);
  array("task", 1);
  fixed("episode and step", 8);
  array("observation", 4);
  array("action", 4);
  fixed("reward", 8);
  array("next_observation", 4);
  fixed("terminal and truncated", 2);
  if (problem.empty() && left != 0) problem = std::to_string(left) + " bytes after the last field";
  return problem;
}

// Decodes a message; throws std::runtime_error saying what is damaged.
Msg decode(const std::uint8_t* p, std::size_t size) {
  const std::string problem = layout_problem(p, size);
  if (!problem.empty()) throw std::runtime_error("a damaged message: " + problem);
  Msg m;
  ros::serialization::IStream s(const_cast<std::uint8_t*>(p), std::uint32_t(size));
  ros::serialization::deserialize(s, m);
  return m;
}

// ---- Checking a bag's structure before rosbag reads it ----------------------------------------
//
// rosbag trusts the file: offsets in a damaged index take it out of its buffers (a segfault).
// So every record is walked here with bounds first, and the index is checked against what is
// really in the file: the chunk infos name the chunks there are, each chunk's index records
// follow it, and every message offset they give is the start of a message record in the chunk.
// Only a bag that passes is opened with rosbag; any other goes to the recovery scan.

constexpr std::size_t kMaxChunkBytes = std::size_t(1) << 30;

struct ChunkSeen {
  bool compressed = false;
  std::size_t uncompressed = 0;
  std::set<std::uint32_t> message_offsets;  // uncompressed chunks: where its messages start
  std::map<std::uint32_t, std::uint32_t> index_counts;  // conn -> messages its index records list
};

// "" if rosbag can be given the bag, else the first problem found.
std::string structure_problem(const char* file, const char* end) {
  const char* p = file + 13;
  const auto head = read_record(p, end);
  if (!head || !head->complete || op_of(*head) != kFileHeaderOp) return "a damaged file header";
  const auto index_pos = binary_field(*head, "index_pos", 8);
  const auto conn_count = binary_field(*head, "conn_count", 4);
  const auto chunk_count = binary_field(*head, "chunk_count", 4);
  if (!index_pos || !conn_count || !chunk_count) return "a damaged file header";
  const std::uint64_t index_at = u64(*index_pos);
  if (index_at == 0) return "no index (the bag was not closed)";
  if (index_at < std::uint64_t(p - file) || index_at > std::uint64_t(end - file))
    return "an index position outside the file";
  const char* index = file + index_at;

  std::set<std::uint32_t> connections;
  auto connection = [&](const Record& r) {
    const auto id = binary_field(r, "conn", 4);
    const auto fields = connection_fields(r);
    if (!id || !r.header.count("topic") || !fields || !fields->count("type") ||
        !fields->count("md5sum"))
      return false;
    connections.insert(u32(id->data()));
    return true;
  };
  std::set<std::uint32_t> indexed;            // connections the index records name
  std::map<std::uint64_t, ChunkSeen> chunks;  // by file offset
  ChunkSeen* last_chunk = nullptr;
  while (p < index) {
    const auto r = read_record(p, index);
    if (!r || !r->complete) return "a record cut off before the index";
    const int op = op_of(*r);
    if (op == kConnectionOp) {
      if (!connection(*r)) return "a damaged connection record";
      last_chunk = nullptr;  // a chunk's index records follow it directly
    } else if (op == kChunkOp) {
      const auto size = binary_field(*r, "size", 4);
      const auto compression = r->header.find("compression");
      if (!size || compression == r->header.end()) return "a damaged chunk header";
      ChunkSeen& c = chunks[std::uint64_t(r->begin - file)];
      c.uncompressed = u32(size->data());
      c.compressed = compression->second != "none";
      // rosbag allocates the uncompressed size before it decompresses.
      if (c.compressed && c.uncompressed > kMaxChunkBytes)
        return "a compressed chunk of " + std::to_string(c.uncompressed) + " bytes";
      if (!c.compressed) {
        if (c.uncompressed != r->size) return "a chunk whose size disagrees with its data";
        for (const char* q = r->data; q < r->data + r->size;) {
          const auto offset = std::uint32_t(q - r->data);
          const auto inner = read_record(q, r->data + r->size);
          if (!inner || !inner->complete) return "a record cut off inside a chunk";
          const int inner_op = op_of(*inner);
          if (inner_op == kConnectionOp) {
            if (!connection(*inner)) return "a damaged connection record";
          } else if (inner_op == kMessageOp) {
            const auto id = binary_field(*inner, "conn", 4);
            if (!id || !binary_field(*inner, "time", 8) || !connections.count(u32(id->data())))
              return "a damaged message record";
            c.message_offsets.insert(offset);
          } else {
            return "a record of op " + std::to_string(inner_op) + " inside a chunk";
          }
        }
      }
      last_chunk = &c;
    } else if (op == kIndexOp) {
      const auto ver = binary_field(*r, "ver", 4);
      const auto id = binary_field(*r, "conn", 4);
      const auto count = binary_field(*r, "count", 4);
      if (!last_chunk || !ver || u32(ver->data()) != 1 || !id || !count ||
          std::uint64_t(u32(count->data())) * 12 != r->size)
        return "a damaged index record";
      indexed.insert(u32(id->data()));  // its connection may be inside a compressed chunk
      for (std::size_t i = 0; i < r->size; i += 12) {
        const std::uint32_t offset = u32(r->data + i + 8);
        if (last_chunk->compressed ? offset >= last_chunk->uncompressed
                                   : !last_chunk->message_offsets.count(offset))
          return "an index record pointing outside its chunk's messages";
      }
      if (!last_chunk->index_counts.emplace(u32(id->data()), u32(count->data())).second)
        return "two index records of one connection after a chunk";
    } else {
      return "a record of op " + std::to_string(op) + " before the index";
    }
  }
  if (p != index) return "an index position inside a record";
  std::uint32_t conns_left = u32(conn_count->data()), chunks_left = u32(chunk_count->data());
  if (chunks_left != chunks.size()) return "a chunk count that disagrees with the chunks";
  while (p < end) {
    const auto r = read_record(p, end);
    if (!r || !r->complete) return "a record cut off in the index";
    const int op = op_of(*r);
    if (op == kConnectionOp && conns_left > 0 && chunks_left == chunks.size()) {
      if (!connection(*r)) return "a damaged connection record in the index";
      --conns_left;
    } else if (op == kChunkInfoOp && chunks_left > 0) {
      const auto ver = binary_field(*r, "ver", 4);
      const auto pos = binary_field(*r, "chunk_pos", 8);
      const auto count = binary_field(*r, "count", 4);
      if (!ver || u32(ver->data()) != 1 || !pos || !binary_field(*r, "start_time", 8) ||
          !binary_field(*r, "end_time", 8) || !count ||
          std::uint64_t(u32(count->data())) * 8 != r->size)
        return "a damaged chunk info record";
      const auto chunk = chunks.find(u64(*pos));
      if (chunk == chunks.end()) return "a chunk info record naming no chunk";
      std::map<std::uint32_t, std::uint32_t> counts;
      for (std::size_t i = 0; i < r->size; i += 8) counts[u32(r->data + i)] = u32(r->data + i + 4);
      if (counts != chunk->second.index_counts)
        return "a chunk info record that disagrees with its chunk's index";
      --chunks_left;
    } else {
      return "an unexpected record of op " + std::to_string(op) + " in the index";
    }
  }
  if (conns_left != 0 || chunks_left != 0) return "an index with records missing";
  for (std::uint32_t id : indexed)
    if (!connections.count(id)) return "an index record of a connection the bag does not have";
  return "";
}

// ---- Recovery of bags without a usable index: a sequential scan of the records -------------

struct Recovered {
  std::vector<Msg> messages;
  std::size_t good_bytes = 0, file_bytes = 0;
  std::string stopped;  // why the scan ended before the end of the file, if it did
};

// One loop over the records, never recursion: a chunk's records are read in place, and a chunk
// inside a chunk (which the format does not have) ends the scan.
Recovered scan(const std::string& path, const std::string& buf, const std::string& topic,
               std::int64_t cap) {
  Recovered out;
  out.file_bytes = buf.size();
  const char* const file = buf.data();
  const char* const end = file + buf.size();
  std::map<std::uint32_t, std::pair<std::string, std::string>> conns;  // id -> topic, type
  std::map<std::uint32_t, std::string> md5s;
  const char* p = file + 13;
  const char* chunk_end = nullptr;  // inside a chunk: where it ends
  bool chunk_cut = false;           // that chunk runs past the end of the file
  while (true) {
    if (chunk_end && p >= chunk_end) {
      if (chunk_cut) {
        out.stopped = "a chunk is cut off";
        break;
      }
      chunk_end = nullptr;
    }
    if (p >= end) break;
    auto rec = read_record(p, chunk_end ? chunk_end : end);
    if (!rec) {
      out.stopped = "a record is cut off";
      break;
    }
    const int op = op_of(*rec);
    if (op == kChunkOp) {
      if (chunk_end) {
        out.stopped = "a chunk inside a chunk (the format does not nest them)";
        break;
      }
      if (rec->header["compression"] != "none") {
        out.stopped = "a " + rec->header["compression"] + "-compressed chunk (not recoverable)";
        break;
      }
      // An unfinished chunk has no data length yet (0): its records run to the end of the file.
      const bool unfinished = rec->complete && rec->size == 0;
      chunk_end = unfinished ? end : rec->data + rec->size;
      chunk_cut = !unfinished && !rec->complete;
      p = rec->data;  // read its records next
    } else if (op == kConnectionOp) {
      const auto fields = connection_fields(*rec);
      const auto id = binary_field(*rec, "conn", 4);
      if (!rec->complete || !fields || !id) {
        out.stopped = "a damaged connection record";
        break;
      }
      const std::uint32_t conn = u32(id->data());
      conns[conn] = {rec->header["topic"], fields->count("type") ? fields->at("type") : ""};
      md5s[conn] = fields->count("md5sum") ? fields->at("md5sum") : "*";
    } else if (op == kMessageOp) {
      if (!rec->complete) {
        out.stopped = "a message is cut off";
        break;
      }
      const auto id = binary_field(*rec, "conn", 4);
      const auto c = id ? conns.find(u32(id->data())) : conns.end();
      if (c == conns.end()) continue;
      if (topic.empty() ? c->second.second != msg_type() : c->second.first != topic) continue;
      check_connection(path, c->second.first, c->second.second, md5s[c->first]);
      try {
        out.messages.push_back(decode(reinterpret_cast<const std::uint8_t*>(rec->data), rec->size));
      } catch (const std::exception& ex) {
        out.stopped = ex.what();
        break;
      }
      out.good_bytes = std::size_t(rec->data + rec->size - file);
      if (cap > 0 && std::int64_t(out.messages.size()) >= cap) break;
    } else if (op == kIndexOp) {  // an index record follows every closed chunk: all before is sound
      out.good_bytes = std::max(out.good_bytes, std::size_t(rec->data + rec->size - file));
    }
  }
  return out;
}

}  // namespace

Msg to_message(const pretrain::Transition& t, const ros::Time& stamp, std::uint32_t seq) {
  Msg m;
  m.header.seq = seq;
  m.header.stamp = stamp;
  m.task = t.task;
  m.episode = t.episode;
  m.step = t.step;
  m.observation = t.observation;
  m.action = t.action;
  m.reward = t.reward;
  m.next_observation = t.next_observation;
  m.terminal = t.terminal;
  m.truncated = t.truncated;
  return m;
}

pretrain::Transition from_message(const Msg& m, std::uint32_t source) {
  pretrain::Transition t;
  t.task = m.task;
  t.episode = m.episode;
  t.step = m.step;
  t.observation = m.observation;
  t.action = m.action;
  t.reward = m.reward;
  t.next_observation = m.next_observation;
  t.terminal = m.terminal;
  t.truncated = m.truncated;
  t.source = source;
  return t;
}

ntk_sac::Frame to_message(const pretrain::Frame& f, const ros::Time& stamp, std::uint32_t seq,
                          const std::string& frame_id) {
  ntk_sac::Frame m;
  m.header.seq = seq;
  m.header.stamp = stamp;
  m.header.frame_id = frame_id;
  m.task = f.task;
  m.episode = f.episode;
  m.step = f.step;
  m.image.header = m.header;
  m.image.width = std::uint32_t(f.width);
  m.image.height = std::uint32_t(f.height);
  m.image.encoding = "rgb8";
  m.image.step = std::uint32_t(f.width) * 3;
  m.image.data = f.rgb;
  return m;
}

pretrain::Frame from_message(const ntk_sac::Frame& m, std::uint32_t source) {
  pretrain::Frame f;
  f.task = m.task;
  f.episode = m.episode;
  f.step = m.step;
  f.width = int(m.image.width);
  f.height = int(m.image.height);
  f.rgb = m.image.data;
  f.source = source;
  return f;
}

// ---- Writer ---------------------------------------------------------------------------------

TransitionBagWriter::TransitionBagWriter(const std::string& path, const std::string& topic,
                                         double dt, std::uint32_t chunk_threshold, bool lz4)
    : path_(path), topic_(topic), dt_(dt), bag_(std::make_unique<rosbag::Bag>()) {
  if (!(dt > 0)) throw BagError(path + ": time step must be positive");
  try {
    bag_->setChunkThreshold(chunk_threshold);
    if (lz4) bag_->setCompression(rosbag::compression::LZ4);
    bag_->open(path_ + ".active", rosbag::bagmode::Write);
  } catch (const rosbag::BagException& e) {
    throw BagError("cannot write " + path_ + ": " + e.what());
  }
}

TransitionBagWriter::~TransitionBagWriter() {
  try {
    close();
  } catch (...) {
  }
}

void TransitionBagWriter::abandon() {
  // rosbag::Bag's destructor closes the bag, and closing a bag whose file failed throws again,
  // out of a destructor (std::terminate): a failed bag is released, never destroyed.
  static_cast<void>(bag_.release());
}

void TransitionBagWriter::write(const pretrain::Transition& t) {
  if (!bag_) throw BagError(path_ + ": writer is closed");
  const ros::Time stamp(1.0 + double(count_) * dt_);
  try {
    bag_->write(topic_, stamp, to_message(t, stamp, std::uint32_t(count_)));
  } catch (const rosbag::BagException& e) {
    abandon();
    throw BagError("cannot write " + path_ + ".active: " + e.what());
  }
  ++count_;
}

void TransitionBagWriter::write(const pretrain::Frame& f, const std::string& topic) {
  if (!bag_) throw BagError(path_ + ": writer is closed");
  const ros::Time stamp(1.0 + double(count_) * dt_);
  try {
    bag_->write(topic, stamp, to_message(f, stamp, std::uint32_t(frames_)));
  } catch (const rosbag::BagException& e) {
    abandon();
    throw BagError("cannot write " + path_ + ".active: " + e.what());
  }
  ++frames_;
}

void TransitionBagWriter::close() {
  if (!bag_) return;
  try {
    bag_->close();
  } catch (const rosbag::BagException& e) {
    abandon();
    throw BagError("cannot finish " + path_ + ".active: " + e.what());
  }
  bag_.reset();
  std::error_code ec;
  fs::rename(path_ + ".active", path_, ec);
  if (ec) throw BagError("cannot rename " + path_ + ".active to " + path_ + ": " + ec.message());
}

// ---- Reader ---------------------------------------------------------------------------------

namespace {

const std::string& frame_type() {
  static const std::string t = ros::message_traits::DataType<ntk_sac::Frame>::value();
  return t;
}

// Where the frames of pixel bags go while their transitions are read: one pass over each bag.
struct FrameSink {
  std::string topic;  // empty: every ntk_sac/Frame topic
  int image_size = 0;
  std::vector<pretrain::Frame> frames;
};

void check_frame_connections(const std::string& path, rosbag::Bag& bag, rosbag::View& view,
                             const std::string& topic);
void take_frame(const std::string& path, std::int64_t index, const rosbag::MessageInstance& mi,
                int image_size, std::uint32_t source, std::vector<std::uint8_t>& raw,
                ntk_sac::Frame& frame, std::vector<pretrain::Frame>& out);
void check_frame_tasks(const std::string& path, const std::vector<pretrain::Frame>& frames,
                       std::size_t first, const std::string& task);

// read_transitions, and with a sink the frames of the same bags in the same pass.
ReadResult read_bags(const std::vector<std::string>& paths, const ReadOptions& options,
                     FrameSink* sink) {
  if (paths.empty()) throw BagError("no bag given");
  ReadResult result;
  Validator validator(options.task);
  validator.set_requested(!options.task.empty());
  auto room = [&] {
    return options.max_transitions <= 0 ||
           std::int64_t(result.transitions.size()) < options.max_transitions;
  };
  for (std::size_t b = 0; b < paths.size() && room(); ++b) {
    const std::string& path = paths[b];
    if (!fs::exists(path)) throw BagError(path + ": no such bag file");
    std::string file;
    try {
      file = support::read_regular_file(path);
    } catch (const support::FileError& e) {
      throw BagError(e.what());
    }
    static const char magic[] = "#ROSBAG V2.0\n";
    if (file.size() < 13 || std::memcmp(file.data(), magic, 13) != 0)
      throw BagError(path + ": not a rosbag v2.0 file");
    const std::int64_t before = std::int64_t(result.transitions.size());
    auto take = [&](const Msg& m) {
      validator.check(path, std::int64_t(result.transitions.size()) - before, m);
      result.transitions.push_back(from_message(m, std::uint32_t(b)));
    };
    const std::string any_topic_text =
        options.topic.empty() ? std::string("any topic") : options.topic;
    // Only a bag whose records and index check out is given to rosbag (see structure_problem).
    std::string not_indexed = structure_problem(file.data(), file.data() + file.size());
    rosbag::Bag bag;
    if (not_indexed.empty()) {
      try {
        bag.open(path, rosbag::bagmode::Read);
      } catch (const rosbag::BagException& e) {
        not_indexed = e.what();
      }
    }
    if (sink && !not_indexed.empty())
      throw BagError(path + ": its frames need a bag rosbag can read (" + not_indexed +
                     "); `rosbag reindex` can repair the file");
    if (not_indexed.empty()) {
      const bool any_topic = options.topic.empty();
      rosbag::View view;
      if (any_topic)
        view.addQuery(bag, rosbag::TypeQuery(msg_type()));
      else
        view.addQuery(bag, rosbag::TopicQuery(options.topic));
      if (view.size() == 0)
        throw BagError(path + ": " +
                       (any_topic ? "no " + msg_type() + " messages on any topic"
                                  : "no messages on topic " + options.topic) +
                       " (topics: " + topics_of(bag) + ")");
      for (const auto* c : view.getConnections())
        check_connection(path, c->topic, c->datatype, c->md5sum);
      // With frames: one view over both kinds of connection, so each chunk is read once; the
      // frames are all read (a stack needs the frames after the last transition kept).
      rosbag::View frame_view;
      std::set<std::uint32_t> wanted;
      if (sink) {
        if (sink->topic.empty())
          frame_view.addQuery(bag, rosbag::TypeQuery(frame_type()));
        else
          frame_view.addQuery(bag, rosbag::TopicQuery(sink->topic));
        check_frame_connections(path, bag, frame_view, sink->topic);
        for (rosbag::View* v : {&view, &frame_view})
          for (const auto* c : v->getConnections()) wanted.insert(c->id);
      }
      rosbag::View both;
      if (sink)
        both.addQuery(bag,
                      [&](const rosbag::ConnectionInfo* c) { return wanted.count(c->id) > 0; });
      const std::size_t first_frame = sink ? sink->frames.size() : 0;
      std::int64_t frames_read = 0;
      std::vector<std::uint8_t> bytes;
      ntk_sac::Frame frame;
      try {
        for (const rosbag::MessageInstance& mi : sink ? both : view) {
          if (sink && mi.getDataType() == frame_type()) {
            take_frame(path, frames_read++, mi, sink->image_size, std::uint32_t(b), bytes, frame,
                       sink->frames);
            continue;
          }
          if (!room()) {
            if (sink) continue;
            break;
          }
          bytes.resize(mi.size());
          ros::serialization::OStream s(bytes.data(), std::uint32_t(bytes.size()));
          mi.write(s);
          take(decode(bytes.data(), bytes.size()));
        }
      } catch (const BagError&) {
        throw;
      } catch (const std::exception& e) {  // damage inside an indexed bag: keep what was read
        const std::int64_t read = std::int64_t(result.transitions.size()) - before;
        if (read == 0)
          throw BagError(path + ": no transition could be read on " + any_topic_text + " (" +
                         e.what() + ")");
        if (sink)  // frames cannot be matched to transitions past a damage: nothing is kept
          throw BagError(path + ": damaged after " + std::to_string(read) + " transitions (" +
                         e.what() + "); a pixel bag is read whole or not at all");
        result.warnings.push_back(path + ": damaged after " + std::to_string(read) +
                                  " transitions (" + e.what() + "); read up to the damage");
      }
      if (sink) check_frame_tasks(path, sink->frames, first_frame, result.transitions.front().task);
      continue;
    }
    // A bag that was never closed or was cut short has lost its index; a damaged one may lie.
    const std::int64_t cap = options.max_transitions > 0 ? options.max_transitions - before : 0;
    const Recovered rec = scan(path, file, options.topic, cap);
    if (rec.messages.empty())
      throw BagError(path + ": truncated or damaged (" + not_indexed + ") and no transitions on " +
                     any_topic_text + " could be recovered" +
                     (rec.stopped.empty() ? "" : ": " + rec.stopped));
    for (const auto& m : rec.messages) take(m);
    result.warnings.push_back(path + ": not readable by rosbag (" + not_indexed + "); recovered " +
                              std::to_string(rec.messages.size()) + " transitions from the first " +
                              std::to_string(rec.good_bytes) + " of " +
                              std::to_string(rec.file_bytes) + " bytes" +
                              (rec.stopped.empty() ? "" : ", stopped at " + rec.stopped) +
                              " (`rosbag reindex` can repair the file)");
  }
  return result;
}

}  // namespace

ReadResult read_transitions(const std::vector<std::string>& paths, const ReadOptions& options) {
  return read_bags(paths, options, nullptr);
}

pretrain::Experience read_experience(const std::vector<std::string>& paths,
                                     const ReadOptions& options,
                                     std::vector<std::string>* warnings) {
  ReadResult r = read_transitions(paths, options);
  std::int64_t mismatched = 0;
  pretrain::Experience e = pretrain::make_experience(r.transitions, &mismatched);
  if (mismatched > 0)
    r.warnings.push_back(std::to_string(mismatched) +
                         " successors have an observation that differs from next_observation "
                         "(paired anyway)");
  const auto known = tasks::task_names();
  if (std::find(known.begin(), known.end(), e.task) == known.end())
    r.warnings.push_back("task '" + e.task +
                         "' is not a task of this build (`ntk_sac tasks`): its dimensions are "
                         "not checked and it has no pretraining preset");
  if (warnings) warnings->insert(warnings->end(), r.warnings.begin(), r.warnings.end());
  return e;
}

// ---- Pixel bags: frames beside the transitions ---------------------------------------------

namespace {

// Whether every length field of a serialized ntk_sac/Frame (Header, task, episode, step,
// sensor_msgs/Image) stays inside the message. ROS's deserializer resizes a vector to its length
// field before it checks the bytes are there, so a damaged one would allocate up to 4 GiB.
bool frame_lengths_fit(const std::vector<std::uint8_t>& b) {
  std::size_t at = 0;
  const auto skip = [&](std::size_t n) {
    if (n > b.size() - at) return false;
    at += n;
    return true;
  };
  const auto skip_array = [&] {  // uint32 length, then that many bytes
    std::uint32_t n = 0;
    if (!(b.size() - at >= 4)) return false;
    std::memcpy(&n, b.data() + at, 4);
    at += 4;
    return skip(n);
  };
  const auto header = [&] { return skip(4 + 8) && skip_array(); };  // seq, stamp, frame_id
  return header() && skip_array() && skip(4 + 4) &&                 // task, episode, step
         header() && skip(4 + 4) && skip_array() && skip(1 + 4) &&  // height, width, encoding,
         skip_array();                                              // is_bigendian, step, data
}

void check_frame_connections(const std::string& path, rosbag::Bag& bag, rosbag::View& view,
                             const std::string& topic) {
  if (view.size() == 0)
    throw BagError(path + ": no " + frame_type() + " frames " +
                   (topic.empty() ? "on any topic" : "on topic " + topic) +
                   ", not a pixel bag (`ntk_sac collect --pixels` writes one; topics: " +
                   topics_of(bag) + ")");
  const std::string md5 = ros::message_traits::MD5Sum<ntk_sac::Frame>::value();
  for (const auto* c : view.getConnections()) {
    if (c->datatype != frame_type())
      throw BagError(path + ": topic " + c->topic + " carries " + c->datatype + ", expected " +
                     frame_type());
    if (c->md5sum != md5)
      throw BagError(path + ": topic " + c->topic + " carries another definition of " +
                     frame_type() + " (md5sum " + c->md5sum + ", this build's is " + md5 + ")");
  }
}

// Frame message `index` of the bag, checked, into `out`. The serialized bytes are read once,
// checked, then deserialized from that buffer (`raw` and `frame` are the caller's, reused).
void take_frame(const std::string& path, std::int64_t index, const rosbag::MessageInstance& mi,
                int image_size, std::uint32_t source, std::vector<std::uint8_t>& raw,
                ntk_sac::Frame& frame, std::vector<pretrain::Frame>& out) {
  raw.resize(mi.size());
  ros::serialization::OStream raw_stream(raw.data(), std::uint32_t(raw.size()));
  mi.write(raw_stream);
  if (!frame_lengths_fit(raw))
    throw BagError(path + ": frame message " + std::to_string(index) +
                   " is damaged (a length beyond the message's " + std::to_string(raw.size()) +
                   " bytes)");
  try {
    ros::serialization::IStream in(raw.data(), std::uint32_t(raw.size()));
    ros::serialization::deserialize(in, frame);
  } catch (const std::exception& e) {
    throw BagError(path + ": frame message " + std::to_string(index) + " is damaged (" + e.what() +
                   ")");
  }
  const auto fail = [&](const std::string& what) {
    throw BagError(path + ": frame message " + std::to_string(index) + " (episode " +
                   std::to_string(frame.episode) + ", step " + std::to_string(frame.step) + ") " +
                   what);
  };
  const auto& im = frame.image;
  if (im.encoding != "rgb8") fail("has encoding '" + im.encoding + "', expected rgb8");
  if (int(im.width) != image_size || int(im.height) != image_size)
    fail("is " + std::to_string(im.width) + "x" + std::to_string(im.height) + ", expected " +
         std::to_string(image_size) + "x" + std::to_string(image_size));
  if (im.step != im.width * 3 || im.data.size() != std::size_t(im.step) * im.height)
    fail("has a row step of " + std::to_string(im.step) + " and " + std::to_string(im.data.size()) +
         " bytes, expected " + std::to_string(im.width * 3) + " and " +
         std::to_string(std::size_t(im.width) * 3 * im.height));
  out.push_back(from_message(frame, source));
}

// The frames of one bag, from `first` on, are of the transitions' task.
void check_frame_tasks(const std::string& path, const std::vector<pretrain::Frame>& frames,
                       std::size_t first, const std::string& task) {
  for (std::size_t k = first; k < frames.size(); ++k)
    if (frames[k].task != task)
      throw BagError(path + ": frame message " + std::to_string(k - first) + " (episode " +
                     std::to_string(frames[k].episode) + ", step " +
                     std::to_string(frames[k].step) + ") is of task '" + frames[k].task +
                     "', the transitions of '" + task + "'");
}

}  // namespace

pretrain::PixelExperience read_pixel_experience(const std::vector<std::string>& paths,
                                                const ReadOptions& options, int frame_stack,
                                                int image_size, const std::string& frame_topic,
                                                std::vector<std::string>* warnings) {
  FrameSink sink{frame_topic, image_size, {}};
  ReadResult r = read_bags(paths, options, &sink);
  std::string names;
  for (const auto& p : paths) names += (names.empty() ? "" : ", ") + p;
  pretrain::PixelExperience e;
  try {
    e = pretrain::make_pixel_experience(r.transitions, sink.frames, frame_stack, image_size);
  } catch (const std::invalid_argument& err) {
    throw BagError(names + ": " + err.what());
  }
  if (warnings) warnings->insert(warnings->end(), r.warnings.begin(), r.warnings.end());
  return e;
}

bool has_frames(const std::string& path) {
  try {
    const std::string file = support::read_regular_file(path);
    // structure_problem() walks records after the magic: anything else is not a bag.
    if (file.size() < 13 || std::memcmp(file.data(), "#ROSBAG V2.0\n", 13) != 0 ||
        !structure_problem(file.data(), file.data() + file.size()).empty())
      return false;
    rosbag::Bag bag;
    bag.open(path, rosbag::bagmode::Read);
    rosbag::View view(bag, rosbag::TypeQuery(frame_type()));
    return view.size() > 0;
  } catch (const std::exception&) {
    return false;  // not a readable bag: the reader names the problem
  }
}

}  // namespace ntk_sac::bag
