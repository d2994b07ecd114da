// dfslam_bench_onednn: TFeat as oneDNN primitives (fp32, bf16, int8) timed side by side with
// dfslam's native executors on the same batch of patches, with the accuracy of every row against
// native fp32. The measurement behind the "oneDNN vs own kernels" decision of issue 16; see
// --help and docs/features.md. Built only when CMake finds oneDNN
// (tools/dfslam_bench_onednn.cmake).
#include <omp.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <oneapi/dnnl/dnnl.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <unordered_map>
#include <utility>
#include <vector>

#include "dfslam/feature/detector.h"
#include "dfslam/feature/patch.h"
#include "dfslam/feature/pyramid.h"
#include "dfslam/feature/tfeat.h"
#include "dfslam/feature/tfeat_model.h"
#include "dfslam/io/parse_number.h"
#include "dfslam/util/error.h"
#include "dfslam/util/random.h"
#include "dfslam/util/timer.h"
#include "bench_util.h"
#include "tool_main.h"

namespace {

using namespace dfslam;  // NOLINT(build/namespaces): a tool's main file

constexpr const char* kDefaultImages = "../shared/data/tum_fr1_rpy_gray/rgb";

constexpr const char* kUsage =
    R"(dfslam_bench_onednn: TFeat on oneDNN primitives vs dfslam's native executors.

usage:
  dfslam_bench_onednn [--model FILE] [--images DIR] [--patches N] [--runs R] [--chunk C]
                      [--threads LIST]

  --model FILE   TFeat ONNX model, read by dfslam's LoadTFeatOnnx (default models/tfeat.onnx)
  --images DIR   a folder of grey or colour frames (e.g. a TUM sequence's rgb/); patches are cut
                 with CutPatches + NormalizePatches at dfslam's FAST keypoints (~1000 per frame),
                 frames taken in name order until N patches. Default
                 ../shared/data/tum_fr1_rpy_gray/rgb (from the repository root, where the
                 project keeps its real data) if it exists, else a synthetic texture
                 (the patches of dfslam_descbench --speed). "synthetic" forces the texture.
  --patches N    batch size (default 1000)
  --runs R       timed runs per configuration, interleaved (default 7)
  --chunk C      patches per call of the "chunk" rows (default 32, the native kernels' chunk)
  --threads LIST thread counts, comma separated (default 1,2)
  -h, --help     this text

Rows, at each thread count: native fp32 (best ISA), bf16, int8 (where this CPU runs them) and
oneDNN fp32, bf16, int8, each once with the whole batch per call and once with C patches per
call. oneDNN: conv + tanh post-op, max-pool, conv + tanh, inner product, weights reordered once
into the formats oneDNN chooses (format_tag::any); bf16 = bf16 activations and weights in every
layer, f32 accumulation; int8 = s8 activations 127 tanh(x) (the native int8's scale 1/127, its
zero point 128 dropped: s8 symmetric holds the same values), s8 weights with one scale
max |w| / 127 per output channel, the input patch as s8 with ONE scale max |x| / 127 over the
batch (computed once, like a calibration; native int8 uses one per patch). The final L2
normalisation is plain C++ for oneDNN rows, inside the timed region. Threads: oneDNN's
OpenMP runtime (omp_set_num_threads), the native executor's own std::threads. Between two
timed calls the tool sleeps 20 ms so that OpenMP's spinning workers do not run into the next
row (and a row's CPU time does not include the previous row's spin).

Columns: median wall time per patch over the runs, median process CPU time per patch (all
threads), and accuracy against native fp32 on the same batch: max abs difference of the
128-D unit descriptors, and NN agreement = share of patches whose nearest other patch of the
batch (L2) is the same as with native fp32. Exit status: 0 ok, 1 error.
)";

struct Args {
  std::string model = "models/tfeat.onnx";
  std::string images;  // empty: default folder or synthetic
  int patches = 1000;
  int runs = 7;
  int chunk = 32;
  std::vector<int> threads = {1, 2};
};

int ParsePositive(const std::string& flag, const std::string& value) {
  int v = 0;
  if (!ParseInt(value, &v) || v < 1) {
    throw InvalidArgument(flag + ": expected an integer >= 1, got '" + value + "'");
  }
  return v;
}

Args ParseArgs(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw InvalidArgument(flag + ": missing value (see --help)");
      return argv[++i];
    };
    if (flag == "--model") {
      a.model = value();
    } else if (flag == "--images") {
      a.images = value();
    } else if (flag == "--patches") {
      a.patches = ParsePositive(flag, value());
    } else if (flag == "--runs") {
      a.runs = ParsePositive(flag, value());
    } else if (flag == "--chunk") {
      a.chunk = ParsePositive(flag, value());
    } else if (flag == "--threads") {
      a.threads.clear();
      std::stringstream items(value());
      for (std::string item; std::getline(items, item, ',');) {
        a.threads.push_back(ParsePositive(flag, item));
      }
    } else {
      throw InvalidArgument("unknown option '" + flag + "' (see --help)");
    }
  }
  if (a.images.empty() && std::filesystem::is_directory(kDefaultImages)) a.images = kDefaultImages;
  if (a.images == "synthetic") a.images.clear();
  return a;
}

