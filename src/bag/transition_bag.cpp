#include "ntk_sac/bag/transition_bag.h"

#include <ntk_sac/Transition.h>
#include <ros/serialization.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>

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

// ---- Recovery of bags without a usable index: a sequential scan of the v2.0 records ----------

struct Record {
  std::map<std::string, std::string> header;
  const char* data = nullptr;
  std::size_t size = 0;
  bool complete = true;  // false: its data runs past the end of the file
};

std::uint32_t u32(const char* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);  // little-endian on every platform ROS 1 supports
  return v;
}

// Reads the record at `pos` within [begin, end); nullopt if even its header is cut off.
std::optional<Record> read_record(const char* begin, const char* end, std::size_t& pos) {
  const std::size_t avail = std::size_t(end - begin);
  if (pos + 4 > avail) return std::nullopt;
  const std::uint32_t hlen = u32(begin + pos);
  if (pos + 4 + hlen + 4 > avail) return std::nullopt;
  Record r;
  for (std::size_t f = pos + 4; f < pos + 4 + hlen;) {
    if (f + 4 > pos + 4 + hlen) return std::nullopt;
    const std::uint32_t flen = u32(begin + f);
    if (f + 4 + flen > pos + 4 + hlen) return std::nullopt;
    const std::string field(begin + f + 4, flen);
    const auto eq = field.find('=');
    if (eq == std::string::npos) return std::nullopt;
    r.header[field.substr(0, eq)] = field.substr(eq + 1);
    f += 4 + flen;
  }
  const std::uint32_t dlen = u32(begin + pos + 4 + hlen);
  r.data = begin + pos + 8 + hlen;
  r.size = dlen;
  if (pos + 8 + hlen + dlen > avail) {
    r.complete = false;
    r.size = avail - (pos + 8 + hlen);
  }
  pos += 8 + hlen + (r.complete ? dlen : r.size);
  return r;
}

struct Recovered {
  std::vector<Msg> messages;
  std::size_t good_bytes = 0, file_bytes = 0;
  std::string stopped;  // why the scan ended before the end of the file, if it did
};

