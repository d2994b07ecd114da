// ONNX reading and the TFeat architecture checks: good files load with the right numbers, and
// every kind of bad file is a ModelError naming the file and the problem, at load time.
#include "dfslam/feature/tfeat_model.h"

#include <limits>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "dfslam/util/error.h"
#include "dfslam/util/file.h"
#include "dfslam/util/random.h"
#include "feature/tfeat_onnx_writer.h"
#include "testing/test_support.h"

namespace dfslam {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

std::string RandomModelPath() { return testing::SourceDir() + "/models/tfeat_random.onnx"; }

// The message of the ModelError that loading `path` throws ("" if none).
std::string LoadError(const std::string& path) {
  try {
    LoadTFeatOnnx(path);
  } catch (const ModelError& e) {
    return e.what();
  }
  return "";
}

std::string WriteModel(const testing::TempDir& dir, const std::string& name,
                       const std::string& bytes) {
  const std::string path = dir.File(name);
  WriteFileAtomically(path, bytes);
  return path;
}

TEST(TFeatModelTest, LoadsCommittedRandomModel) {
  const TFeatWeights w = LoadTFeatOnnx(RandomModelPath());
  ASSERT_EQ(w.conv1_weight.size(), 32u * 49u);
  ASSERT_EQ(w.conv2_weight.size(), 64u * 32u * 36u);
  ASSERT_EQ(w.fc_weight.size(), 128u * 4096u);
  ASSERT_EQ(w.fc_bias.size(), 128u);
  // First/last values and sums as printed by onnx.numpy_helper for this file.
  EXPECT_FLOAT_EQ(w.conv1_weight.front(), 0.07360903173685074f);
  EXPECT_FLOAT_EQ(w.conv1_weight.back(), -0.06671693176031113f);
  EXPECT_FLOAT_EQ(w.conv2_bias.back(), 0.027845583856105804f);
  EXPECT_FLOAT_EQ(w.fc_weight.front(), -0.009262697771191597f);
  EXPECT_FLOAT_EQ(w.fc_bias.back(), -0.010796817019581795f);
  double sum = 0.0;
  for (float v : w.fc_weight) sum += v;
  EXPECT_NEAR(sum, 6.811863960698247, 1e-6);
  sum = 0.0;
  for (float v : w.conv2_weight) sum += v;
  EXPECT_NEAR(sum, 2.037096590842765, 1e-6);
}

TEST(TFeatModelTest, WrittenModelRoundTripsInAllEncodings) {
  testing::TempDir dir;
  testing::TestModelSpec spec;
  spec.weights = testing::RandomTFeatWeights(7);
  for (bool float_data : {false, true}) {
    for (bool matmul : {false, true}) {
      spec.float_data = float_data;
      spec.matmul_add = matmul;
      const TFeatWeights w =
          LoadTFeatOnnx(WriteModel(dir, "m.onnx", testing::WriteTFeatOnnx(spec)));
      EXPECT_EQ(w.conv1_weight, spec.weights.conv1_weight);
      EXPECT_EQ(w.conv2_weight, spec.weights.conv2_weight);
      EXPECT_EQ(w.conv2_bias, spec.weights.conv2_bias);
      EXPECT_EQ(w.fc_weight, spec.weights.fc_weight)
          << "float_data " << float_data << " matmul " << matmul;
      EXPECT_EQ(w.fc_bias, spec.weights.fc_bias);
    }
  }
}

TEST(TFeatModelTest, MissingFileNamesThePath) {
  const std::string path = "/nonexistent/dir/tfeat_missing.onnx";
  EXPECT_THAT(LoadError(path), HasSubstr(path));
}

TEST(TFeatModelTest, TruncatedFilesAreModelErrors) {
  const std::string bytes = ReadFileToString(RandomModelPath());
  testing::TempDir dir;
  for (size_t length :
       {size_t{0}, size_t{1}, size_t{100}, size_t{5000}, bytes.size() / 2, bytes.size() - 1}) {
    const std::string path = WriteModel(dir, "truncated.onnx", bytes.substr(0, length));
    EXPECT_THAT(LoadError(path), HasSubstr("truncated.onnx")) << "length " << length;
  }
}

TEST(TFeatModelTest, RandomBytesAreModelErrors) {
  testing::TempDir dir;
  Random random(3);
  for (int trial = 0; trial < 20; ++trial) {
    std::string bytes(1000 + trial * 37, '\0');
    for (char& c : bytes) c = static_cast<char>(random.UniformInt(0, 255));
    const std::string path = WriteModel(dir, "noise.onnx", bytes);
    EXPECT_THAT(LoadError(path), HasSubstr("noise.onnx")) << "trial " << trial;
  }
  const std::string text = WriteModel(dir, "text.onnx", "this is not a model\n");
  EXPECT_THAT(LoadError(text), HasSubstr("text.onnx"));
}

// Fuzz finding (fuzz/regressions/onnx/): an empty packed float_data field made the reader
// memcpy zero bytes to the null data() of an empty vector (undefined behaviour; UBSan aborted).
// The smallest such file: ModelProto.graph { initializer { float_data: packed, 0 bytes } }.
TEST(TFeatModelTest, EmptyPackedFloatFieldIsAModelErrorNotUndefinedBehaviour) {
  const std::string bytes("\x3a\x04\x2a\x02\x22\x00", 6);
  try {
    ParseTFeatOnnx(bytes, "empty_floats.onnx");
    ADD_FAILURE() << "accepted";
  } catch (const ModelError& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr("empty_floats.onnx"), HasSubstr("no graph with nodes")));
  }
  const std::string fuzz_input =
      ReadFileToString(testing::SourceDir() + "/fuzz/regressions/onnx/empty_packed_floats.onnx");
  EXPECT_THROW(ParseTFeatOnnx(fuzz_input, "reproducer.onnx"), ModelError);
}