// ---- input patches ------------------------------------------------------------------------

// `count` normalised patches at the keypoints of the frames of `dir`, in name order.
cv::Mat FramePatches(const std::string& dir, int count, std::string* source) {
  if (!std::filesystem::is_directory(dir)) {
    throw FileError(DescribeProblem(dir, "", "--images: not a folder of frames"));
  }
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.is_regular_file()) files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  const KeypointDetector detector{DetectorOptions{}};
  cv::Mat patches(0, kPatchPixels, CV_8UC1);
  int frames = 0;
  for (const std::filesystem::path& f : files) {
    if (patches.rows >= count) break;
    const cv::Mat gray = cv::imread(f.string(), cv::IMREAD_GRAYSCALE);
    if (gray.empty()) continue;
    const ImagePyramid pyramid(gray, detector.options().pyramid);
    patches.push_back(CutPatches(pyramid, detector.Detect(pyramid)));
    ++frames;
  }
  if (patches.rows < count) {
    throw InvalidArgument(DescribeProblem(
        dir, "",
        "--images: fewer than " + std::to_string(count) + " keypoints in its readable frames"));
  }
  *source = dir + " (" + std::to_string(frames) + " frames, dfslam FAST keypoints)";
  return NormalizePatches(patches.rowRange(0, count));
}

// The synthetic patches of dfslam_descbench --speed: blurred noise, random pose and scale.
cv::Mat SyntheticPatches(int count, std::string* source) {
  Random random(7);
  cv::Mat noise(480, 640, CV_8UC1), texture;
  for (int y = 0; y < noise.rows; ++y) {
    for (int x = 0; x < noise.cols; ++x) noise.at<uint8_t>(y, x) = random.UniformInt(0, 255);
  }
  cv::GaussianBlur(noise, texture, cv::Size(0, 0), 2.0);
  std::vector<PatchSpec> specs;
  for (int k = 0; k < count; ++k) {
    specs.push_back({random.Uniform(16, 624), random.Uniform(16, 464), random.Uniform(0, 360),
                     random.Uniform(1, 3)});
  }
  *source = "synthetic texture (dfslam_descbench --speed patches)";
  return NormalizePatches(CutPatches(texture, specs));
}

// ---- oneDNN network -------------------------------------------------------------------------

enum class Precision { kFp32, kBf16, kInt8 };

const char* PrecisionName(Precision p) {
  return p == Precision::kFp32 ? "fp32" : p == Precision::kBf16 ? "bf16" : "int8";
}

using dnnl::memory;
using Tag = memory::format_tag;
using Type = memory::data_type;

void NormalizeRows(float* rows, int n) {
  for (int i = 0; i < n; ++i) {
    float* row = rows + static_cast<size_t>(i) * kTFeatOutputs;
    double sum_sq = 0.0;
    for (int k = 0; k < kTFeatOutputs; ++k) sum_sq += static_cast<double>(row[k]) * row[k];
    const float inv = sum_sq > 0.0 ? static_cast<float>(1.0 / std::sqrt(sum_sq)) : 0.0f;
    for (int k = 0; k < kTFeatOutputs; ++k) row[k] *= inv;
  }
}

