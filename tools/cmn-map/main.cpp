// cmn-map: turn drawings, photos and ROS maps into coarse maps, and look at them.
// Exit codes (docs/DESIGN.md §6.1): 0 success, 2 bad input or usage, 1 anything else.

#include <CLI/CLI.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <cstdio>
#include <iostream>

#include "tools/cli_main.hpp"
#include "tools/cmn-map/commands.hpp"

namespace {

using namespace cmn;
using namespace cmn::tools;

constexpr const char* kFooter =
    "Inputs: photos or scans of a drawing (.png .jpg .jpeg .pgm .bmp, alpha = free), ROS map_server "
    "maps (.yaml), the thesis's coarse maps (small images, one pixel per cell), .cmap.\n"
    "Outputs: .cmap (docs/cmap-format.md), .png / .pgm / .bmp, .yaml (ROS YAML + PGM).";

void add_drawing_options(CLI::App& cmd, DrawingImportParams& p, bool* granularity_given) {
  auto* across = cmd.add_option("--cells-across", p.cells_across,
                                "cells across the drawing's long side")
                     ->check(CLI::Range(2, CoarseMap::kMaxSideCells))
                     ->capture_default_str();
  auto* scale = cmd.add_option_function<double>(
      "--scale", [&p](double s) { p.scale = s; }, "cells per image pixel instead (e.g. 0.02)")
                    ->check(CLI::PositiveNumber);
  across->excludes(scale);
  if (granularity_given) {
    across->each([granularity_given](const std::string&) { *granularity_given = true; });
    scale->each([granularity_given](const std::string&) { *granularity_given = true; });
  }
  auto* thr = cmd.add_option_function<int>(
      "--threshold", [&p](int t) { p.threshold = t; }, "fixed grey threshold 0..255 (darker = ink)")
                  ->check(CLI::Range(0, 255));
  auto* otsu = cmd.add_flag_callback("--otsu", [&p] { p.threshold.reset(); },
                                     "pick the threshold with Otsu's method (default)");
  thr->excludes(otsu);
  cmd.add_flag("--adaptive", p.adaptive, "local-mean threshold, for uneven lighting");
  cmd.add_option("--adaptive-block", p.adaptive_block_px, "adaptive window, odd px")
      ->capture_default_str();
  cmd.add_flag("--invert", p.invert, "the drawing is light on dark");
  cmd.add_flag_callback("--no-crop", [&p] { p.crop = false; },
                        "use the whole image: no paper detection, no crop to the drawing");
  cmd.add_option("--ink-fraction", p.ink_fraction, "a cell is occupied from this much ink")
      ->check(CLI::Range(0.001, 1.0))
      ->capture_default_str();
  cmd.add_option("--min-speck", p.min_speck_cells, "drop ink blobs under this many cells")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd.add_option("--min-region-fraction", p.min_region_fraction,
                 "fill free regions under this fraction of all free space")
      ->check(CLI::Range(0.0, 0.99))
      ->capture_default_str();
  cmd.add_flag("--close-walls", p.close_walls, "close 1-cell breaks in walls");
  cmd.add_flag_callback("--no-fill-outside", [&p] { p.fill_outside = false; },
                        "keep free space outside the drawn outline");
  cmd.add_flag_callback("--no-seal-border", [&p] { p.seal_border = false; },
                        "do not make the map's edge occupied");
  cmd.add_flag_callback("--no-clean", [&p] {
        p.min_speck_cells = 0;
        p.min_region_fraction = 0.0;
        p.close_walls = false;
        p.fill_outside = false;
        p.seal_border = false;
      }, "no clean-up at all");
  cmd.add_option_function<double>(
         "--cell-size-m", [&p](double s) { p.nominal_cell_size_m = s; },
         "record a nominal cell size (a hint only; CMN never trusts it)")
      ->check(CLI::PositiveNumber);
}

int dispatch(int argc, char** argv) {
  CLI::App app{"cmn-map: make and inspect coarse maps for cmn", "cmn-map"};
  app.footer(kFooter);
  app.require_subcommand(1);
  app.set_help_all_flag("--help-all", "help for every subcommand");

  ConvertOptions conv;
  auto* convert = app.add_subcommand("convert", "convert a drawing, photo or map to a coarse map");
  convert->add_option("IN", conv.in, "input file")->required();
  convert->add_option("OUT", conv.out, "output file (.cmap, .png, .pgm, .bmp, .yaml)")->required();
  add_drawing_options(*convert, conv.drawing, &conv.granularity_given);
  convert->add_flag("--as-is", conv.as_is, "an image that already is a coarse map: one px per cell");
  convert->add_option_function<double>(
          "--world-cell-size-m", [&conv](double s) { conv.world_cell_size_m = s; },
          "for a ROS map input: downscale to cells of this size (m)")
      ->check(CLI::PositiveNumber);
  convert->add_option("--stages", conv.stages_dir,
                      "also write the pipeline's intermediate images into this folder");

  DeriveOptions der;
  auto* derive = app.add_subcommand(
      "derive", "coarse map of a ROS world map at a cell size, plus OUT's .reg.yaml");
  derive->add_option("WORLD", der.world, "ROS map_server YAML")->required();
  derive->add_option("OUT", der.out, "output coarse map (.cmap, .png, .pgm, .bmp, .yaml)")->required();
  derive->add_option("--cell-size-m", der.params.cell_size_m, "cell size in metres")
      ->required()
      ->check(CLI::PositiveNumber);
  derive->add_option("--occupied-fraction", der.params.occupied_fraction,
                     "a cell is occupied from this fraction of occupied area")
      ->check(CLI::Range(0.001, 1.0))
      ->capture_default_str();
  derive->add_flag_callback("--no-crop", [&der] { der.params.crop_to_known = false; },
                            "keep the whole world image, even where it is all unknown");

  std::filesystem::path info_file;
  bool info_json = false;
  auto* info = app.add_subcommand("info", "size, free fraction, regions and metadata of a map");
  info->add_option("FILE", info_file, "any map file")->required();
  info->add_flag("--json", info_json, "print one JSON object");

  PreviewOptions prev;
  auto* preview = app.add_subcommand("preview", "a picture of a coarse map with a cell grid");
  preview->add_option("FILE", prev.in, "any map file")->required();
  preview->add_option("OUT", prev.out, "output .png")->required();
  preview->add_option("--cell-px", prev.cell_px, "pixels per cell (0: about 800 px across)")
      ->check(CLI::Range(0, 64))
      ->capture_default_str();
  preview->add_flag_callback("--no-grid", [&prev] { prev.grid = false; }, "no grid lines");
  preview->add_flag_callback("--no-labels", [&prev] { prev.labels = false; }, "no row/col numbers");

  TuneOptions tun;
  auto* tune = app.add_subcommand(
      "tune", "sliders for threshold, granularity, invert and clean-up; 's' saves, 'q' quits");
  tune->add_option("IN", tun.in, "photo or scan of a drawing")->required();
  tune->add_option("--out", tun.out, "where 's' saves (default: IN with .cmap)");
  add_drawing_options(*tune, tun.drawing, nullptr);

  const auto known = [&app](const std::string& name) {
    for (const CLI::App* sub : app.get_subcommands({}))
      if (sub->get_name() == name) return true;
    return false;
  };
  if (argc > 1 && argv[1][0] != '-' && !known(argv[1])) {
    throw UsageError(std::string("unknown subcommand '") + argv[1] +
                     "' (convert, derive, info, preview, tune; see cmn-map --help)");
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return 0;
  } catch (const CLI::CallForAllHelp&) {
    std::cout << app.help("", CLI::AppFormatMode::All);
    return 0;
  } catch (const CLI::ParseError& e) {
    std::cerr << "cmn-map: " << e.what() << " (see cmn-map --help)\n";
    return 2;
  }

  if (*convert) return run_convert(conv);
  if (*derive) return run_derive(der);
  if (*info) return run_info(info_file, info_json);
  if (*preview) return run_preview(prev);
  return run_tune(tun);
}

}  // namespace

int main(int argc, char** argv) {
  // OpenCV's own warnings (e.g. from imread) would be a second, less clear line for one error.
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
  return guarded_main("cmn-map", [&] { return dispatch(argc, argv); });
}
