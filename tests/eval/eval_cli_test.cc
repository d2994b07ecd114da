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

// A TUM line at time t and position (x, y, z), identity orientation.
std::string TumLine(double t, double x, double y, double z) {
  return std::to_string(t) + " " + std::to_string(x) + " " + std::to_string(y) + " " +
         std::to_string(z) + " 0 0 0 1\n";
}

TEST(EvalCliTest, MapIdsAlignEachMapAndBadSideFilesAreNamed) {
  struct stat st {};
  if (::stat(EvalBinary().c_str(), &st) != 0) GTEST_SKIP() << EvalBinary() << " not built";
  testing::TempDir dir;
  // Ten frames; map 0 sees the first five at half scale, map 3 the last five at twice the scale,
  // each from its own origin.
  std::string gt_text, est_text, ids_text = "# timestamp map_id\n";
  for (int i = 0; i < 10; ++i) {
    const double t = 1.0 + 0.1 * i, x = 0.1 * i, y = 0.02 * i * i, z = 0.1 * (i % 3);
    gt_text += TumLine(t, x, y, z);
    est_text +=
        i < 5 ? TumLine(t, 0.5 * x + 1, 0.5 * y, 0.5 * z) : TumLine(t, 2 * x, 2 * y + 3, 2 * z);
    ids_text += std::to_string(t) + (i < 5 ? " 0\n" : " 3\n");
  }
  const std::string gt = dir.File("gt.txt"), est = dir.File("est.txt"), ids = dir.File("ids.txt");
  const std::string json = dir.File("out.json"), log = dir.File("log");
  testing::WriteTextFile(gt, gt_text);
  testing::WriteTextFile(est, est_text);
  testing::WriteTextFile(ids, ids_text);
  const std::string base = "--gt " + gt + " --est " + est + " --align sim3 ";
  ASSERT_EQ(RunEval(base + "--map-ids " + ids + " --json-out " + json, log), 0) << ReadAll(log);
  const std::string table = ReadAll(log);
  EXPECT_NE(table.find("2 maps, 2 aligned separately"), std::string::npos) << table;
  EXPECT_NE(table.find("poses in aligned maps: 10 = 100.0% of 10 estimated poses"),
            std::string::npos)
      << table;
  EXPECT_NE(table.find("ATE per-map aligned [m]: rmse 0.0000, mean 0.0000, max 0.0000"),
            std::string::npos)
      << table;
  const std::string out = ReadAll(json);
  EXPECT_NE(out.find("\"segments\": {"), std::string::npos) << out;
  EXPECT_NE(out.find("\"scale_drift\": {"), std::string::npos) << out;

  // Without --map-ids: no segments.
  ASSERT_EQ(RunEval(base + "--json-out " + json, log), 0) << ReadAll(log);
  EXPECT_EQ(ReadAll(json).find("segments"), std::string::npos);

  // A side file with a wrong timestamp on line 4 (the third entry), and misplaced options.
  std::string bad = ids_text;
  bad.replace(bad.find("1.200000"), 8, "1.250000");
  testing::WriteTextFile(ids, bad);
  EXPECT_EQ(RunEval(base + "--map-ids " + ids, log), 1);
  EXPECT_NE(ReadAll(log).find(ids + ": line 4: timestamp 1.250000 differs"), std::string::npos)
      << ReadAll(log);
  EXPECT_EQ(RunEval("--map-ids " + ids + " " + base, log), 1);
  EXPECT_NE(ReadAll(log).find("--map-ids must follow the --est it describes"), std::string::npos);
  EXPECT_EQ(RunEval(base + "--map-ids " + ids + " --json-out " + ids, log), 1);
  EXPECT_NE(ReadAll(log).find("is the input file of --map-ids"), std::string::npos);
}

}  // namespace
}  // namespace dfslam
