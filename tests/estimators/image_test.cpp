// image.hpp's decoder and encoder, checked against OpenCV's imdecode on the same bytes (the reader
// cmnd used before) and against values worked out from the PNG and Netpbm specifications.

#include "estimators/map_io/image.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "estimators/map_io/atomic_file.hpp"
#include "estimators/map_io/map_io_error.hpp"
#include "estimators/map_io/photo.hpp"
#include "tests/support/png_builder.hpp"
#include "tests/support/temp_dir.hpp"

namespace cmn {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::Not;
using cmn::testing::PngSpec;
using cmn::testing::build_png;
using namespace std::string_literals;

std::string text_of(const std::vector<std::uint8_t>& bytes) { return {bytes.begin(), bytes.end()}; }

cv::Mat opencv_decode(const std::string& bytes) {
  const std::vector<std::uint8_t> buf(bytes.begin(), bytes.end());
  return cv::imdecode(buf, cv::IMREAD_UNCHANGED);
}

std::string opencv_encode(const std::string& ext, const cv::Mat& m) {
  std::vector<std::uint8_t> buf;
  EXPECT_TRUE(cv::imencode(ext, m, buf));
  return text_of(buf);
}

// Same type, size and every sample.
::testing::AssertionResult same_mat(const cv::Mat& ours, const cv::Mat& opencv) {
  if (ours.type() != opencv.type() || ours.size() != opencv.size()) {
    return ::testing::AssertionFailure() << "ours " << ours.cols << "x" << ours.rows << " type " << ours.type()
                                         << ", OpenCV's " << opencv.cols << "x" << opencv.rows << " type "
                                         << opencv.type();
  }
  if (ours.empty()) return ::testing::AssertionSuccess();
  const double d = cv::norm(ours, opencv, cv::NORM_INF);
  if (d != 0.0) return ::testing::AssertionFailure() << "samples differ by up to " << d;
  return ::testing::AssertionSuccess();
}

// The message of the MapIoError that decoding throws, or "no error".
std::string error_of(const std::string& bytes, const fs::path& name = "map.img") {
  try {
    decode_image(bytes, name);
  } catch (const MapIoError& e) {
    return e.what();
  }
  return "no error";
}

std::vector<std::uint16_t> random_samples(std::size_t n, int max_value, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> v(0, max_value);
  std::vector<std::uint16_t> out(n);
  for (auto& s : out) s = static_cast<std::uint16_t>(v(rng));
  return out;
}

PngSpec random_spec(int width, int height, int colour_type, int bit_depth, bool interlaced, unsigned seed) {
  PngSpec s;
  s.width = width;
  s.height = height;
  s.colour_type = colour_type;
  s.bit_depth = bit_depth;
  s.interlaced = interlaced;
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height) *
                        static_cast<std::size_t>(cmn::testing::png_channels(colour_type));
  if (colour_type == 3) {
    const int entries = std::min(256, 1 << bit_depth);
    const std::vector<std::uint16_t> rgb = random_samples(static_cast<std::size_t>(entries) * 3, 255, seed + 1);
    for (int i = 0; i < entries; ++i) {
      s.palette.push_back({static_cast<std::uint8_t>(rgb[static_cast<std::size_t>(3 * i)]),
                           static_cast<std::uint8_t>(rgb[static_cast<std::size_t>(3 * i + 1)]),
                           static_cast<std::uint8_t>(rgb[static_cast<std::size_t>(3 * i + 2)])});
    }
    s.samples = random_samples(n, entries - 1, seed);
  } else {
    s.samples = random_samples(n, (1 << bit_depth) - 1, seed);
  }
  return s;
}

// ---- Round trips. ----

TEST(ImageCodec, GreyRoundTrip) {
  const int w = 41, h = 17;
  std::vector<std::uint8_t> grey(static_cast<std::size_t>(w * h));
  for (std::size_t i = 0; i < grey.size(); ++i) grey[i] = static_cast<std::uint8_t>((i * 37) % 256);
  const std::string png = text_of(encode_grey_png(w, h, grey));
  const Image back = decode_image(png, "grey.png");
  EXPECT_EQ(back.width, w);
  EXPECT_EQ(back.height, h);
  EXPECT_EQ(back.channels, 1);
  EXPECT_EQ(back.bit_depth, 8);
  EXPECT_EQ(back.samples, std::vector<std::uint16_t>(grey.begin(), grey.end()));
  // Another decoder reads the same.
  EXPECT_TRUE(same_mat(to_mat(back), opencv_decode(png)));
}