// max |w| / 127 of each of `outputs` rows of `weights` (int8 weight scales).
std::vector<float> RowScales(const std::vector<float>& weights, int outputs) {
  const size_t per = weights.size() / outputs;
  std::vector<float> scales(outputs);
  for (int o = 0; o < outputs; ++o) {
    float m = 0.0f;
    for (size_t k = 0; k < per; ++k) m = std::max(m, std::abs(weights[o * per + k]));
    scales[o] = m > 0.0f ? m / 127.0f : 1.0f;
  }
  return scales;
}

// TFeat for a fixed batch of `batch` patches as a chain of oneDNN primitives. Owns its
// weights (reordered once at construction) and activations; one thread at a time.
class OneDnnTFeat {
 public:
  // `input_scale`: int8 only, real value of one step of the s8 input.
  OneDnnTFeat(const TFeatWeights& w, Precision precision, int batch, float input_scale,
              const dnnl::engine& engine)
      : engine_(engine), stream_(engine), batch_(batch) {
    const Type act = precision == Precision::kFp32   ? Type::f32
                     : precision == Precision::kBf16 ? Type::bf16
                                                     : Type::s8;
    const bool int8 = precision == Precision::kInt8;
    const float act_scale = 1.0f / 127.0f;  // int8 activations: s8 = 127 tanh
    user_src_ = memory({{batch, 1, 32, 32}, Type::f32, Tag::nchw}, engine_, DNNL_MEMORY_NONE);
    user_dst_ = memory({{batch, kTFeatOutputs}, Type::f32, Tag::nc}, engine_, DNNL_MEMORY_NONE);

    // conv1 + tanh
    const std::vector<float> s1 = RowScales(w.conv1_weight, kTFeatConv1Channels);
    const memory conv1_out =
        AddConv(w.conv1_weight, w.conv1_bias, s1, int8 ? input_scale : 1.0f, int8, act, user_src_,
                {batch, 1, 32, 32}, {kTFeatConv1Channels, 1, 7, 7}, {batch, 32, 26, 26});
    // max-pool 2x2 stride 2 (on 127 tanh for int8: tanh is monotonic, so pooling commutes)
    const dnnl::pooling_forward::primitive_desc pool_pd(
        dnnl::pooling_forward::desc(
            dnnl::prop_kind::forward_inference, dnnl::algorithm::pooling_max, conv1_out.get_desc(),
            memory::desc({batch, 32, 13, 13}, act, Tag::any), {2, 2}, {2, 2}, {0, 0}, {0, 0}),
        engine_);
    const memory pool_out(pool_pd.dst_desc(), engine_);
    Add(dnnl::pooling_forward(pool_pd), {{DNNL_ARG_SRC, conv1_out}, {DNNL_ARG_DST, pool_out}},
        pool_pd.impl_info_str());
    // conv2 + tanh
    const std::vector<float> s2 = RowScales(w.conv2_weight, kTFeatConv2Channels);
    const memory conv2_out =
        AddConv(w.conv2_weight, w.conv2_bias, s2, act_scale, int8, act, pool_out,
                {batch, 32, 13, 13}, {kTFeatConv2Channels, 32, 6, 6}, {batch, 64, 8, 8});
    AddFc(w, act_scale, int8, act, conv2_out);
    stream_.wait();  // the weight reorders
  }

  // `input`: batch x 1024 normalised patches; `output`: batch x 128 unit descriptors.
  void Run(const float* input, float* output) {
    user_src_.set_data_handle(const_cast<float*>(input));
    user_dst_.set_data_handle(output);
    for (Step& s : steps_) s.primitive.execute(stream_, s.args);
    stream_.wait();
    NormalizeRows(output, batch_);
  }

  // What oneDNN picked, one entry per primitive in order ("brgconv:avx512_core, jit:...").
  const std::string& implementations() const { return implementations_; }

 private:
  struct Step {
    dnnl::primitive primitive;
    std::unordered_map<int, memory> args;
  };

