// Line errors of the io readers quote the line; a binary or huge line must not put escape
// sequences or kilobytes into the message.
#include <string>

#include <gtest/gtest.h>

#include "dfslam/io/datasets.h"
#include "dfslam/util/error.h"
#include "testing/test_support.h"

namespace dfslam {
namespace {

TEST(LineErrorMessageTest, ControlBytesAreMaskedAndLongLinesCut) {
  testing::TempDir dir;
  const std::string list = dir.File("rgb.txt");
  const std::string huge(5000, 'x');
  testing::WriteTextFile(list, "1.0 rgb/a.png\n\x1b[2J\x07garbage " + huge + "\n");
  try {
    ReadTumFileList(list);
    FAIL() << "no error";
  } catch (const DatasetError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(list + ": line 2"), std::string::npos) << message;
    EXPECT_EQ(message.find('\x1b'), std::string::npos);
    EXPECT_EQ(message.find('\x07'), std::string::npos);
    EXPECT_NE(message.find("?[2J?garbage"), std::string::npos) << message;
    EXPECT_LT(message.size(), 500u);
  }
}

}  // namespace
}  // namespace dfslam