TEST(ImageCodec, RgbRoundTrip) {
  Canvas canvas(29, 13);
  const std::vector<std::uint16_t> noise = random_samples(canvas.rgb.size(), 255, 4);
  for (std::size_t i = 0; i < noise.size(); ++i) canvas.rgb[i] = static_cast<std::uint8_t>(noise[i]);
  const std::string png = text_of(encode_png(canvas));
  const Image back = decode_image(png, "rgb.png");
  EXPECT_EQ(back.channels, 3);
  EXPECT_EQ(back.bit_depth, 8);
  EXPECT_EQ(back.samples, std::vector<std::uint16_t>(canvas.rgb.begin(), canvas.rgb.end()));
  const cv::Mat opencv = opencv_decode(png);
  EXPECT_TRUE(same_mat(to_mat(canvas), opencv));
}

TEST(ImageCodec, EncodingRefusesWhatIsNotAnImage) {
  EXPECT_THROW(encode_png(Canvas()), std::invalid_argument);
  Canvas short_of_bytes(4, 4);
  short_of_bytes.rgb.pop_back();
  EXPECT_THROW(encode_png(short_of_bytes), std::invalid_argument);
  EXPECT_THROW(encode_grey_png(3, 3, std::vector<std::uint8_t>(8)), std::invalid_argument);
  EXPECT_THROW(encode_grey_png(0, 0, {}), std::invalid_argument);
}

TEST(ImageCanvas, FillSetAndClipping) {
  Canvas c(3, 2, {1, 2, 3});
  EXPECT_EQ(c.rgb.size(), 18u);
  EXPECT_EQ(c.at(2, 1), (Rgb{1, 2, 3}));
  EXPECT_EQ(Canvas(1, 1).at(0, 0), (Rgb{255, 255, 255}));  // white by default
  c.set(1, 0, {9, 8, 7});
  EXPECT_EQ(c.at(1, 0), (Rgb{9, 8, 7}));
  const std::vector<std::uint8_t> before = c.rgb;
  c.set(-1, 0, {0, 0, 0});
  c.set(3, 1, {0, 0, 0});
  c.set(0, 2, {0, 0, 0});
  EXPECT_EQ(c.rgb, before);
  EXPECT_TRUE(Canvas(0, 5).empty());
  EXPECT_THROW(Canvas(-1, 5), std::invalid_argument);
}

TEST(ImageWritePng, WritesAtomicallyAndOnlyPng) {
  cmn::testing::TempDir dir("cmn_image_test");
  Canvas c(5, 4, {10, 200, 30});
  write_png(dir / "out.PNG", c);
  const Image back = read_image(dir / "out.PNG");
  EXPECT_EQ(back.samples, std::vector<std::uint16_t>(c.rgb.begin(), c.rgb.end()));
  EXPECT_THAT([&] { write_png(dir / "out.jpg", c); },
              ::testing::ThrowsMessage<MapIoError>(AllOf(HasSubstr("out.jpg"), HasSubstr(".png"))));
  EXPECT_THAT([&] { write_png(dir / "missing" / "out.png", c); },
              ::testing::ThrowsMessage<MapIoError>(HasSubstr("out.png")));
  EXPECT_THAT([&] { write_png(dir / "empty.png", Canvas()); },
              ::testing::ThrowsMessage<MapIoError>(AllOf(HasSubstr("empty.png"), HasSubstr("cannot encode"))));
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"out.PNG"}));
}

// ---- PNG: every colour type and bit depth, interlaced or not, against OpenCV. ----

struct PngCase {
  int colour_type;
  int bit_depth;
  bool interlaced;
};

void PrintTo(const PngCase& c, std::ostream* os) {
  *os << "colour type " << c.colour_type << ", " << c.bit_depth << " bits" << (c.interlaced ? ", interlaced" : "");
}

std::string case_name(const ::testing::TestParamInfo<PngCase>& info) {
  static const char* kNames[] = {"grey", "", "rgb", "palette", "grey_alpha", "", "rgba"};
  return std::string(kNames[info.param.colour_type]) + std::to_string(info.param.bit_depth) +
         (info.param.interlaced ? "_interlaced" : "");
}

