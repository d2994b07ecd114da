// Helpers shared by the test binaries.
#ifndef DFSLAM_TESTS_TESTING_TEST_SUPPORT_H_
#define DFSLAM_TESTS_TESTING_TEST_SUPPORT_H_

#include <optional>
#include <string>

namespace dfslam::testing {

// A fresh directory under the system temp folder, removed (recursively) on destruction.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string File(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

// The validation data beside the checkout (../shared/data), or $DFSLAM_SHARED_DATA if set.
// Empty when the folder does not exist: tests that need it must GTEST_SKIP() with a message.
std::optional<std::string> SharedDataDir();

// Root of the source tree (for committed settings files, models, fixtures).
std::string SourceDir();

// Writes `contents` to `path` (test fixtures only).
void WriteTextFile(const std::string& path, const std::string& contents);

}  // namespace dfslam::testing

#endif  // DFSLAM_TESTS_TESTING_TEST_SUPPORT_H_
