#pragma once
// Turning a photo or scan of a drawn map into a coarse map (seed §2.4, extended): grey, threshold,
// find and rectify the paper, crop to the drawing, area-downscale to the wanted granularity, then
// clean up. Every step has a parameter with a default that works on a phone photo of a marker
// sketch (configs/maps/hand_drawn_exp120.jpg).

#include <filesystem>
#include <opencv2/core.hpp>
#include <optional>
#include <string>

#include "estimators/coarse_map.hpp"

namespace cmn {

struct DrawingImportParams {
  // Threshold on grey (0..255) after normalising the paper: darker is ink. Unset: Otsu.
  std::optional<int> threshold;
  // Adaptive (local mean) threshold for uneven lighting; block size in px of the working image.
  bool adaptive = false;
  int adaptive_block_px = 51;
  int adaptive_offset = 15;
  bool invert = false;          // light-on-dark drawing
  bool crop = true;             // find the paper and the drawing on it; false: use the whole image
  // Granularity: cells across the long side of the drawing, or a scale factor (cells per pixel).
  int cells_across = 80;
  std::optional<double> scale;
  // A coarse cell is occupied when at least this fraction of its area is ink.
  double ink_fraction = 0.2;
  // Clean-up, in cells of the result, in this order:
  int min_speck_cells = 3;      // occupied 8-connected blobs smaller than this become free
  bool close_walls = false;     // a free cell between two occupied ones in a row or column
                                // (a 1-cell break in a drawn wall) becomes occupied
  bool seal_border = true;      // the outermost ring of cells becomes occupied
  bool fill_outside = true;     // free space connected to the border is outside the room
  // Free regions (4-connected) with less than this fraction of all free cells become occupied:
  // pinholes in walls and islands no robot could be in.
  double min_region_fraction = 0.02;
  std::optional<double> nominal_cell_size_m;  // recorded as a hint only

  // "key=value ..." for the map's metadata.
  std::string describe() const;
};

// Intermediate images, for the tuning GUI and the docs' before/after pictures.
struct DrawingImportStages {
  cv::Mat grey;        // the input as 8-bit grey (transparent = white)
  cv::Mat rectified;   // the paper region, rectified (or the whole grey image without crop)
  cv::Mat ink;         // 255 = ink, cropped to the drawing
  std::vector<cv::Point2f> paper_corners;  // in `grey` pixel coordinates; empty if not found
  cv::Rect drawing_box;                    // the crop, in `rectified` pixel coordinates
  std::vector<std::string> notes;          // what the pipeline decided that a user should know
};

// Throws std::invalid_argument for bad parameters and std::runtime_error for an image the
// pipeline cannot use (nothing drawn, no free cell left); the file variant adds the file name.
CoarseMap import_drawing(const cv::Mat& image, const DrawingImportParams& params,
                         DrawingImportStages* stages = nullptr);

// Reads the file with read_photo (photo.hpp: PNG / JPEG / PGM / BMP, with alpha) and runs
// import_drawing. Throws MapIoError.
CoarseMap import_drawing_file(const std::filesystem::path& path, const DrawingImportParams& params,
                              DrawingImportStages* stages = nullptr);
// The same for an image already read from `path` (read_photo), so a caller that had to look at
// it first does not decode it twice.
CoarseMap import_drawing_file(const std::filesystem::path& path, const cv::Mat& image,
                              const DrawingImportParams& params, DrawingImportStages* stages = nullptr);

}  // namespace cmn
