#include "dfslam/synth/texture.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "dfslam/util/error.h"

namespace dfslam::synth {
namespace {

TEST(Texture, MipChainIsABoxFilterDownToOneTexel) {
  cv::Mat image(3, 5, CV_8UC1);
  for (int y = 0; y < 3; ++y) {
    for (int x = 0; x < 5; ++x) image.at<uint8_t>(y, x) = static_cast<uint8_t>(10 * (y * 5 + x));
  }
  const Texture texture(image);
  ASSERT_EQ(texture.num_levels(), 4);
  EXPECT_EQ(texture.LevelImage(1).size(), cv::Size(3, 2));
  EXPECT_EQ(texture.LevelImage(2).size(), cv::Size(2, 1));
  EXPECT_EQ(texture.LevelImage(3).size(), cv::Size(1, 1));
  // Level 1, texel (0, 0) averages texels (0..1, 0..1): (0 + 10 + 50 + 60) / 4 = 30.
  EXPECT_EQ(texture.LevelImage(1).at<uint8_t>(0, 0), 30);
  // Odd sizes clamp: texel (2, 1) of level 1 averages (4, 2) four times = 140.
  EXPECT_EQ(texture.LevelImage(1).at<uint8_t>(1, 2), 140);
}

TEST(Texture, BilinearAndFootprintSampling) {
  cv::Mat image(8, 8, CV_8UC1, cv::Scalar(0));
  image.colRange(4, 8).setTo(255);
  const Texture texture(image);
  float v = 0.0f;
  texture.SampleBilinear(0, 4.0f, 4.0f, &v);  // on the edge between texels 3 and 4
  EXPECT_NEAR(v, 0.5f, 1e-6);
  texture.SampleBilinear(0, 2.5f, 4.0f, &v);  // centre of texel 2
  EXPECT_NEAR(v, 0.0f, 1e-6);
  // A footprint covering the whole texture selects the 1x1 level: the mean.
  texture.Sample(4.0f, 4.0f, 8.0f, 0.0f, 0.0f, 8.0f, 1, &v);
  EXPECT_NEAR(v, 0.5f, 1.0f / 255.0f);
  // A footprint of 1 texel samples level 0.
  texture.Sample(1.5f, 4.0f, 1.0f, 0.0f, 0.0f, 1.0f, 8, &v);
  EXPECT_NEAR(v, 0.0f, 1e-6);
  // Anisotropic: 4 texels long along s, 1 along t: averages across the edge without blurring in t.
  texture.Sample(4.0f, 4.0f, 4.0f, 0.0f, 0.0f, 1.0f, 8, &v);
  EXPECT_NEAR(v, 0.5f, 0.02f);
}

TEST(Texture, RejectsUnsupportedImages) {
  // Braces: clang parses Texture(cv::Mat()) inside EXPECT_THROW as a declaration.
  EXPECT_THROW(Texture{cv::Mat()}, InvalidArgument);
  EXPECT_THROW(Texture(cv::Mat(4, 4, CV_32FC1)), InvalidArgument);
}

TEST(ProceduralTexture, DeterministicPerSeedAndDifferentAcrossSeeds) {
  ProceduralTextureOptions o;
  o.width = 300;
  o.height = 200;
  o.num_decals = 2;
  o.num_strips = 3;
  const cv::Mat a = MakeProceduralTextureImage(o, 7), b = MakeProceduralTextureImage(o, 7);
  const cv::Mat c = MakeProceduralTextureImage(o, 8);
  ASSERT_EQ(a.size(), cv::Size(300, 200));
  ASSERT_EQ(a.type(), CV_8UC1);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a, c, cv::NORM_L1) / a.total(), 5.0);
  o.colour = true;
  EXPECT_EQ(MakeProceduralTextureImage(o, 7).type(), CV_8UC3);
}

// Natural-image-like statistics: the mean stays near the base albedo, there is texture at
// every scale (the mip levels keep a decreasing but non-zero contrast) and no flat image.
TEST(ProceduralTexture, HasTheBaseMeanAndContrastAtAllScales) {
  ProceduralTextureOptions o;
  o.width = o.height = 1024;
  o.base_colour = Rgb::Constant(0.5f);
  o.contrast = 0.12f;
  const Texture texture(MakeProceduralTextureImage(o, 3));
  cv::Scalar mean, stddev;
  cv::meanStdDev(texture.LevelImage(0), mean, stddev);
  EXPECT_NEAR(mean[0], 127.5, 12.0);
  EXPECT_GT(stddev[0], 8.0);
  double previous = stddev[0];
  for (int level = 2; level <= 6; level += 2) {
    cv::meanStdDev(texture.LevelImage(level), mean, stddev);
    EXPECT_GT(stddev[0], 2.0) << "level " << level;
    EXPECT_LT(stddev[0], previous + 1e-9) << "level " << level;
    previous = stddev[0];
  }
}

TEST(ProceduralTexture, OptionsAreChecked) {
  ProceduralTextureOptions o;
  std::string why;
  EXPECT_TRUE(o.Check(&why));
  o.min_radius = 0.0f;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_THROW(MakeProceduralTextureImage(o, 1), InvalidArgument);
}

}  // namespace
}  // namespace dfslam::synth