  // Fully connected 4096 -> 128 on the 64 x 8 x 8 tensor `conv2_out`, into the caller's f32 output.
  void AddFc(const TFeatWeights& w, float act_scale, bool int8, Type act, const memory& conv2_out) {
    const int batch = batch_;
    const std::vector<float> s3 = RowScales(w.fc_weight, kTFeatOutputs);
    dnnl::primitive_attr attr;
    std::vector<float> bias = w.fc_bias;
    if (int8) SetInt8Scales(s3, act_scale, &attr, &bias);
    // The fc reads conv2's output in conv2's format (weights reordered to match) where oneDNN
    // has such an inner product, else the format it chooses, behind a reorder.
    auto fc_desc = [&](const memory::desc& src) {
      return dnnl::inner_product_forward::desc(
          dnnl::prop_kind::forward_inference, src,
          memory::desc({kTFeatOutputs, 64, 8, 8}, act, Tag::any),
          memory::desc({kTFeatOutputs}, Type::f32, Tag::x),
          memory::desc({batch, kTFeatOutputs}, Type::f32, Tag::any));
    };
    dnnl::inner_product_forward::primitive_desc fc_pd;
    try {
      fc_pd = {fc_desc(conv2_out.get_desc()), attr, engine_};
    } catch (const dnnl::error&) {
      fc_pd = {fc_desc(memory::desc({batch, 64, 8, 8}, act, Tag::any)), attr, engine_};
    }
    const memory fc_in = ReorderIfNeeded(conv2_out, fc_pd.src_desc());
    const memory fc_w = Weights(w.fc_weight, {kTFeatOutputs, 64, 8, 8}, Tag::oihw,
                                fc_pd.weights_desc(), int8 ? &s3 : nullptr);
    const memory fc_b = Bias(bias);
    const memory fc_out =
        fc_pd.dst_desc() == user_dst_.get_desc() ? user_dst_ : memory(fc_pd.dst_desc(), engine_);
    Add(dnnl::inner_product_forward(fc_pd),
        {{DNNL_ARG_SRC, fc_in},
         {DNNL_ARG_WEIGHTS, fc_w},
         {DNNL_ARG_BIAS, fc_b},
         {DNNL_ARG_DST, fc_out}},
        fc_pd.impl_info_str());
    ReorderIfNeeded(fc_out, user_dst_.get_desc(), user_dst_);
  }

  void Add(const dnnl::primitive& p, std::unordered_map<int, memory> args, const char* impl) {
    steps_.push_back({p, std::move(args)});
    implementations_ += (implementations_.empty() ? "" : ", ") + std::string(impl);
  }

  // int8 layer: output scale per output channel = input step x weight scale; the bias is added
  // to the int32 accumulator before that scale (oneDNN 2.x), so it is given in its units.
  static void SetInt8Scales(const std::vector<float>& weight_scales, float input_scale,
                            dnnl::primitive_attr* attr, std::vector<float>* bias) {
    std::vector<float> out(weight_scales.size());
    for (size_t o = 0; o < out.size(); ++o) {
      out[o] = input_scale * weight_scales[o];
      (*bias)[o] /= out[o];
    }
    attr->set_output_scales(1 << 1, out);
  }

