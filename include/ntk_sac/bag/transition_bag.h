// Experience as rosbag files of ntk_sac/Transition messages (msg/Transition.msg), written and read
// with rosbag's C++ API: no ROS master. `rosbag info` and `rosbag play` work on what the writer
// produces; the reader takes several bags, checks type, task and dimensions, and recovers what it
// can of a truncated bag (one whose index was never written or was cut off).
#pragma once

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "ntk_sac/Frame.h"
#include "ntk_sac/Transition.h"
#include "ntk_sac/pretrain/experience.h"
#include "ntk_sac/pretrain/pixel_experience.h"

namespace rosbag {
class Bag;
}

namespace ntk_sac::bag {

/// A bag that cannot be written or read as experience: the message names the bag and the problem.
struct BagError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

inline const char* const kDefaultTopic = "/transition";
/// Topic of the ntk_sac/Frame messages of a pixel bag (docs/pretraining.md, "Pixel bags").
inline const char* const kDefaultFrameTopic = "/frame";

/// The core's transition from a message; `source` tells which bag or stream it came from.
pretrain::Transition from_message(const ntk_sac::Transition& m, std::uint32_t source);
/// The message of a transition, with its header's stamp and sequence number.
ntk_sac::Transition to_message(const pretrain::Transition& t, const ros::Time& stamp,
                               std::uint32_t seq);

/// The frame message (image rgb8, frame_id `frame_id`) of a frame, and the frame of a message.
ntk_sac::Frame to_message(const pretrain::Frame& f, const ros::Time& stamp, std::uint32_t seq,
                          const std::string& frame_id = {});
pretrain::Frame from_message(const ntk_sac::Frame& m, std::uint32_t source);

/// Writes transitions to `path` on `topic`, through `path`.active renamed on close() (as `rosbag
/// record` does), so an interrupted run never leaves a half-written bag under the final name.
/// Message and header stamps are simulated time: 1 s + index * dt.
class TransitionBagWriter {
 public:
  /// `lz4`: chunks compressed with LZ4 (as `rosbag record --lz4`; rosbag tools and the reader
  /// read them through the index).
  TransitionBagWriter(const std::string& path, const std::string& topic = kDefaultTopic,
                      double dt = 0.01, std::uint32_t chunk_threshold = 768 * 1024,
                      bool lz4 = false);
  ~TransitionBagWriter();  ///< closes if still open (errors are swallowed: call close())
  TransitionBagWriter(const TransitionBagWriter&) = delete;
  TransitionBagWriter& operator=(const TransitionBagWriter&) = delete;
  void write(const pretrain::Transition& t);
  /// A frame on `topic`, stamped as the transition written next (the camera after the last).
  void write(const pretrain::Frame& f, const std::string& topic = kDefaultFrameTopic);
  void close();
  std::int64_t count() const { return count_; }

 private:
  void abandon();

  std::string path_, topic_;
  double dt_;
  std::int64_t count_ = 0, frames_ = 0;
  std::unique_ptr<rosbag::Bag> bag_;
};

struct ReadOptions {
  /// Topic to read; empty: every topic carrying ntk_sac/Transition (e.g. `transition`, as
  /// `rosbag record transition` names it in a bag).
  std::string topic = kDefaultTopic;
  std::int64_t max_transitions = 0;  ///< 0: all
  std::string task;                  ///< expected task; empty: that of the first message
};

struct ReadResult {
  std::vector<pretrain::Transition> transitions;  ///< source = index of the bag in `paths`
  std::vector<std::string> warnings;              ///< e.g. a truncated bag read up to the damage
};

/// Reads the transitions of every bag in order. Throws BagError naming the bag for: a missing or
/// unreadable file, one that is not a regular file (a FIFO), a file that is not a bag, no
/// messages on the topic (or, with an empty topic, no ntk_sac/Transition at all), another message
/// type on it, a message without a task name or whose task is not a name (tasks::is_task_name),
/// another task than expected, dimensions that differ between messages or from the task's,
/// non-finite observations, actions, rewards or next_observations, a bag of which not one
/// transition could be read, a truncated bag from which nothing could be recovered. A bag is
/// given to rosbag only if its records and index check out with bounds on every length; any
/// other is scanned record by record (see docs/pretraining.md, "Reading").
ReadResult read_transitions(const std::vector<std::string>& paths, const ReadOptions& options = {});

/// read_transitions, then pretrain::make_experience (pairs within each bag's episodes).
/// Warnings (including successors whose observation differs from next_observation, and a task
/// this build does not have) are appended.
pretrain::Experience read_experience(const std::vector<std::string>& paths,
                                     const ReadOptions& options = {},
                                     std::vector<std::string>* warnings = nullptr);

/// read_transitions, then the ntk_sac/Frame messages of `frame_topic` in the same bags (empty:
/// every ntk_sac/Frame topic), then pretrain::make_pixel_experience. Throws BagError naming the
/// bag and the message for: a bag without frames, a frame that is not rgb8 of image_size x
/// image_size (wrong size, encoding, row step or data length), of another task, repeated, and a
/// transition whose frames are missing; frames need a bag that rosbag can read (an unindexed one:
/// `rosbag reindex` it).
pretrain::PixelExperience read_pixel_experience(const std::vector<std::string>& paths,
                                                const ReadOptions& options, int frame_stack,
                                                int image_size,
                                                const std::string& frame_topic = kDefaultFrameTopic,
                                                std::vector<std::string>* warnings = nullptr);

/// Whether a bag file holds ntk_sac/Frame messages (on any topic): a pixel bag.
bool has_frames(const std::string& path);

}  // namespace ntk_sac::bag