// Corrupting single bytes of a valid file either still gives a TFeat model (the byte was in the
// weights) or a ModelError; never a crash, a hang or another exception type.
TEST(TFeatModelTest, CorruptedBytesNeverCrash) {
  testing::TestModelSpec spec;
  spec.weights = testing::RandomTFeatWeights(2);
  const std::string good = testing::WriteTFeatOnnx(spec);
  // Where the structure is: the nodes (start) and the inputs/outputs (end); weights in between.
  const size_t head = 1200, tail = 400;
  ASSERT_GT(good.size(), head + tail);
  Random random(8);
  int errors = 0;
  for (int trial = 0; trial < 300; ++trial) {
    std::string bytes = good;
    const size_t pos = trial % 2 ? static_cast<size_t>(random.UniformInt(0, head - 1))
                                 : bytes.size() - 1 - random.UniformInt(0, tail - 1);
    bytes[pos] = static_cast<char>(random.UniformInt(0, 255));
    try {
      const TFeatWeights w = ParseTFeatOnnx(bytes, "corrupt.onnx");
      EXPECT_EQ(w.fc_weight.size(), 128u * 4096u);
    } catch (const ModelError& e) {
      EXPECT_THAT(e.what(), HasSubstr("corrupt.onnx"));
      ++errors;
    }
  }
  EXPECT_GT(errors, 40);  // many land in names and doc strings, which may change freely
}

TEST(TFeatModelTest, WrongInputShapeIsNamed) {
  testing::TempDir dir;
  testing::TestModelSpec spec;
  spec.weights = testing::RandomTFeatWeights(1);
  spec.input_dims = {-1, 1, 48, 48};
  const std::string path = WriteModel(dir, "wrong_input.onnx", testing::WriteTFeatOnnx(spec));
  EXPECT_THAT(LoadError(path), AllOf(HasSubstr("wrong_input.onnx"), HasSubstr("input 'patches'"),
                                     HasSubstr("[?,1,48,48]"), HasSubstr("[?,1,32,32]")));
  spec.input_dims = {-1, 3, 32, 32};
  EXPECT_THAT(LoadError(WriteModel(dir, "rgb.onnx", testing::WriteTFeatOnnx(spec))),
              HasSubstr("[?,3,32,32]"));
}

