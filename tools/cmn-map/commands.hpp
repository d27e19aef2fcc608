#pragma once
// The subcommands of cmn-map. Each returns the process exit code (docs/DESIGN.md §6.1) and throws
// UsageError / MapIoError / std::invalid_argument for bad input, which main() turns into one line
// on stderr and exit code 2.

#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>

#include "estimators/map_io/derive.hpp"
#include "estimators/map_io/drawing_import.hpp"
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

int run_convert(const ConvertOptions& o);
int run_derive(const DeriveOptions& o);
int run_info(const std::filesystem::path& file, bool json);
int run_preview(const PreviewOptions& o);
int run_tune(const TuneOptions& o);

// Shared by the subcommands.
std::string summary_line(const CoarseMap& map);
std::filesystem::path registration_path_for(const std::filesystem::path& coarse_out);

}  // namespace cmn::tools
