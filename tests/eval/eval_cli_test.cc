// dfslam_eval's command line against bad input: an output naming an input is refused and the
// input kept (it used to be replaced by the JSON). Runs the built binary; skipped when it has not
// been built in this build folder.
#include <sys/stat.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "testing/test_support.h"

namespace dfslam {
namespace {

std::string EvalBinary() { return std::string(DFSLAM_BINARY_DIR) + "/tools/dfslam_eval"; }

std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Exit status of the command (stdout and stderr into `log`).
int RunEval(const std::string& args, const std::string& log) {
  const int status = std::system((EvalBinary() + " " + args + " > " + log + " 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(EvalCliTest, OutputsNamingInputsAreRefusedAndTheInputsKept) {
  struct stat st {};
  if (::stat(EvalBinary().c_str(), &st) != 0) GTEST_SKIP() << EvalBinary() << " not built";
  testing::TempDir dir;
  std::string trajectory;
  for (int i = 0; i < 10; ++i) {
    trajectory += std::to_string(1.0 + 0.1 * i) + " " + std::to_string(0.05 * i) + " 0 0 0 0 0 1\n";
  }
  const std::string gt = dir.File("gt.txt"), est = dir.File("est.txt"), log = dir.File("log");
  testing::WriteTextFile(gt, trajectory);
  testing::WriteTextFile(est, trajectory);
  EXPECT_EQ(RunEval("--gt " + gt + " --est " + est + " --json-out " + dir.File("ok.json"), log), 0)
      << ReadAll(log);

  EXPECT_EQ(RunEval("--gt " + gt + " --est " + est + " --json-out " + est, log), 1);
  EXPECT_NE(ReadAll(log).find("--json-out " + est + ": is the input file of --est"),
            std::string::npos)
      << ReadAll(log);
  const std::string gt_again = dir.path() + "/./gt.txt";
  EXPECT_EQ(RunEval("--gt " + gt + " --est " + est + " --plot " + gt_again, log), 1);
  EXPECT_NE(ReadAll(log).find("is the input file of --gt"), std::string::npos) << ReadAll(log);
  EXPECT_EQ(RunEval("--gt " + gt + " --est " + est + " --json-out " + dir.File("a.json") +
                    " --svg " + dir.File("a.json"),
                log),
            1);
  EXPECT_NE(ReadAll(log).find("name the same file"), std::string::npos) << ReadAll(log);
  EXPECT_EQ(ReadAll(est), trajectory);
  EXPECT_EQ(ReadAll(gt), trajectory);
}

}  // namespace
}  // namespace dfslam