std::vector<PngCase> every_png_case() {
  std::vector<PngCase> cases;
  const std::vector<std::pair<int, std::vector<int>>> depths = {
      {0, {1, 2, 4, 8, 16}}, {2, {8, 16}}, {3, {1, 2, 4, 8}}, {4, {8, 16}}, {6, {8, 16}}};
  for (const bool interlaced : {false, true}) {
    for (const auto& [type, ds] : depths) {
      for (const int d : ds) cases.push_back({type, d, interlaced});
    }
  }
  return cases;
}

class ImagePngColourTypes : public ::testing::TestWithParam<PngCase> {};

TEST_P(ImagePngColourTypes, DecodeLikeOpenCvAndAsTheSpecSays) {
  const PngCase& p = GetParam();
  // Odd sizes, and tiny ones whose Adam7 passes are partly empty.
  for (const auto& [w, h] : std::vector<std::pair<int, int>>{{37, 23}, {1, 1}, {3, 2}, {9, 1}}) {
    SCOPED_TRACE(std::to_string(w) + "x" + std::to_string(h));
    const PngSpec spec = random_spec(w, h, p.colour_type, p.bit_depth, p.interlaced,
                                     static_cast<unsigned>(w * 100 + p.colour_type * 10 + p.bit_depth));
    const std::string png = build_png(spec);
    const Image image = decode_image(png, "case.png");
    EXPECT_TRUE(same_mat(to_mat(image), opencv_decode(png)));

    // Independently of OpenCV: a palette becomes its colours, grey of 1, 2 or 4 bits is scaled
    // to 0..255, 16 bits stay as stored.
    ASSERT_EQ(image.width, w);
    ASSERT_EQ(image.height, h);
    EXPECT_EQ(image.bit_depth, p.bit_depth == 16 ? 16 : 8);
    const int file_channels = cmn::testing::png_channels(p.colour_type);
    EXPECT_EQ(image.channels, p.colour_type == 3 ? 3 : file_channels);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const std::size_t at = (static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)) *
                               static_cast<std::size_t>(file_channels);
        if (p.colour_type == 3) {
          const auto& rgb = spec.palette[spec.samples[at]];
          ASSERT_EQ(image.at(x, y, 0), rgb[0]);
          ASSERT_EQ(image.at(x, y, 1), rgb[1]);
          ASSERT_EQ(image.at(x, y, 2), rgb[2]);
        } else if (p.bit_depth < 8) {
          ASSERT_EQ(image.at(x, y), spec.samples[at] * 255 / ((1 << p.bit_depth) - 1));
        } else {
          for (int k = 0; k < file_channels; ++k) ASSERT_EQ(image.at(x, y, k), spec.samples[at + static_cast<std::size_t>(k)]);
        }
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Every, ImagePngColourTypes, ::testing::ValuesIn(every_png_case()), case_name);

TEST(ImagePngTransparency, PaletteWithTrnsGivesRgba) {
  for (const bool interlaced : {false, true}) {
    PngSpec spec = random_spec(19, 11, 3, 4, interlaced, 21);
    spec.trns = {0, 128, 255, 7};  // entries 0..3; the other entries stay opaque
    const std::string png = build_png(spec);
    const Image image = decode_image(png, "p.png");
    ASSERT_EQ(image.channels, 4);
    EXPECT_TRUE(same_mat(to_mat(image), opencv_decode(png)));
    for (int y = 0; y < spec.height; ++y) {
      for (int x = 0; x < spec.width; ++x) {
        const std::uint16_t index = spec.samples[static_cast<std::size_t>(y * spec.width + x)];
        ASSERT_EQ(image.at(x, y, 3), index < 4 ? spec.trns[index] : 255);
      }
    }
  }
}

TEST(ImagePngTransparency, RgbWithTrnsGivesRgba) {
  PngSpec spec = random_spec(8, 8, 2, 8, false, 5);
  spec.samples[0] = 1;  // pixel (0, 0) is the transparent colour
  spec.samples[1] = 2;
  spec.samples[2] = 3;
  spec.trns = {0, 1, 0, 2, 0, 3};  // 16-bit R, G, B
  const std::string png = build_png(spec);
  const Image image = decode_image(png, "rgb.png");
  ASSERT_EQ(image.channels, 4);
  EXPECT_EQ(image.at(0, 0, 3), 0);
  EXPECT_TRUE(same_mat(to_mat(image), opencv_decode(png)));
}

