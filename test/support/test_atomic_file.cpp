// Atomic outputs: a file appears whole or not at all, a failed write (injected with a file size
// limit) leaves the previous file and no temporary, a symlink in the last component is replaced,
// never followed, and temporaries of dead processes are found and removed.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "common/scratch_dir.h"
#include "ntk_sac/support/atomic_file.h"
#include "ntk_sac/support/files.h"

namespace ntk_sac::support {
namespace {
namespace fs = std::filesystem;

// A fresh, empty directory of the running test.
fs::path empty_dir(const std::string& name) {
  const fs::path dir = test::fresh_dir(name);
  fs::create_directories(dir);
  return dir;
}

int entries(const fs::path& dir) {
  int n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
  return n;
}

// The process may write at most `bytes` per file while this lives; beyond, write() fails (EFBIG)
// instead of raising SIGXFSZ: a disk that fills up, for one process.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    previous_handler_ = signal(SIGXFSZ, SIG_IGN);
    getrlimit(RLIMIT_FSIZE, &previous_);
    rlimit limit = previous_;
    limit.rlim_cur = bytes;
    setrlimit(RLIMIT_FSIZE, &limit);
  }
  ~FileSizeLimit() {
    setrlimit(RLIMIT_FSIZE, &previous_);
    signal(SIGXFSZ, previous_handler_);
  }

 private:
  rlimit previous_{};
  sighandler_t previous_handler_ = SIG_DFL;
};

TEST(AtomicFile, ReplacesTheFileWholeOnCommit) {
  const fs::path dir = empty_dir("commit");
  const fs::path path = dir / "out.csv";
  write_file_atomically(path.string(), "old\n");
  {
    AtomicFile file(path.string());
    file.write("new ");
    EXPECT_EQ(read_regular_file(path), "old\n");  // a reader sees the old file until the commit
    file.write("file\n");
    file.commit();
  }
  EXPECT_EQ(read_regular_file(path), "new file\n");
  EXPECT_EQ(entries(dir), 1);
  fs::remove_all(dir);
}

TEST(AtomicFile, UncommittedLeavesThePreviousFileAndNoTemporary) {
  const fs::path dir = empty_dir("uncommitted");
  const fs::path path = dir / "out.csv";
  write_file_atomically(path.string(), "old\n");
  {
    AtomicFile file(path.string());
    file.write("half a fi");
  }  // an exception between the writes
  EXPECT_EQ(read_regular_file(path), "old\n");
  EXPECT_EQ(entries(dir), 1);
  fs::remove_all(dir);
}

TEST(AtomicFile, AFailedWriteNamesTheFileAndLeavesThePreviousOne) {
  const fs::path dir = empty_dir("full");
  const fs::path path = dir / "critic.safetensors";
  write_file_atomically(path.string(), "old\n");
  const std::string big(64 * 1024, 'x');
  try {
    const FileSizeLimit limit(4096);
    write_file_atomically(path.string(), big);
    ADD_FAILURE() << "a write beyond the limit succeeded";
  } catch (const WriteError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path.string()), std::string::npos) << what;
    EXPECT_NE(what.find("File too large"), std::string::npos) << what;
  }
  EXPECT_EQ(read_regular_file(path), "old\n");
  EXPECT_EQ(entries(dir), 1);
  fs::remove_all(dir);
}

TEST(AtomicFile, ReplacesASymlinkInsteadOfWritingThroughIt) {
  const fs::path dir = empty_dir("link"), outside = empty_dir("link_outside");
  const fs::path target = outside / "escaped.png";
  fs::create_symlink(target, dir / "heatmap.png");  // dangling: the target does not exist
  write_file_atomically((dir / "heatmap.png").string(), "png");
  EXPECT_FALSE(fs::exists(target));
  EXPECT_FALSE(fs::is_symlink(dir / "heatmap.png"));
  EXPECT_EQ(read_regular_file(dir / "heatmap.png"), "png");
  // Nor through a link planted at the temporary's name.
  fs::create_symlink(target, dir / ("heatmap.png.tmp." + std::to_string(::getpid())));
  write_file_atomically((dir / "heatmap.png").string(), "png 2");
  EXPECT_FALSE(fs::exists(target));
  EXPECT_EQ(read_regular_file(dir / "heatmap.png"), "png 2");
  fs::remove_all(dir);
  fs::remove_all(outside);
}

TEST(AtomicFile, RemovesTemporariesOfProcessesThatNoLongerRun) {
  const fs::path dir = empty_dir("stale");
  const pid_t dead = fork();
  if (dead == 0) _exit(0);
  waitpid(dead, nullptr, 0);
  const std::string stale = "checkpoint.safetensors.tmp." + std::to_string(dead);
  const std::string mine = "eval.csv.tmp." + std::to_string(::getpid());
  const std::string alive = "train.csv.tmp." + std::to_string(::getppid());
  for (const std::string& name : {stale, mine, alive, std::string("notes.tmp.txt")})
    std::ofstream(dir / name) << "x";
  const auto removed = remove_stale_temporaries(dir.string());
  EXPECT_EQ(removed.size(), 2u);
  EXPECT_FALSE(fs::exists(dir / stale));
  EXPECT_FALSE(fs::exists(dir / mine));
  EXPECT_TRUE(fs::exists(dir / alive));
  EXPECT_TRUE(fs::exists(dir / "notes.tmp.txt"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace ntk_sac::support