  // Conv (stride 1, no padding) + tanh on `src`, weights and dst in oneDNN's chosen formats;
  // int8: s8 out = 127 tanh. Returns the output memory.
  memory AddConv(const std::vector<float>& weights, const std::vector<float>& bias_in,
                 const std::vector<float>& weight_scales, float input_scale, bool int8, Type act,
                 const memory& src, const memory::dims& src_dims, const memory::dims& w_dims,
                 const memory::dims& dst_dims) {
    dnnl::primitive_attr attr;
    std::vector<float> bias = bias_in;
    if (int8) SetInt8Scales(weight_scales, input_scale, &attr, &bias);
    dnnl::post_ops ops;
    ops.append_eltwise(int8 ? 127.0f : 1.0f, dnnl::algorithm::eltwise_tanh, 0.0f, 0.0f);
    attr.set_post_ops(ops);
    const dnnl::convolution_forward::primitive_desc pd(
        dnnl::convolution_forward::desc(
            dnnl::prop_kind::forward_inference, dnnl::algorithm::convolution_direct,
            memory::desc(src_dims, act, Tag::any), memory::desc(w_dims, act, Tag::any),
            memory::desc({w_dims[0]}, Type::f32, Tag::x), memory::desc(dst_dims, act, Tag::any),
            {1, 1}, {0, 0}, {0, 0}),
        attr, engine_);
    // The f32 input patch: int8 quantises it with the batch's scale in the same reorder.
    const memory conv_src = ReorderIfNeeded(src, pd.src_desc(), memory(),
                                            int8 && src == user_src_ ? 1.0f / input_scale : 1.0f);
    const memory w =
        Weights(weights, w_dims, Tag::oihw, pd.weights_desc(), int8 ? &weight_scales : nullptr);
    const memory out(pd.dst_desc(), engine_);
    Add(dnnl::convolution_forward(pd),
        {{DNNL_ARG_SRC, conv_src},
         {DNNL_ARG_WEIGHTS, w},
         {DNNL_ARG_BIAS, Bias(bias)},
         {DNNL_ARG_DST, out}},
        pd.impl_info_str());
    return out;
  }

  // `from` itself if it already has `desc` (and no scale), else a reorder step into `to` (a new
  // memory of `desc` when empty), dst = scale x src.
  memory ReorderIfNeeded(const memory& from, const memory::desc& desc, memory to = memory(),
                         float scale = 1.0f) {
    if (from.get_desc() == desc && scale == 1.0f) return from;
    if (!to) to = memory(desc, engine_);
    dnnl::primitive_attr attr;
    if (scale != 1.0f) attr.set_output_scales(0, {scale});
    const dnnl::reorder::primitive_desc pd(engine_, from.get_desc(), engine_, desc, attr);
    Add(dnnl::reorder(pd), {{DNNL_ARG_FROM, from}, {DNNL_ARG_TO, to}}, pd.impl_info_str());
    return to;
  }

  // The ONNX-order f32 weights reordered once into `desc` (int8: divided by the per-output
  // scales and rounded by the reorder).
  memory Weights(const std::vector<float>& values, const memory::dims& dims, Tag tag,
                 const memory::desc& desc, const std::vector<float>* scales) {
    memory user({dims, Type::f32, tag}, engine_, const_cast<float*>(values.data()));
    memory packed(desc, engine_);
    dnnl::primitive_attr attr;
    if (scales) {
      std::vector<float> inverse(scales->size());
      for (size_t o = 0; o < inverse.size(); ++o) inverse[o] = 1.0f / (*scales)[o];
      attr.set_output_scales(1 << 0, inverse);
    }
    dnnl::reorder(dnnl::reorder::primitive_desc(engine_, user.get_desc(), engine_, desc, attr))
        .execute(stream_, user, packed);
    stream_.wait();
    return packed;
  }

  memory Bias(const std::vector<float>& values) {
    memory m({{static_cast<memory::dim>(values.size())}, Type::f32, Tag::x}, engine_);
    std::copy(values.begin(), values.end(), static_cast<float*>(m.get_data_handle()));
    return m;
  }

  dnnl::engine engine_;
  dnnl::stream stream_;
  int batch_;
  memory user_src_, user_dst_;  // wrap the caller's buffers at Run()
  std::vector<Step> steps_;
  std::string implementations_;
};

// ---- rows ------------------------------------------------------------------------------------

// One executor at one thread count and call size: Run() does the whole batch.
class Row {
 public:
  virtual ~Row() = default;
  virtual void Run(const cv::Mat& input, float* output) = 0;
  std::string executor, precision, impl;
  int threads = 1;
  int call = 0;  // patches per call
  std::vector<double> wall_ms, cpu_ms;
  cv::Mat output;
};

class NativeRow final : public Row {
 public:
  explicit NativeRow(std::unique_ptr<TFeatNetwork> network) : network_(std::move(network)) {}
  void Run(const cv::Mat& input, float* output) override {
    for (int begin = 0; begin < input.rows; begin += call) {
      const int n = std::min(call, input.rows - begin);
      network_->Run(input.ptr<float>(begin), n,
                    output + static_cast<size_t>(begin) * kTFeatOutputs);
    }
  }

