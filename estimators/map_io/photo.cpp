#include "estimators/map_io/photo.hpp"

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace cmn {

namespace {

std::string size_text(std::uint64_t w, std::uint64_t h) { return std::to_string(w) + "x" + std::to_string(h); }

// Copies one pixel's samples from Image order (grey, grey + alpha, RGB, RGBA) to OpenCV order.
template <typename T>
void image_to_mat(const Image& image, cv::Mat& out) {
  const auto c = static_cast<std::size_t>(image.channels);
  const int oc = out.channels();
  for (int y = 0; y < image.height; ++y) {
    T* row = out.ptr<T>(y);
    const std::uint16_t* src = image.samples.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(image.width) * c;
    for (int x = 0; x < image.width; ++x, src += c) {
      T* px = row + static_cast<std::ptrdiff_t>(x) * oc;
      switch (image.channels) {
        case 1: px[0] = static_cast<T>(src[0]); break;
        case 2: px[0] = px[1] = px[2] = static_cast<T>(src[0]); px[3] = static_cast<T>(src[1]); break;
        case 3: px[0] = static_cast<T>(src[2]); px[1] = static_cast<T>(src[1]); px[2] = static_cast<T>(src[0]); break;
        default:
          px[0] = static_cast<T>(src[2]);
          px[1] = static_cast<T>(src[1]);
          px[2] = static_cast<T>(src[0]);
          px[3] = static_cast<T>(src[3]);
          break;
      }
    }
  }
}

template <typename T>
void mat_to_image(const cv::Mat& mat, Image& out) {
  const int c = mat.channels();
  std::size_t i = 0;
  for (int y = 0; y < mat.rows; ++y) {
    const T* row = mat.ptr<T>(y);
    for (int x = 0; x < mat.cols; ++x) {
      const T* px = row + static_cast<std::ptrdiff_t>(x) * c;
      if (c == 1) {
        out.samples[i++] = px[0];
        continue;
      }
      out.samples[i++] = px[2];
      out.samples[i++] = px[1];
      out.samples[i++] = px[0];
      if (c == 4) out.samples[i++] = px[3];
    }
  }
}

}  // namespace

cv::Mat to_mat(const Image& image) {
  if (image.empty()) return {};
  const bool consistent = image.width > 0 && image.height > 0 && image.channels >= 1 && image.channels <= 4 &&
                          (image.bit_depth == 8 || image.bit_depth == 16) &&
                          image.samples.size() == static_cast<std::size_t>(image.width) *
                                                      static_cast<std::size_t>(image.height) *
                                                      static_cast<std::size_t>(image.channels);
  if (!consistent) {
    throw std::invalid_argument("to_mat: an image of " + size_text(static_cast<std::uint64_t>(image.width), static_cast<std::uint64_t>(image.height)) + " px, " +
                                std::to_string(image.channels) + " channels of " + std::to_string(image.bit_depth) +
                                " bits and " + std::to_string(image.samples.size()) + " samples");
  }
  const int channels = image.channels == 2 ? 4 : image.channels;
  cv::Mat out(image.height, image.width, CV_MAKETYPE(image.bit_depth == 16 ? CV_16U : CV_8U, channels));
  if (image.bit_depth == 16) {
    image_to_mat<std::uint16_t>(image, out);
  } else {
    image_to_mat<std::uint8_t>(image, out);
  }
  return out;
}

cv::Mat to_mat(const Canvas& canvas) {
  cv::Mat out(canvas.height, canvas.width, CV_8UC3);
  for (int y = 0; y < canvas.height; ++y) {
    auto* row = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < canvas.width; ++x) {
      const Rgb c = canvas.at(x, y);
      row[x] = cv::Vec3b(c.b, c.g, c.r);
    }
  }
  return out;
}

Canvas from_mat(const cv::Mat& bgr) {
  if (bgr.depth() != CV_8U || (bgr.channels() != 1 && bgr.channels() != 3 && bgr.channels() != 4)) {
    throw std::invalid_argument("from_mat: expected an 8-bit grey, BGR or BGRA image, got type " +
                                std::to_string(bgr.type()));
  }
  Canvas canvas(bgr.cols, bgr.rows);
  const int c = bgr.channels();
  for (int y = 0; y < bgr.rows; ++y) {
    const std::uint8_t* row = bgr.ptr<std::uint8_t>(y);
    for (int x = 0; x < bgr.cols; ++x) {
      const std::uint8_t* px = row + static_cast<std::ptrdiff_t>(x) * c;
      canvas.set(x, y, c == 1 ? Rgb{px[0], px[0], px[0]} : Rgb{px[2], px[1], px[0]});
    }
  }
  return canvas;
}

Image to_image(const cv::Mat& mat) {
  const bool known_depth = mat.depth() == CV_8U || mat.depth() == CV_16U;
  if (!known_depth || (mat.channels() != 1 && mat.channels() != 3 && mat.channels() != 4)) {
    throw std::invalid_argument("to_image: expected an 8- or 16-bit grey, BGR or BGRA image, got type " +
                                std::to_string(mat.type()));
  }
  Image image;
  image.width = mat.cols;
  image.height = mat.rows;
  image.channels = mat.channels();
  image.bit_depth = mat.depth() == CV_16U ? 16 : 8;
  image.samples.resize(static_cast<std::size_t>(mat.cols) * static_cast<std::size_t>(mat.rows) *
                       static_cast<std::size_t>(mat.channels()));
  if (image.bit_depth == 16) {
    mat_to_image<std::uint16_t>(mat, image);
  } else {
    mat_to_image<std::uint8_t>(mat, image);
  }
  return image;
}

}  // namespace cmn
