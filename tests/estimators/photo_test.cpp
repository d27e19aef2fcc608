#include "estimators/map_io/photo.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "estimators/map_io/map_io_error.hpp"
#include "tests/support/temp_dir.hpp"

namespace cmn {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class Photo : public ::testing::Test {
 protected:
  fs::path write(const std::string& name, const std::string& bytes) {
    std::ofstream(tmp_ / name, std::ios::binary) << bytes;
    return tmp_ / name;
  }
  static std::string encode(const std::string& ext, const cv::Mat& m) {
    std::vector<std::uint8_t> buf;
    cv::imencode(ext, m, buf);
    return {buf.begin(), buf.end()};
  }
  void expect_error(const fs::path& p, const std::string& why) {
    try {
      read_photo(p);
      FAIL() << "expected an error for " << p;
    } catch (const MapIoError& e) {
      EXPECT_THAT(e.what(), HasSubstr(p.filename().string()));
      EXPECT_THAT(e.what(), HasSubstr(why));
    }
  }
  cmn::testing::TempDir tmp_{"cmn_photo_test"};
  const fs::path& dir_ = tmp_.path();
};

TEST_F(Photo, ReadsEveryFormatWithItsChannels) {
  cv::Mat bgra(10, 20, CV_8UC4, cv::Scalar(1, 2, 3, 0));
  EXPECT_EQ(read_photo(write("a.png", encode(".png", bgra))).type(), CV_8UC4);
  cv::Mat grey16(10, 20, CV_16U, cv::Scalar(40000));
  EXPECT_EQ(read_photo(write("b.png", encode(".png", grey16))).type(), CV_16U);
  EXPECT_EQ(read_photo(write("c.pgm", encode(".pgm", cv::Mat(10, 20, CV_8U)))).size(), cv::Size(20, 10));
  EXPECT_EQ(read_photo(write("d.bmp", encode(".bmp", cv::Mat(10, 20, CV_8UC3)))).size(), cv::Size(20, 10));
  EXPECT_EQ(read_photo(write("e.jpg", encode(".jpg", cv::Mat(10, 20, CV_8U)))).type(), CV_8UC3);
}

TEST_F(Photo, TruncatedFilesAreRecognisedPerFormat) {
  const cv::Mat m(64, 64, CV_8UC3, cv::Scalar(90, 120, 200));
  for (const std::string ext : {".png", ".jpg", ".bmp", ".pgm"}) {
    const cv::Mat src = ext == ".pgm" ? cv::Mat(64, 64, CV_8U, cv::Scalar(7)) : m;
    const std::string full = encode(ext, src);
    expect_error(write("cut" + ext, full.substr(0, full.size() / 2)), "truncated");
  }
}

TEST_F(Photo, EmptyUnknownAndMissing) {
  expect_error(write("empty.png", ""), "empty");
  expect_error(write("text.png", "hello, I am not a picture"), "not an image");
  expect_error(write("text.jpg", "hello, I am not a picture"), "not an image");
  expect_error(dir_ / "absent.png", "no such file");
  expect_error(dir_, "directory");
}

TEST_F(Photo, AbsurdSizesAreRefusedFromTheHeader) {
  // A PNG whose IHDR claims 30000 x 10 px, with a well-formed end: refused before decoding.
  std::string png = encode(".png", cv::Mat(10, 10, CV_8U));
  png[16] = 0; png[17] = 0; png[18] = static_cast<char>(0x75); png[19] = 0x30;  // 30000
  expect_error(write("huge.png", png), "30000x10");
  // A JPEG whose frame header claims 25000 px wide.
  std::string jpg = encode(".jpg", cv::Mat(10, 10, CV_8U));
  const std::size_t sof = jpg.find("\xff\xc0");
  ASSERT_NE(sof, std::string::npos);
  jpg[sof + 7] = static_cast<char>(25000 >> 8);
  jpg[sof + 8] = static_cast<char>(25000 & 0xff);
  expect_error(write("huge.jpg", jpg), "25000x10");
  expect_error(write("wide.pgm", "P5\n20001 1\n255\n" + std::string(20001, 'x')), "20001x1");
  expect_error(write("zero.pgm", "P5\n0 5\n255\n"), "0 size");
}

// A phone stores the sensor's pixels and an EXIF tag saying how to turn them upright.
TEST_F(Photo, JpegExifOrientationIsApplied) {
  cv::Mat landscape(20, 40, CV_8UC3, cv::Scalar(255, 255, 255));
  landscape(cv::Rect(0, 0, 10, 20)).setTo(cv::Scalar(0, 0, 0));  // dark left edge
  const std::string plain = encode(".jpg", landscape);
  // APP1 "Exif": big-endian TIFF header, one IFD entry: Orientation (0x0112), SHORT, 1, value 6
  // ("rotate 90 degrees clockwise to view").
  const std::string tiff = std::string("MM\0\x2a\0\0\0\x08", 8) + std::string("\0\x01", 2) +
                           std::string("\x01\x12\0\x03\0\0\0\x01\0\x06\0\0", 12) +
                           std::string("\0\0\0\0", 4);
  const std::string payload = std::string("Exif\0\0", 6) + tiff;
  const std::size_t len = payload.size() + 2;
  const std::string app1 = std::string("\xff\xe1", 2) + static_cast<char>(len >> 8) +
                           static_cast<char>(len & 0xff) + payload;
  const std::string tagged = plain.substr(0, 2) + app1 + plain.substr(2);
  const cv::Mat upright = read_photo(write("phone.jpg", tagged));
  ASSERT_EQ(upright.size(), cv::Size(20, 40));  // turned to portrait
  // Rotated clockwise, the dark left edge is now the top.
  EXPECT_LT(cv::mean(upright(cv::Rect(0, 0, 20, 8)))[0], 60.0);
  EXPECT_GT(cv::mean(upright(cv::Rect(0, 30, 20, 10)))[0], 200.0);
}


// ---- Between image.hpp's types and OpenCV's. ----

Image two_pixels(int channels, int bit_depth, std::vector<std::uint16_t> samples) {
  Image image;
  image.width = 2;
  image.height = 1;
  image.channels = channels;
  image.bit_depth = bit_depth;
  image.samples = std::move(samples);
  return image;
}

TEST(PhotoConversions, ToMatIsOpenCvsChannelOrder) {
  const cv::Mat grey = to_mat(two_pixels(1, 8, {7, 200}));
  ASSERT_EQ(grey.type(), CV_8UC1);
  EXPECT_EQ(grey.at<std::uint8_t>(0, 1), 200);
  // Grey + alpha has no OpenCV layout of its own: imdecode gives BGRA.
  const cv::Mat grey_alpha = to_mat(two_pixels(2, 8, {7, 0, 200, 255}));
  ASSERT_EQ(grey_alpha.type(), CV_8UC4);
  EXPECT_EQ(grey_alpha.at<cv::Vec4b>(0, 0), cv::Vec4b(7, 7, 7, 0));
  const cv::Mat rgb = to_mat(two_pixels(3, 8, {1, 2, 3, 4, 5, 6}));
  ASSERT_EQ(rgb.type(), CV_8UC3);
  EXPECT_EQ(rgb.at<cv::Vec3b>(0, 1), cv::Vec3b(6, 5, 4));
  const cv::Mat rgba16 = to_mat(two_pixels(4, 16, {1, 2, 3, 4, 60000, 50000, 40000, 30000}));
  ASSERT_EQ(rgba16.type(), CV_16UC4);
  EXPECT_EQ(rgba16.at<cv::Vec4w>(0, 1), cv::Vec4w(40000, 50000, 60000, 30000));
  EXPECT_TRUE(to_mat(Image{}).empty());
  EXPECT_THROW(to_mat(two_pixels(3, 8, {1, 2, 3})), std::invalid_argument);  // too few samples
  EXPECT_THROW(to_mat(two_pixels(1, 12, {1, 2})), std::invalid_argument);
}

TEST(PhotoConversions, ToImageInvertsToMat) {
  for (const Image& image : {two_pixels(1, 8, {7, 200}), two_pixels(3, 8, {1, 2, 3, 4, 5, 6}),
                             two_pixels(4, 16, {1, 2, 3, 4, 60000, 50000, 40000, 30000})}) {
    const Image back = to_image(to_mat(image));
    EXPECT_EQ(back.width, image.width);
    EXPECT_EQ(back.channels, image.channels);
    EXPECT_EQ(back.bit_depth, image.bit_depth);
    EXPECT_EQ(back.samples, image.samples);
  }
  EXPECT_THROW(to_image(cv::Mat(2, 2, CV_8UC2)), std::invalid_argument);
  EXPECT_THROW(to_image(cv::Mat(2, 2, CV_32FC1)), std::invalid_argument);
}

TEST(PhotoConversions, CanvasAndBgrMat) {
  Canvas canvas(3, 2, {10, 20, 30});
  canvas.set(2, 1, {200, 100, 50});
  const cv::Mat bgr = to_mat(canvas);
  ASSERT_EQ(bgr.type(), CV_8UC3);
  ASSERT_EQ(bgr.size(), cv::Size(3, 2));
  EXPECT_EQ(bgr.at<cv::Vec3b>(1, 2), cv::Vec3b(50, 100, 200));
  EXPECT_EQ(bgr.at<cv::Vec3b>(0, 0), cv::Vec3b(30, 20, 10));
  const Canvas back = from_mat(bgr);
  EXPECT_EQ(back.width, 3);
  EXPECT_EQ(back.rgb, canvas.rgb);
  // A submatrix (not continuous) converts by its rows.
  EXPECT_EQ(from_mat(bgr(cv::Rect(1, 1, 2, 1))).at(1, 0), (Rgb{200, 100, 50}));
  EXPECT_EQ(from_mat(cv::Mat(1, 1, CV_8UC1, cv::Scalar(77))).at(0, 0), (Rgb{77, 77, 77}));
  EXPECT_EQ(from_mat(cv::Mat(1, 1, CV_8UC4, cv::Scalar(1, 2, 3, 0))).at(0, 0), (Rgb{3, 2, 1}));
  EXPECT_THROW(from_mat(cv::Mat(1, 1, CV_16UC3)), std::invalid_argument);
}

// PNG and PGM are decoded by image.hpp's decoder; the result is what imdecode gives.
TEST_F(Photo, PngAndPgmAreWhatImdecodeGives) {
  cv::Mat bgra(9, 13, CV_8UC4);
  cv::randu(bgra, 0, 256);
  const cv::Mat png = read_photo(write("p.png", encode(".png", bgra)));
  EXPECT_EQ(cv::norm(png, bgra, cv::NORM_INF), 0.0);
  cv::Mat grey16(9, 13, CV_16UC1);
  cv::randu(grey16, 0, 65536);
  const cv::Mat pgm = read_photo(write("p.pgm", encode(".pgm", grey16)));
  ASSERT_EQ(pgm.type(), CV_16UC1);
  EXPECT_EQ(cv::norm(pgm, grey16, cv::NORM_INF), 0.0);
}

}  // namespace
}  // namespace cmn