Recovered scan(const std::string& path, const std::string& topic, std::int64_t cap) {
  std::ifstream in(path, std::ios::binary);
  std::vector<char> buf((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  Recovered out;
  out.file_bytes = buf.size();
  static const char magic[] = "#ROSBAG V2.0\n";
  if (buf.size() < 13 || std::memcmp(buf.data(), magic, 13) != 0)
    throw BagError(path + ": not a rosbag v2.0 file");
  std::map<std::uint32_t, std::pair<std::string, std::string>> conns;  // id -> topic, type+md5
  std::map<std::uint32_t, std::string> md5s;
  std::function<bool(const char*, const char*)> parse;  // false: stop the scan
  parse = [&](const char* b, const char* e) -> bool {
    std::size_t pos = 0;
    while (pos < std::size_t(e - b)) {
      auto rec = read_record(b, e, pos);
      if (!rec) {
        out.stopped = "a record is cut off";
        return false;
      }
      const auto op_it = rec->header.find("op");
      const int op = op_it == rec->header.end() || op_it->second.empty()
                         ? -1
                         : static_cast<unsigned char>(op_it->second[0]);
      if (op == 0x05) {  // chunk: its records follow inside its data
        if (rec->header["compression"] != "none") {
          out.stopped = "a " + rec->header["compression"] + "-compressed chunk (not recoverable)";
          return false;
        }
        // An unfinished chunk has size 0 in its header: its records run to the end of the file.
        const char* ce = rec->size == 0 ? e : rec->data + rec->size;
        if (!parse(rec->data, ce)) return false;
        if (rec->size == 0) return true;
        if (!rec->complete) {
          out.stopped = "a chunk is cut off";
          return false;
        }
      } else if (op == 0x07) {  // connection: its data is a header of topic, type, md5sum, ...
        if (!rec->complete) return false;
        std::size_t p = 0;
        std::vector<char> wrapped(8 + rec->size);
        const std::uint32_t len = std::uint32_t(rec->size), zero = 0;
        std::memcpy(wrapped.data(), &len, 4);
        std::memcpy(wrapped.data() + 4, rec->data, rec->size);
        std::memcpy(wrapped.data() + 4 + rec->size, &zero, 4);
        const auto fields = read_record(wrapped.data(), wrapped.data() + wrapped.size(), p);
        if (!fields) return false;
        std::uint32_t id = 0;
        std::memcpy(&id, rec->header["conn"].data(),
                    std::min<std::size_t>(4, rec->header["conn"].size()));
        conns[id] = {rec->header["topic"],
                     fields->header.count("type") ? fields->header.at("type") : ""};
        md5s[id] = fields->header.count("md5sum") ? fields->header.at("md5sum") : "*";
      } else if (op == 0x02) {  // message data
        if (!rec->complete) {
          out.stopped = "a message is cut off";
          return false;
        }
        std::uint32_t id = 0;
        std::memcpy(&id, rec->header["conn"].data(),
                    std::min<std::size_t>(4, rec->header["conn"].size()));
        const auto c = conns.find(id);
        if (c == conns.end()) continue;
        if (topic.empty() ? c->second.second != msg_type() : c->second.first != topic) continue;
        check_connection(path, c->second.first, c->second.second, md5s[id]);
        Msg m;
        try {
          ros::serialization::IStream s(
              reinterpret_cast<std::uint8_t*>(const_cast<char*>(rec->data)),
              std::uint32_t(rec->size));
          ros::serialization::deserialize(s, m);
        } catch (const std::exception& ex) {
          out.stopped = std::string("a damaged message (") + ex.what() + ")";
          return false;
        }
        out.messages.push_back(std::move(m));
        out.good_bytes = std::size_t(rec->data + rec->size - buf.data());
        if (cap > 0 && std::int64_t(out.messages.size()) >= cap) return false;
      } else if (op == 0x04) {  // an index record follows every closed chunk: all before is sound
        out.good_bytes = std::max(out.good_bytes, std::size_t(rec->data + rec->size - buf.data()));
      }
    }
    return true;
  };
  parse(buf.data() + 13, buf.data() + buf.size());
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

// ---- Writer ---------------------------------------------------------------------------------

TransitionBagWriter::TransitionBagWriter(const std::string& path, const std::string& topic,
                                         double dt, std::uint32_t chunk_threshold)
    : path_(path), topic_(topic), dt_(dt), bag_(std::make_unique<rosbag::Bag>()) {
  if (!(dt > 0)) throw BagError(path + ": time step must be positive");
  try {
    bag_->setChunkThreshold(chunk_threshold);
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

ReadResult read_transitions(const std::vector<std::string>& paths, const ReadOptions& options) {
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
    if (!fs::is_regular_file(path)) throw BagError(path + ": no such bag file");
    const std::int64_t before = std::int64_t(result.transitions.size());
    auto take = [&](const Msg& m) {
      validator.check(path, std::int64_t(result.transitions.size()) - before, m);
      result.transitions.push_back(from_message(m, std::uint32_t(b)));
    };
    rosbag::Bag bag;
    bool indexed = true;
    std::string open_error;
    try {
      bag.open(path, rosbag::bagmode::Read);
    } catch (const rosbag::BagException& e) {
      indexed = false;
      open_error = e.what();
    }
    if (indexed) {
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
      try {
        for (const rosbag::MessageInstance& mi : view) {
          if (!room()) break;
          const auto m = mi.instantiate<Msg>();
          if (!m)
            throw BagError(path + ": a message on " + mi.getTopic() + " is not a " + msg_type());
          take(*m);
        }
      } catch (const BagError&) {
        throw;
      } catch (const std::exception& e) {  // damage inside an indexed bag: keep what was read
        result.warnings.push_back(path + ": damaged after " +
                                  std::to_string(std::int64_t(result.transitions.size()) - before) +
                                  " transitions (" + e.what() + "); read up to the damage");
      }
      continue;
    }
    // rosbag cannot open it: a bag that was never closed or was cut short loses its index.
    const std::int64_t cap = options.max_transitions > 0 ? options.max_transitions - before : 0;
    const Recovered rec = scan(path, options.topic, cap);
    if (rec.messages.empty())
      throw BagError(path + ": truncated or damaged (" + open_error + ") and no transitions on " +
                     (options.topic.empty() ? std::string("any topic") : options.topic) +
                     " could be recovered" + (rec.stopped.empty() ? "" : ": " + rec.stopped));
    for (const auto& m : rec.messages) take(m);
    result.warnings.push_back(path + ": not readable by rosbag (" + open_error + "); recovered " +
                              std::to_string(rec.messages.size()) + " transitions from the first " +
                              std::to_string(rec.good_bytes) + " of " +
                              std::to_string(rec.file_bytes) + " bytes" +
                              (rec.stopped.empty() ? "" : ", stopped at " + rec.stopped) +
                              " (`rosbag reindex` can repair the file)");
  }
  return result;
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
  if (warnings) warnings->insert(warnings->end(), r.warnings.begin(), r.warnings.end());
  return e;
}

}  // namespace ntk_sac::bag
