// WriteFileAtomically never replaces what is not a regular file (it once turned an output named
// /dev/null into a plain file) and writes through a link to its file.
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <iterator>
#include <string>

#include <gtest/gtest.h>

#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "testing/test_support.h"

namespace dfslam {
namespace {
namespace fs = std::filesystem;

TEST(WriteFileAtomicallyTest, RefusesFifoAndFolderAndFollowsLinks) {
  testing::TempDir dir;
  const std::string fifo = dir.File("fifo");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_THROW(WriteFileAtomically(fifo, "x"), FileError);
  EXPECT_TRUE(fs::is_fifo(fifo));  // still a FIFO
  EXPECT_THROW(WriteFileAtomically(dir.path(), "x"), FileError);
  EXPECT_TRUE(fs::is_directory(dir.path()));

  const std::string target = dir.File("target.txt"), link = dir.File("link.txt");
  testing::WriteTextFile(target, "old");
  fs::create_symlink(target, link);
  WriteFileAtomically(link, "new");
  EXPECT_TRUE(fs::is_symlink(link));  // the link is kept, its file replaced
  EXPECT_EQ(ReadFileToString(target), "new");

  WriteFileAtomically(dir.File("plain.txt"), "a");  // new and existing regular files
  WriteFileAtomically(dir.File("plain.txt"), "b");
  EXPECT_EQ(ReadFileToString(dir.File("plain.txt")), "b");
  for (const auto& entry : fs::directory_iterator(dir.path())) {  // no temporary left over
    EXPECT_EQ(entry.path().string().find(".tmp."), std::string::npos) << entry.path();
  }
}

TEST(SameFileTest, SamePathInodeOrNormalisedPath) {
  testing::TempDir dir;
  const std::string a = dir.File("a.txt"), b = dir.File("b.txt");
  WriteFileAtomically(a, "a");
  WriteFileAtomically(b, "b");
  EXPECT_TRUE(SameFile(a, a));
  EXPECT_FALSE(SameFile(a, b));
  const std::string link = dir.File("link.txt");
  ASSERT_EQ(::symlink(a.c_str(), link.c_str()), 0);
  EXPECT_TRUE(SameFile(link, a));  // same inode through the link
  EXPECT_FALSE(SameFile(link, b));
  // Files not there yet: compared by normalised absolute path.
  EXPECT_TRUE(SameFile(dir.File("new.txt"), dir.path() + "/./new.txt"));
  EXPECT_TRUE(SameFile(dir.File("new.txt"), dir.path() + "/sub/../new.txt"));
  EXPECT_FALSE(SameFile(dir.File("new.txt"), dir.File("other.txt")));
}

TEST(PrepareOutputFolderTest, CreatesRefusesAndLeavesNothingBehind) {
  testing::TempDir dir;
  const std::string fresh = dir.File("a/b");
  PrepareOutputFolder(fresh, false, "hint");  // created with its parent
  ASSERT_TRUE(fs::is_directory(fresh));
  EXPECT_TRUE(fs::is_empty(fresh));  // the writability probe is removed again

  testing::WriteTextFile(fresh + "/user.txt", "mine");
  try {
    PrepareOutputFolder(fresh, false, "use --overwrite");
    FAIL() << "a non-empty folder was accepted";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("not empty"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("use --overwrite"), std::string::npos) << e.what();
  }
  PrepareOutputFolder(fresh, true, "hint");  // allowed, and the user's file is untouched
  EXPECT_EQ(ReadFileToString(fresh + "/user.txt"), "mine");
  EXPECT_EQ(std::distance(fs::directory_iterator(fresh), fs::directory_iterator()), 1);

  EXPECT_THROW(PrepareOutputFolder(fresh + "/user.txt", true, "hint"), FileError);  // a file
  EXPECT_THROW(PrepareOutputFolder(fresh + "/user.txt/x", true, "hint"), FileError);
  EXPECT_EQ(ReadFileToString(fresh + "/user.txt"), "mine");
}

}  // namespace
}  // namespace dfslam
