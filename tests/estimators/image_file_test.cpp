#include "estimators/map_io/image_file.hpp"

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

class ImageFile : public ::testing::Test {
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
      read_image(p);
      FAIL() << "expected an error for " << p;
    } catch (const MapIoError& e) {
      EXPECT_THAT(e.what(), HasSubstr(p.filename().string()));
      EXPECT_THAT(e.what(), HasSubstr(why));
    }
  }
  cmn::testing::TempDir tmp_{"cmn_image_file_test"};
  const fs::path& dir_ = tmp_.path();
};

TEST_F(ImageFile, ReadsEveryFormatWithItsChannels) {
  cv::Mat bgra(10, 20, CV_8UC4, cv::Scalar(1, 2, 3, 0));
  EXPECT_EQ(read_image(write("a.png", encode(".png", bgra))).type(), CV_8UC4);
  cv::Mat grey16(10, 20, CV_16U, cv::Scalar(40000));
  EXPECT_EQ(read_image(write("b.png", encode(".png", grey16))).type(), CV_16U);
  EXPECT_EQ(read_image(write("c.pgm", encode(".pgm", cv::Mat(10, 20, CV_8U)))).size(), cv::Size(20, 10));
  EXPECT_EQ(read_image(write("d.bmp", encode(".bmp", cv::Mat(10, 20, CV_8UC3)))).size(), cv::Size(20, 10));
  EXPECT_EQ(read_image(write("e.jpg", encode(".jpg", cv::Mat(10, 20, CV_8U)))).type(), CV_8UC3);
}

TEST_F(ImageFile, TruncatedFilesAreRecognisedPerFormat) {
  const cv::Mat m(64, 64, CV_8UC3, cv::Scalar(90, 120, 200));
  for (const std::string ext : {".png", ".jpg", ".bmp", ".pgm"}) {
    const cv::Mat src = ext == ".pgm" ? cv::Mat(64, 64, CV_8U, cv::Scalar(7)) : m;
    const std::string full = encode(ext, src);
    expect_error(write("cut" + ext, full.substr(0, full.size() / 2)), "truncated");
  }
}

TEST_F(ImageFile, EmptyUnknownAndMissing) {
  expect_error(write("empty.png", ""), "empty");
  expect_error(write("text.png", "hello, I am not a picture"), "not an image");
  expect_error(dir_ / "absent.png", "no such file");
  expect_error(dir_, "directory");
}

TEST_F(ImageFile, AbsurdSizesAreRefusedFromTheHeader) {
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
TEST_F(ImageFile, JpegExifOrientationIsApplied) {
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
  const cv::Mat upright = read_image(write("phone.jpg", tagged));
  ASSERT_EQ(upright.size(), cv::Size(20, 40));  // turned to portrait
  // Rotated clockwise, the dark left edge is now the top.
  EXPECT_LT(cv::mean(upright(cv::Rect(0, 0, 20, 8)))[0], 60.0);
  EXPECT_GT(cv::mean(upright(cv::Rect(0, 30, 20, 10)))[0], 200.0);
}

}  // namespace
}  // namespace cmn
