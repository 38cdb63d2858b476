// Input files are opened only if they are regular files: a FIFO, a device or a directory named
// where a checkpoint, bag, preset or study file is expected is refused at once, never waited on
// or read without end. Every reader of the package goes through these.
#pragma once

#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

namespace ntk_sac::support {

/// An input file that cannot be read: the message names the file and why.
struct FileError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Throws FileError ("PATH: not a regular file (a FIFO)", "PATH: cannot open (...)") unless
/// `path` is, or links to, a regular file that can be opened for reading.
void require_regular_file(const std::string& path);

/// The whole content of the regular file `path`; FileError as above, or if it holds more than
/// `max_bytes`.
std::string read_regular_file(const std::string& path,
                              std::uint64_t max_bytes = std::numeric_limits<std::uint64_t>::max());

/// The last line of `text` that is not empty, without its newline; "" if there is none. A log's
/// last row, read while the log may be appended to.
std::string last_nonempty_line(const std::string& text);

}  // namespace ntk_sac::support
