#include "ntk_sac/support/files.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace ntk_sac::support {
namespace {

const char* kind_of(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a file";
}

// Closes the descriptor on every path out.
class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }

 private:
  int fd_;
};

// O_NONBLOCK: opening a FIFO for reading would otherwise wait for a writer. fstat on the open
// descriptor, not the name, so what is read is what was checked.
int open_regular(const std::string& path, struct stat& info) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw FileError(path + ": cannot open (" + std::strerror(errno) + ")");
  if (::fstat(fd, &info) != 0 || !S_ISREG(info.st_mode)) {
    const std::string kind = kind_of(info.st_mode);
    ::close(fd);
    throw FileError(path + ": not a regular file (" + kind + ")");
  }
  return fd;
}

}  // namespace

void require_regular_file(const std::string& path) {
  struct stat info {};
  const Fd fd(open_regular(path, info));
}

std::string read_regular_file(const std::string& path, std::uint64_t max_bytes) {
  struct stat info {};
  const Fd fd(open_regular(path, info));
  if (std::uint64_t(info.st_size) > max_bytes)
    throw FileError(path + ": " + std::to_string(info.st_size) + " bytes, more than the " +
                    std::to_string(max_bytes) + " this reader accepts");
  std::string content(std::size_t(info.st_size), '\0');
  std::size_t got = 0;
  while (got < content.size()) {  // a file that shrinks while read ends early, never loops
    const ssize_t n = ::read(fd.get(), content.data() + got, content.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw FileError(path + ": read error (" + std::strerror(errno) + ")");
    if (n == 0) break;
    got += std::size_t(n);
  }
  content.resize(got);
  return content;
}

std::string last_nonempty_line(const std::string& text) {
  const std::size_t last = text.find_last_not_of('\n');  // empty lines are runs of newlines
  if (last == std::string::npos) return "";
  const std::size_t newline = text.rfind('\n', last);
  const std::size_t first = newline == std::string::npos ? 0 : newline + 1;
  return text.substr(first, last + 1 - first);
}

}  // namespace ntk_sac::support