// OpenCV drops the transparency of a grey PNG with tRNS; image.hpp keeps it as alpha, so a map's
// transparent pixels are unknown whichever way the PNG marks them.
TEST(ImagePngTransparency, GreyWithTrnsGivesGreyAlphaWhereOpenCvDropsIt) {
  for (const int depth : {2, 8, 16}) {
    SCOPED_TRACE(depth);
    PngSpec spec = random_spec(13, 7, 0, depth, false, 8);
    const std::uint16_t key = spec.samples[5];
    spec.trns = {static_cast<std::uint8_t>(key >> 8), static_cast<std::uint8_t>(key & 0xff)};
    const std::string png = build_png(spec);
    const Image image = decode_image(png, "g.png");
    ASSERT_EQ(image.channels, 2);
    const cv::Mat opencv = opencv_decode(png);
    ASSERT_EQ(opencv.channels(), 1);
    const std::uint16_t full = depth == 16 ? 65535 : 255;
    for (int y = 0; y < spec.height; ++y) {
      for (int x = 0; x < spec.width; ++x) {
        const std::uint16_t stored = spec.samples[static_cast<std::size_t>(y * spec.width + x)];
        const int opencv_grey = depth == 16 ? opencv.at<std::uint16_t>(y, x) : opencv.at<std::uint8_t>(y, x);
        ASSERT_EQ(image.at(x, y, 0), opencv_grey);
        ASSERT_EQ(image.at(x, y, 1), stored == key ? 0 : full);
      }
    }
  }
}

// ---- PGM / PPM. ----

TEST(ImageNetpbm, BinaryAndPlainMatchOpenCv) {
  cv::Mat grey(23, 31, CV_8UC1), grey16(23, 31, CV_16UC1), bgr(23, 31, CV_8UC3), bgr16(5, 7, CV_16UC3);
  cv::randu(grey, 0, 256);
  cv::randu(grey16, 0, 65536);
  cv::randu(bgr, 0, 256);
  cv::randu(bgr16, 0, 65536);
  for (const auto& [name, bytes] : std::vector<std::pair<std::string, std::string>>{
           {"P5 8-bit", opencv_encode(".pgm", grey)},
           {"P5 16-bit", opencv_encode(".pgm", grey16)},
           {"P6 8-bit", opencv_encode(".ppm", bgr)},
           {"P6 16-bit", opencv_encode(".ppm", bgr16)},
           {"P2 with comments", "P2\n# a comment\n3 2 # another\n255\n0 1 2\n# in the raster\n253 254 255\n"},
           {"P3", "P3 2 1 255 10 20 30 200 100 0\n"},  // OpenCV needs a byte after the last sample
           {"P5 with a comment after the magic", "P5 #x\n2 1\n255\n\x01\x02"},
       }) {
    SCOPED_TRACE(name);
    const Image image = decode_image(bytes, "n.pgm");
    EXPECT_TRUE(same_mat(to_mat(image), opencv_decode(bytes)));
  }
}

// OpenCV refuses this (it reads one byte past the last sample); the format does not ask for one.
TEST(ImageNetpbm, PlainWithoutAFinalNewline) {
  EXPECT_EQ(decode_image("P2 2 1 255 7 8", "p.pgm").samples, (std::vector<std::uint16_t>{7, 8}));
}

TEST(ImageNetpbm, SixteenBitsAreBigEndian) {
  const Image image = decode_image(std::string("P5 2 1 65535\n\x12\x34\xfe\x01", 17), "be.pgm");
  EXPECT_EQ(image.bit_depth, 16);
  EXPECT_EQ(image.samples, (std::vector<std::uint16_t>{0x1234, 0xfe01}));
}

