// Input files: a regular file is read whole; a missing file, a directory or a FIFO is refused at
// once with the path and the reason (a FIFO is never waited on); a size limit is enforced; and a
// log's last row is found whatever its trailing newlines.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <fstream>
#include <string>

#include "common/errors.h"
#include "common/scratch_dir.h"
#include "ntk_sac/support/files.h"

namespace ntk_sac::support {
namespace {

using Files = test::ScratchDirTest;

TEST_F(Files, ReadsARegularFileWhole) {
  const std::string content("eval\n\0binary", 12);
  std::ofstream(path("a.csv"), std::ios::binary) << content;
  EXPECT_EQ(read_regular_file(path("a.csv")), content);
  require_regular_file(path("a.csv"));
  std::ofstream(path("empty"));
  EXPECT_EQ(read_regular_file(path("empty")), "");
}

TEST_F(Files, RefusesWhatIsNotAReadableRegularFileNamingIt) {
  const std::string missing =
      test::error_of<FileError>([&] { read_regular_file(path("missing")); });
  EXPECT_CONTAINS(missing, path("missing") + ": cannot open (No such file or directory)");
  EXPECT_CONTAINS(test::error_of<FileError>([&] { read_regular_file(dir_.string()); }),
                  dir_.string() + ": not a regular file (a directory)");
  ASSERT_EQ(::mkfifo(path("fifo").c_str(), 0600), 0);
  // With no writer, a blocking open would wait here for ever.
  EXPECT_CONTAINS(test::error_of<FileError>([&] { read_regular_file(path("fifo")); }),
                  path("fifo") + ": not a regular file (a FIFO)");
  EXPECT_CONTAINS(test::error_of<FileError>([&] { require_regular_file(path("fifo")); }),
                  "(a FIFO)");
}

TEST_F(Files, EnforcesTheSizeLimit) {
  std::ofstream(path("big")) << std::string(100, 'x');
  EXPECT_EQ(read_regular_file(path("big"), 100).size(), 100u);
  EXPECT_CONTAINS(test::error_of<FileError>([&] { read_regular_file(path("big"), 99); }),
                  path("big") + ": 100 bytes, more than the 99 this reader accepts");
}

TEST(LastNonemptyLine, SkipsTrailingAndEmptyLines) {
  EXPECT_EQ(last_nonempty_line(""), "");
  EXPECT_EQ(last_nonempty_line("\n\n"), "");
  EXPECT_EQ(last_nonempty_line("header"), "header");
  EXPECT_EQ(last_nonempty_line("header\n1,2\n"), "1,2");
  EXPECT_EQ(last_nonempty_line("header\n1,2\n\n\n"), "1,2");
  EXPECT_EQ(last_nonempty_line("header\n1,2\n3,4"), "3,4");  // a row being appended
  EXPECT_EQ(last_nonempty_line("\nx\n"), "x");
}

}  // namespace
}  // namespace ntk_sac::support