TEST(TFeatModelTest, WrongOutputDimIsNamed) {
  testing::TempDir dir;
  testing::TestModelSpec spec;
  spec.weights = testing::RandomTFeatWeights(1);
  spec.output_dims = {-1, 64};
  const std::string path = WriteModel(dir, "wrong_output.onnx", testing::WriteTFeatOnnx(spec));
  EXPECT_THAT(LoadError(path), AllOf(HasSubstr("wrong_output.onnx"),
                                     HasSubstr("output 'descriptors'"), HasSubstr("[?,64]")));
}

TEST(TFeatModelTest, WrongWeightShapeIsNamed) {
  testing::TempDir dir;
  testing::TestModelSpec spec;
  spec.weights = testing::RandomTFeatWeights(1);
  spec.weights.fc_bias.resize(64);  // a 64-D head with a 128-D graph output
  std::string error = LoadError(WriteModel(dir, "fc64.onnx", testing::WriteTFeatOnnx(spec)));
  EXPECT_THAT(error, AllOf(HasSubstr("fc64.onnx"), HasSubstr("fc bias"), HasSubstr("[64]")));

  spec.weights = testing::RandomTFeatWeights(1);
  spec.matmul_add = true;
  spec.fc_shape_128_by_4096_for_matmul = true;
  error = LoadError(WriteModel(dir, "matmul.onnx", testing::WriteTFeatOnnx(spec)));
  EXPECT_THAT(error,
              AllOf(HasSubstr("fc weight"), HasSubstr("[128,4096]"), HasSubstr("[4096,128]")));
}

TEST(TFeatModelTest, NonFiniteWeightsAreNamed) {
  // A NaN or an infinity in any layer made every descriptor NaN: a silent wrong answer at run time.
  testing::TempDir dir;
  testing::TestModelSpec spec;
  spec.weights = testing::RandomTFeatWeights(1);
  spec.weights.conv1_weight[5] = std::numeric_limits<float>::quiet_NaN();
  std::string error = LoadError(WriteModel(dir, "nan.onnx", testing::WriteTFeatOnnx(spec)));
  EXPECT_THAT(error, AllOf(HasSubstr("nan.onnx"), HasSubstr("conv1 weight"), HasSubstr("value 5"),
                           HasSubstr("not finite")));

  spec.weights = testing::RandomTFeatWeights(1);
  spec.weights.fc_weight.back() = std::numeric_limits<float>::infinity();
  error = LoadError(WriteModel(dir, "inf.onnx", testing::WriteTFeatOnnx(spec)));
  EXPECT_THAT(error, AllOf(HasSubstr("inf.onnx"), HasSubstr("fc weight"), HasSubstr("not finite")));
}

TEST(TFeatModelTest, AcceptsAnL2NormalisationTailButNoOtherOps) {
  testing::TempDir dir;
  testing::TestModelSpec spec;
  spec.weights = testing::RandomTFeatWeights(5);
  spec.l2_tail = true;
  spec.output_dims = {-1, -1};  // what torch exports after F.normalize
  const TFeatWeights w =
      LoadTFeatOnnx(WriteModel(dir, "normalised.onnx", testing::WriteTFeatOnnx(spec)));
  EXPECT_EQ(w.fc_weight, spec.weights.fc_weight);

  spec.l2_tail = false;
  spec.tail_op = "Relu";
  spec.output_dims = {-1, 128};
  EXPECT_THAT(LoadError(WriteModel(dir, "relu_tail.onnx", testing::WriteTFeatOnnx(spec))),
              AllOf(HasSubstr("relu_tail.onnx"), HasSubstr("Relu"),
                    HasSubstr("after the fully connected layer")));
}

TEST(TFeatModelTest, WrongOpsAreNamed) {
  testing::TempDir dir;
  testing::TestModelSpec spec;
  spec.weights = testing::RandomTFeatWeights(1);
  spec.activation = "Relu";
  const std::string path = WriteModel(dir, "relu.onnx", testing::WriteTFeatOnnx(spec));
  EXPECT_THAT(LoadError(path),
              AllOf(HasSubstr("relu.onnx"), HasSubstr("Relu"), HasSubstr("expected op Tanh")));
}

}  // namespace
}  // namespace dfslam