// Netpbm's samples mean v / maxval. (OpenCV scales plain PGM so but not binary, and keeps a maxval
// over 255 as stored.)
TEST(ImageNetpbm, MaxvalIsScaledToTheFullRange) {
  EXPECT_EQ(decode_image("P2 3 1 100 0 50 100", "a.pgm").samples, (std::vector<std::uint16_t>{0, 128, 255}));
  EXPECT_EQ(decode_image("P5 3 1 100\n\x00\x32\x64"s, "b.pgm").samples, (std::vector<std::uint16_t>{0, 128, 255}));
  EXPECT_EQ(decode_image("P2 2 1 1 0 1", "c.pgm").samples, (std::vector<std::uint16_t>{0, 255}));
  const Image wide = decode_image("P2 2 1 1000 1 1000", "d.pgm");
  EXPECT_EQ(wide.bit_depth, 16);
  EXPECT_EQ(wide.samples, (std::vector<std::uint16_t>{66, 65535}));  // 65.535 rounds to 66
}

// ---- Bad input: one kind per test, each a MapIoError naming the file. ----

TEST(ImageBadInput, Empty) { EXPECT_THAT(error_of("", "e.png"), AllOf(HasSubstr("e.png"), HasSubstr("empty"))); }

TEST(ImageBadInput, TruncatedPngAtEveryStage) {
  const std::string png = build_png(random_spec(40, 30, 2, 8, false, 2));
  const std::size_t idat = cmn::testing::find_chunk(png, "IDAT");
  ASSERT_NE(idat, std::string::npos);
  // Inside the signature, inside IHDR, at the first IDAT, inside the image data, inside IEND, and
  // one byte short.
  for (const std::size_t cut : {std::size_t{1}, std::size_t{7}, std::size_t{8}, std::size_t{20}, std::size_t{33}, idat,
                                idat + 30, png.size() / 2, png.size() - 12, png.size() - 5, png.size() - 1}) {
    SCOPED_TRACE(cut);
    const std::string e = error_of(png.substr(0, cut), "cut.png");
    EXPECT_THAT(e, HasSubstr("cut.png"));
    EXPECT_THAT(e, HasSubstr(cut < 8 ? "not an image" : "truncated PNG"));
  }
}

// The file ends well (IEND) but the image data stops early: libpng's own check.
TEST(ImageBadInput, MissingImageData) {
  std::string png = build_png(random_spec(40, 30, 2, 8, false, 2));
  const std::size_t first = cmn::testing::find_chunk(png, "IDAT");
  ASSERT_NE(first, std::string::npos);
  // Drop the second of the two IDAT chunks: from the end of the first to IEND.
  const std::size_t second = cmn::testing::find_chunk(png, "IDAT", first + 12 + cmn::testing::chunk_length(png, first));
  ASSERT_NE(second, std::string::npos);
  png.erase(second, png.size() - 12 - second);
  EXPECT_THAT(error_of(png, "short.png"), AllOf(HasSubstr("short.png"), HasSubstr("corrupt PNG")));
}

TEST(ImageBadInput, CorruptCrc) {
  std::string png = build_png(random_spec(40, 30, 0, 8, false, 3));
  const std::size_t idat = cmn::testing::find_chunk(png, "IDAT");
  const std::size_t crc_at = cmn::testing::crc_offset(png, idat);
  png[crc_at] = static_cast<char>(png[crc_at] ^ 0x40);
  EXPECT_THAT(error_of(png, "crc.png"), AllOf(HasSubstr("crc.png"), HasSubstr("corrupt PNG"), HasSubstr("CRC")));
}

TEST(ImageBadInput, CorruptZlibData) {
  std::string png = build_png(random_spec(40, 30, 0, 8, false, 3));
  const std::size_t idat = cmn::testing::find_chunk(png, "IDAT");
  png[idat + 8] = '\x0f';  // a zlib header with an unknown compression method
  cmn::testing::reseal_chunk(png, idat);
  EXPECT_THAT(error_of(png, "zlib.png"), AllOf(HasSubstr("zlib.png"), HasSubstr("corrupt PNG")));
  // Garbage in the middle of the compressed stream, the CRC made to match.
  std::string png2 = build_png(random_spec(40, 30, 0, 8, false, 3));
  for (std::size_t i = 2; i < 40; ++i) png2[idat + 8 + i] = static_cast<char>(0xff);
  cmn::testing::reseal_chunk(png2, idat);
  EXPECT_THAT(error_of(png2, "zlib2.png"), AllOf(HasSubstr("zlib2.png"), HasSubstr("corrupt PNG")));
}

