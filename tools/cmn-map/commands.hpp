#pragma once
// The subcommands of cmn-map. Each returns the process exit code (docs/DESIGN.md §6.1) and throws
// UsageError / MapIoError / std::invalid_argument for bad input, which main() turns into one line
// on stderr and exit code 2.

#include <array>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>

#include "estimators/map_io/derive.hpp"
#include "estimators/map_io/drawing_import.hpp"
#include "estimators/map_io/sketch.hpp"
#include "tools/cli_main.hpp"

namespace cmn::tools {


struct ConvertOptions {
  std::filesystem::path in, out;
  DrawingImportParams drawing;
  bool granularity_given = false;  // --cells-across or --scale was on the command line
  bool as_is = false;              // one image pixel per cell, no drawing pipeline
  std::optional<double> world_cell_size_m;  // a ROS world map input: downscale at this cell size
  double occupied_fraction = DeriveParams{}.occupied_fraction;
  std::filesystem::path stages_dir;  // write the pipeline's intermediate images here
};

struct DeriveOptions {
  std::filesystem::path world, out;
  DeriveParams params;
};

struct SketchOptions {
  std::filesystem::path world, out;
  std::filesystem::path reg;      // empty: OUT with .reg.yaml
  std::filesystem::path preview;  // empty: no picture
  SketchParams params;
};

// Which of the options that --moderate sets were given on the command line (those win).
struct SketchGiven {
  bool stretch = false, rotation = false, warp_cells = false, warp_length = false;
  bool drop_furniture = false, wrong_cells = false;
};

// --moderate: random stretch +-20% per axis, random rotation +-2 deg, a warp of at most 1 cell
// over 3 m, each small furniture blob dropped with probability 0.5, 3 wrong cells.
void apply_moderate_preset(SketchParams& p, const SketchGiven& given);

struct RgbGridOptions {
  std::filesystem::path model;
  std::array<std::filesystem::path, 4> views;  // front, right, back, left
  std::filesystem::path out;
  int scale = 1;  // output pixels per grid pixel
};
int run_rgb_grid(const RgbGridOptions& o);

struct PreviewOptions {
  std::filesystem::path in, out;
  int cell_px = 0;
  bool grid = true;
  bool labels = true;
};

struct TuneOptions {
  std::filesystem::path in, out;
  DrawingImportParams drawing;
};

struct SetScaleOptions {
  std::filesystem::path map, out;      // out empty: rewrite map in place (atomically)
  std::optional<double> cell_size_m;   // given, or
  std::filesystem::path from_status;   // learned: a `cmnctl status --json` reply
  double max_spread = 0.1;             // refuse a learned scale spread more than this (relative)
};

int run_convert(const ConvertOptions& o);
int run_set_scale(const SetScaleOptions& o);
int run_derive(const DeriveOptions& o);
int run_info(const std::filesystem::path& file, bool json);
int run_preview(const PreviewOptions& o);
int run_sketch(const SketchOptions& o);
int run_tune(const TuneOptions& o);

// Shared by the subcommands.
std::string summary_line(const CoarseMap& map);
std::filesystem::path registration_path_for(const std::filesystem::path& coarse_out);

}  // namespace cmn::tools