 private:
  std::unique_ptr<TFeatNetwork> network_;
};

class OneDnnRow final : public Row {
 public:
  // Nets for `call` patches and, if the batch is not a multiple, for the remainder.
  OneDnnRow(const TFeatWeights& w, Precision p, int patches, int call_size, float input_scale,
            const dnnl::engine& engine) {
    call = call_size;
    full_ = std::make_unique<OneDnnTFeat>(w, p, call, input_scale, engine);
    if (patches % call) {
      rest_ = std::make_unique<OneDnnTFeat>(w, p, patches % call, input_scale, engine);
    }
    impl = full_->implementations();
  }
  void Run(const cv::Mat& input, float* output) override {
    omp_set_num_threads(threads);
    for (int begin = 0; begin < input.rows; begin += call) {
      OneDnnTFeat& net = input.rows - begin >= call ? *full_ : *rest_;
      net.Run(input.ptr<float>(begin), output + static_cast<size_t>(begin) * kTFeatOutputs);
    }
  }

 private:
  std::unique_ptr<OneDnnTFeat> full_, rest_;
};

using tools::LoadAverage;
using tools::ProcessCpuMs;

double Median(const std::vector<double>& v) { return Summarize(v).median; }

std::string Fixed(double v, int digits) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

// Index of each row's nearest other row (squared L2) of an n x 128 matrix.
std::vector<int> NearestNeighbours(const cv::Mat& d) {
  std::vector<int> nn(d.rows, -1);
  for (int i = 0; i < d.rows; ++i) {
    const float* a = d.ptr<float>(i);
    float best = INFINITY;
    for (int j = 0; j < d.rows; ++j) {
      if (j == i) continue;
      const float* b = d.ptr<float>(j);
      float s = 0.0f;
      for (int k = 0; k < kTFeatOutputs; ++k) s += (a[k] - b[k]) * (a[k] - b[k]);
      if (s < best) best = s, nn[i] = j;
    }
  }
  return nn;
}

// A native row, or nullptr where this CPU cannot run `p`.
std::unique_ptr<Row> MakeNative(const TFeatWeights& w, TFeatPrecision p, int threads) {
  NativeTFeatOptions options;
  options.precision = p;
  options.num_threads = threads;
  if (!options.Check(nullptr)) return nullptr;  // this CPU cannot run it
  auto row = std::make_unique<NativeRow>(CreateNativeTFeatNetwork(w, options));
  row->executor = "native";
  row->precision = TFeatPrecisionName(p);
  row->impl = p == TFeatPrecision::kFp32 ? TFeatIsaName(BestTFeatIsa()) : "avx512";
  return row;
}

// Every row of the table, in print order: per thread count and call size, native then oneDNN.
std::vector<std::unique_ptr<Row>> MakeRows(const Args& args, const TFeatWeights& weights,
                                           int patches, float input_scale,
                                           const dnnl::engine& engine) {
  std::vector<std::unique_ptr<Row>> rows;
  for (int threads : args.threads) {
    omp_set_num_threads(threads);  // oneDNN sizes its kernels' work split when they are created
    for (int call : {patches, args.chunk}) {
      for (TFeatPrecision p :
           {TFeatPrecision::kFp32, TFeatPrecision::kBf16, TFeatPrecision::kInt8}) {
        std::unique_ptr<Row> row = MakeNative(weights, p, threads);
        if (!row) continue;
        row->threads = threads;
        row->call = call;
        rows.push_back(std::move(row));
      }
      for (Precision p : {Precision::kFp32, Precision::kBf16, Precision::kInt8}) {
        auto row = std::make_unique<OneDnnRow>(weights, p, patches, call, input_scale, engine);
        row->executor = "oneDNN";
        row->precision = PrecisionName(p);
        row->threads = threads;
        rows.push_back(std::move(row));
      }
    }
  }
  return rows;
}