TEST(ImageBadInput, AbsurdIhdrSizeIsRefusedFromTheHeader) {
  std::string png = build_png(random_spec(10, 10, 0, 8, false, 1));
  // Width 30000 (the IHDR CRC left stale: the size is judged before any chunk is read).
  png[16] = 0;
  png[17] = 0;
  png[18] = static_cast<char>(30000 >> 8);
  png[19] = static_cast<char>(30000 & 0xff);
  EXPECT_THAT(error_of(png, "huge.png"), AllOf(HasSubstr("huge.png"), HasSubstr("30000x10 px, over 20000 px a side")));
  png[16] = static_cast<char>(0x80);  // 2^31 + 30000: not read as negative
  EXPECT_THAT(error_of(png, "huge.png"), HasSubstr("2147513648x10 px"));
  std::string zero = build_png(random_spec(10, 10, 0, 8, false, 1));
  zero[20] = zero[21] = zero[22] = zero[23] = 0;
  EXPECT_THAT(error_of(zero, "zero.png"), HasSubstr("0 size"));
  std::string no_ihdr = build_png(random_spec(10, 10, 0, 8, false, 1));
  no_ihdr.replace(12, 4, "IHDX");
  EXPECT_THAT(error_of(no_ihdr, "x.png"), HasSubstr("without an IHDR"));
}

TEST(ImageBadInput, UnsupportedIhdrValues) {
  std::string png = build_png(random_spec(10, 10, 0, 8, false, 1));
  png[24] = 3;  // bit depth 3 does not exist
  cmn::testing::reseal_chunk(png, 8);
  EXPECT_THAT(error_of(png, "d3.png"), AllOf(HasSubstr("d3.png"), HasSubstr("corrupt PNG")));
}

TEST(ImageBadInput, PgmHeaderLies) {
  const auto e = [](const std::string& bytes) { return error_of(bytes, "lie.pgm"); };
  EXPECT_THAT(e("P5\n100 100\n255\n" + std::string(5000, '\xfe')), AllOf(HasSubstr("lie.pgm"), HasSubstr("truncated PGM")));
  EXPECT_THAT(e("P5\n10 10\n65535\n" + std::string(199, '\x01')), HasSubstr("truncated PGM"));  // 2 bytes a sample
  EXPECT_THAT(e("P6\n10 10\n255\n" + std::string(299, '\x01')), HasSubstr("truncated PPM"));
  EXPECT_THAT(e("P2\n3 3\n255\n1 2 3 4 5 6 7 8"), HasSubstr("truncated PGM"));
  EXPECT_THAT(e("P2\n2 1\n255\n1 x"), AllOf(HasSubstr("corrupt PGM"), HasSubstr("'x'")));
  EXPECT_THAT(e("P2\n2 1\n100\n1 101"), AllOf(HasSubstr("sample 1 is 101"), HasSubstr("maxval 100")));
  EXPECT_THAT(e("P5\n2 1\n100\n\x01\xff"), HasSubstr("over its maxval 100"));
  EXPECT_THAT(e("P5\n2 1\n0\n\x01\x01"), HasSubstr("maxval 0 is outside 1..65535"));
  EXPECT_THAT(e("P5\n2 1\n65536\n\x01\x01"), HasSubstr("maxval 65536"));
  EXPECT_THAT(e("P5\nten 1\n255\n"), AllOf(HasSubstr("malformed PGM header"), HasSubstr("width")));
  EXPECT_THAT(e("P5\n2 1\n"), AllOf(HasSubstr("truncated PGM header"), HasSubstr("maxval")));
  EXPECT_THAT(e("P5\n2 1\n255"), HasSubstr("truncated PGM"));
  EXPECT_THAT(e("P5\n20001 1\n255\n" + std::string(20001, 'x')), HasSubstr("20001x1 px, over 20000 px a side"));
  EXPECT_THAT(e("P5\n99999999999 1\n255\n"), HasSubstr("more than 9 digits"));
  EXPECT_THAT(e("P5\n0 5\n255\n"), HasSubstr("0 size"));
  // An absurd plain PGM is refused from its header too: it cannot hold that many samples.
  EXPECT_THAT(e("P2\n20000 20000\n255\n0 0 0"), HasSubstr("truncated PGM"));
}

