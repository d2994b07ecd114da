// dfslam_check_tfeat: runs a TFeat ONNX model with both executors (OpenCV DNN and the native
// kernels, every ISA this CPU supports) on the patches of a .dfpatch file, normalised by the
// runtime convention (patch.h), prints the largest differences and writes the descriptors for
// a comparison with the training framework (scripts/train_tfeat.py does that after export).
#include <cmath>
#include <cstdio>
#include <exception>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "dfslam/feature/patch.h"
#include "dfslam/feature/tfeat.h"
#include "dfslam/feature/tfeat_model.h"
#include "dfslam/io/parse_number.h"
#include "dfslam/util/error.h"
#include "dfslam/util/logging.h"
#include "make_patches/patch_dataset.h"

namespace {

constexpr const char* kUsage = R"(dfslam_check_tfeat: compare the TFeat executors on real patches.

usage:
  dfslam_check_tfeat --model FILE.onnx --patches FILE.dfpatch [--out PREFIX] [--max N]

  --model FILE     TFeat ONNX model (tfeat_model.h's checks apply)
  --patches FILE   .dfpatch file (dfslam_make_patches; docs/training.md); its uint8 patches
                   are normalised with dfslam::NormalizePatches
  --max N          use at most the first N patches (default 4096)
  --out PREFIX     write PREFIX.opencv.f32 and PREFIX.native.f32: N x 128 little-endian
                   float32 unit descriptors (native = the best ISA of this CPU)
  --tolerance T    exit 2 if any executor differs from OpenCV DNN by more than T (1e-4)
  -h, --help       this text

Prints one line: patches, and the max abs difference of each native ISA from OpenCV DNN.
Exit code 0: all within tolerance; 1: error (file, model); 2: a difference above tolerance.
)";

void WriteFloats(const cv::Mat& m, const std::string& path) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(m.ptr<float>()),
            static_cast<std::streamsize>(m.total() * sizeof(float)));
  if (!out) throw dfslam::FileError(dfslam::DescribeProblem(path, "", "cannot write"));
}

int Run(const std::string& model, const std::string& patches_path, const std::string& out,
        int max_patches, double tolerance) {
  const dfslam::PatchDataset data = dfslam::ReadPatchDataset(patches_path);
  const int n = static_cast<int>(std::min<int64_t>(data.num_patches(), max_patches));
  if (n == 0) throw dfslam::DatasetError(patches_path + ": no patches");
  const cv::Mat patches(n, dfslam::kPatchPixels, CV_8UC1,
                        const_cast<uint8_t*>(data.patches.data()));
  const cv::Mat input = dfslam::NormalizePatches(patches);
  auto opencv = dfslam::CreateOpenCvTFeatNetwork(model, 0);
  const cv::Mat reference = dfslam::RunTFeat(*opencv, input);
  const dfslam::TFeatWeights weights = dfslam::LoadTFeatOnnx(model);
  std::string line = std::to_string(n) + " patches; max abs diff from opencv-dnn:";
  bool ok = true;
  cv::Mat best;
  for (dfslam::TFeatIsa isa :
       {dfslam::TFeatIsa::kScalar, dfslam::TFeatIsa::kAvx2, dfslam::TFeatIsa::kAvx512}) {
    if (!dfslam::TFeatIsaSupported(isa)) continue;
    dfslam::NativeTFeatOptions options;
    options.isa = isa;
    auto native = dfslam::CreateNativeTFeatNetwork(weights, options);
    const cv::Mat result = dfslam::RunTFeat(*native, input);
    const double diff = cv::norm(result, reference, cv::NORM_INF);
    line += std::string(" native-") + dfslam::TFeatIsaName(isa) + " " + std::to_string(diff);
    ok = ok && diff <= tolerance;
    if (isa == dfslam::BestTFeatIsa()) best = result;
  }
  std::cout << line << "\n";
  if (!out.empty()) {
    WriteFloats(reference, out + ".opencv.f32");
    WriteFloats(best, out + ".native.f32");
  }
  return ok ? 0 : 2;
}

}  // namespace

int main(int argc, char** argv) {
  dfslam::InitLogging(argv[0]);
  std::string model, patches, out;
  int max_patches = 4096;
  double tolerance = 1e-4;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string flag = argv[i];
      if (flag == "-h" || flag == "--help") {
        std::cout << kUsage;
        return 0;
      }
      if (i + 1 >= argc) throw dfslam::InvalidArgument(flag + ": unknown option or missing value");
      const std::string value = argv[++i];
      if (flag == "--model") {
        model = value;
      } else if (flag == "--patches") {
        patches = value;
      } else if (flag == "--out") {
        out = value;
      } else if (flag == "--max") {
        if (!dfslam::ParseInt(value, &max_patches) || max_patches < 1) {
          throw dfslam::InvalidArgument("--max: expected an integer >= 1, got '" + value + "'");
        }
      } else if (flag == "--tolerance") {
        if (!dfslam::ParseDouble(value, &tolerance) || tolerance < 0.0) {
          throw dfslam::InvalidArgument("--tolerance: expected a number >= 0, got '" + value +
                                        "'");
        }
      } else {
        throw dfslam::InvalidArgument("unknown option '" + flag + "' (see --help)");
      }
    }
    if (model.empty() || patches.empty()) {
      throw dfslam::InvalidArgument("--model and --patches are required (see --help)");
    }
    return Run(model, patches, out, max_patches, tolerance);
  } catch (const dfslam::Error& e) {
    std::cerr << "dfslam_check_tfeat: error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "dfslam_check_tfeat: error: " << e.what() << "\n";
    return 1;
  }
}