// One warm-up call per row (oneDNN's JIT, first touches; its output is the row's result), then
// `runs` rounds of one timed call per row.
void TimeRows(const cv::Mat& input, int runs, std::vector<std::unique_ptr<Row>>* rows) {
  for (std::unique_ptr<Row>& r : *rows) {
    r->output = cv::Mat(input.rows, kTFeatOutputs, CV_32FC1);
    r->Run(input, r->output.ptr<float>());
  }
  cv::Mat scratch(input.rows, kTFeatOutputs, CV_32FC1);
  for (int run = 0; run < runs; ++run) {  // interleaved: load changes hit all rows alike
    std::cerr << "run " << run + 1 << "/" << runs << "\n";
    for (std::unique_ptr<Row>& r : *rows) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));  // let OpenMP's spin end
      const double cpu0 = ProcessCpuMs();
      Timer timer;
      r->Run(input, scratch.ptr<float>());
      r->wall_ms.push_back(timer.ElapsedMs());
      r->cpu_ms.push_back(ProcessCpuMs() - cpu0);
    }
  }
}

void PrintRows(const std::vector<std::unique_ptr<Row>>& rows, int first_threads) {
  const cv::Mat& reference = rows[0]->output;  // native fp32, whole batch
  const int n = reference.rows;
  const std::vector<int> reference_nn = NearestNeighbours(reference);
  std::cout << "| executor | precision | threads | patches per call | wall us/patch | CPU "
               "us/patch | max abs diff vs native fp32 | NN agreement |\n"
            << "|---|---|---:|---:|---:|---:|---:|---:|\n";
  for (const std::unique_ptr<Row>& r : rows) {
    const std::vector<int> nn = NearestNeighbours(r->output);
    int same = 0;
    for (int i = 0; i < n; ++i) same += nn[i] == reference_nn[i];
    const double diff = cv::norm(r->output, reference, cv::NORM_INF);
    std::cout << "| " << r->executor << " | " << r->precision << " | " << r->threads << " | "
              << r->call << " | " << Fixed(1e3 * Median(r->wall_ms) / n, 1) << " | "
              << Fixed(1e3 * Median(r->cpu_ms) / n, 1) << " | " << Fixed(diff, 4) << " | "
              << Fixed(100.0 * same / n, 1) << "% |\n";
  }
  std::cout << "\nImplementations (oneDNN's impl_info_str per primitive, in order; native: "
               "ISA)\n\n";
  for (const std::unique_ptr<Row>& r : rows) {
    if (r->threads == first_threads && r->call == n) {
      std::cout << "- " << r->executor << " " << r->precision << ": " << r->impl << "\n";
    }
  }
}

int Main(int argc, char** argv) {
  if (tools::HelpRequested(argc, argv)) {
    std::cout << kUsage;
    return 0;
  }
  const Args args = ParseArgs(argc, argv);
  const TFeatWeights weights = LoadTFeatOnnx(args.model);
  std::string source;
  const cv::Mat input = args.images.empty() ? SyntheticPatches(args.patches, &source)
                                            : FramePatches(args.images, args.patches, &source);
  const double max_input = cv::norm(input, cv::NORM_INF);
  const float input_scale = static_cast<float>(max_input / 127.0);
  const dnnl::engine engine(dnnl::engine::kind::cpu, 0);
  std::vector<std::unique_ptr<Row>> rows = MakeRows(args, weights, input.rows, input_scale, engine);
  const std::string load_before = LoadAverage();
  TimeRows(input, args.runs, &rows);
  const dnnl_version_t* v = dnnl::version();
  std::cout << "## TFeat: oneDNN " << v->major << "." << v->minor << "." << v->patch
            << " (CPU runtime " << (DNNL_CPU_RUNTIME == DNNL_RUNTIME_OMP ? "OpenMP" : "not OpenMP")
            << ") vs native, batch of " << input.rows << " patches, median of " << args.runs
            << " interleaved runs\n\nmodel " << args.model << "; patches: " << source
            << "; int8 input scale " << input_scale << " (max |x| " << max_input
            << "); load average before " << load_before << ", after " << LoadAverage() << "\n\n";
  PrintRows(rows, args.threads[0]);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return dfslam::tools::RunToolMain("dfslam_bench_onednn", argv, [&] { return Main(argc, argv); });
}