TEST(ImageBadInput, PhotoFormatsAreRefusedByName) {
  const std::string jpeg = opencv_encode(".jpg", cv::Mat(8, 8, CV_8UC3, cv::Scalar(1, 2, 3)));
  EXPECT_THAT(error_of(jpeg, "room.jpg"),
              AllOf(HasSubstr("room.jpg"), HasSubstr("a JPEG"), HasSubstr("cmnd reads PNG and PGM/PPM"),
                    HasSubstr("photos are imported with cmn-map")));
  EXPECT_THAT(error_of(opencv_encode(".bmp", cv::Mat(8, 8, CV_8UC1)), "m.bmp"), AllOf(HasSubstr("a BMP"), HasSubstr("cmn-map")));
  EXPECT_THAT(error_of("P4\n8 1\n\xff", "m.pbm"), HasSubstr("a PBM bitmap"));
  EXPECT_THAT(error_of("GIF89a\x01\x00\x01\x00"s, "m.gif"), AllOf(HasSubstr("a GIF"), HasSubstr("convert it to PNG")));
  EXPECT_THAT(error_of("II*\0\x08\0\0\0"s, "m.tif"), HasSubstr("a TIFF"));
  EXPECT_THAT(error_of("RIFF\x10\0\0\0WEBPVP8 "s, "m.webp"), HasSubstr("a WebP"));
  EXPECT_THAT(error_of("RIFF"s, "short.webp"), HasSubstr("not an image"));
  EXPECT_THAT(error_of("hello, I am not a picture", "m.png"),
              AllOf(HasSubstr("m.png"), HasSubstr("not an image cmnd reads")));
}

TEST(ImageBadInput, MissingFileOrDirectory) {
  cmn::testing::TempDir dir("cmn_image_test");
  EXPECT_THAT([&] { read_image(dir / "absent.png"); },
              ::testing::ThrowsMessage<MapIoError>(AllOf(HasSubstr("absent.png"), HasSubstr("no such file"))));
  EXPECT_THAT([&] { read_image(dir.path()); }, ::testing::ThrowsMessage<MapIoError>(HasSubstr("directory")));
}

// libpng prints its complaints unless told not to; a daemon's log must not get them.
TEST(ImageBadInput, NothingIsPrinted) {
  std::string crc = build_png(random_spec(40, 30, 0, 8, false, 3));
  const std::size_t crc_at = cmn::testing::crc_offset(crc, cmn::testing::find_chunk(crc, "IDAT"));
  crc[crc_at] = static_cast<char>(crc[crc_at] ^ 0x40);
  // A tEXt chunk with a bad CRC, after IHDR: libpng warns and goes on.
  std::string text_chunk = cmn::testing::png_chunk("tEXt", "Comment\0x"s);
  text_chunk.back() = static_cast<char>(text_chunk.back() ^ 1);
  std::string ancillary = build_png(random_spec(4, 4, 0, 8, false, 3));
  ancillary.insert(33, text_chunk);
  ::testing::internal::CaptureStderr();
  ::testing::internal::CaptureStdout();
  EXPECT_THAT(error_of(crc), HasSubstr("CRC"));
  const std::string text = error_of(ancillary, "text.png");
  const std::string out = ::testing::internal::GetCapturedStdout();
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(err, "");
  EXPECT_EQ(out, "");
  EXPECT_EQ(text, "no error");
}

// ---- Every real map decodes as OpenCV decodes it. ----

TEST(ImageSharedMaps, EveryPngAndPgmDecodesAsOpenCvDoes) {
  const fs::path root = CMN_SHARED_MAPS;
  if (!fs::is_directory(root)) GTEST_SKIP() << "no shared maps at " << root;
  std::size_t compared = 0;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (!entry.is_regular_file() || (ext != ".png" && ext != ".pgm")) continue;
    SCOPED_TRACE(entry.path().string());
    const std::string bytes = read_file(entry.path());
    EXPECT_TRUE(same_mat(to_mat(decode_image(bytes, entry.path())), opencv_decode(bytes)));
    ++compared;
  }
  EXPECT_GE(compared, 30u);  // 13 PGM and 17 PNG maps in ../shared/maps today
}

}  // namespace
}  // namespace cmn
