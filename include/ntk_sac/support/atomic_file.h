// Outputs written atomically: every file the package writes appears under its final name whole or
// not at all, whatever happens during the write (a full disk, SIGKILL, a reader at the same time).
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace ntk_sac::support {

/// An output could not be written: the message names the file and the system's reason.
struct WriteError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// A file written beside its final path, as `path.tmp.<pid>` (created exclusively, never through
/// a symlink), and renamed over `path` by commit(): a symlink at `path` is replaced, not
/// followed. Destroyed uncommitted (an error, an exception), it removes its temporary and leaves
/// any previous `path` as it was.
class AtomicFile {
 public:
  explicit AtomicFile(std::string path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  void write(const void* data, std::size_t size);
  void write(std::string_view text) { write(text.data(), text.size()); }
  /// Flushes to disk, closes and renames over the final path.
  void commit();

  const std::string& path() const { return path_; }
  const std::string& temporary() const { return temporary_; }

 private:
  [[noreturn]] void fail(const std::string& what);

  std::string path_, temporary_;
  int fd_ = -1;
};

/// `contents` as the whole of `path`, through AtomicFile.
void write_file_atomically(const std::string& path, std::string_view contents);

/// Removes the temporaries `<name>.tmp.<pid>` in `dir` whose process no longer runs (a write cut
/// by SIGKILL or a power loss) or is this one (call it before writing into `dir`); returns their
/// paths.
std::vector<std::string> remove_stale_temporaries(const std::string& dir);

}  // namespace ntk_sac::support
