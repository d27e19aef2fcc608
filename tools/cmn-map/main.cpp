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
    "Outputs: .cmap (docs/cmap-format.md), .png / .pgm, .yaml (ROS YAML + PGM).";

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

void add_sketch_options(CLI::App& cmd, SketchOptions& o, bool& moderate, SketchGiven& given) {
  SketchParams& p = o.params;
  const auto mark = [](CLI::Option* opt, bool& flag) {
    opt->each([&flag](const std::string&) { flag = true; });
    return opt;
  };
  cmd.add_option("WORLD", o.world, "ROS map_server YAML of the ground-truth world")->required();
  cmd.add_option("OUT", o.out, "output coarse map (.cmap, .png, .pgm, .yaml)")->required();
  cmd.add_option("--reg", o.reg, "output registration (default: OUT with .reg.yaml)");
  cmd.add_option("--preview", o.preview, "also write a .png of the sketch beside the derived map");
  cmd.add_option("--cell-size-m", p.cell_size_m, "undistorted true metres per cell")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd.add_option("--seed", p.seed, "seed of every random draw")->capture_default_str();
  cmd.add_option("--occupied-fraction", p.occupied_fraction,
                 "a cell is occupied from this fraction of occupied / unknown area")
      ->check(CLI::Range(0.001, 1.0))
      ->capture_default_str();
  cmd.add_flag_callback("--no-crop", [&p] { p.crop_to_known = false; },
                        "keep the whole world image, even where it is all unknown");
  cmd.add_flag("--nominal-cell-size", p.record_nominal_cell_size,
               "record --cell-size-m as the map's nominal cell size (default: none, a sketch has no known scale)");
  auto* sx = mark(cmd.add_option("--stretch-x", p.stretch_x,
                                 "stretch along columns, fraction: 0.2 = distances 20% too long "
                                 "(cell_size_m / (1 + s) true m per cell)"),
                  given.stretch)
                 ->check(CLI::Range(-0.5, 0.5))
                 ->capture_default_str();
  auto* sy = mark(cmd.add_option("--stretch-y", p.stretch_y, "stretch along rows, fraction, as --stretch-x"),
                  given.stretch)
                 ->check(CLI::Range(-0.5, 0.5))
                 ->capture_default_str();
  auto* rs = mark(cmd.add_option("--random-stretch", p.random_stretch,
                                 "draw each axis' stretch uniformly in +-MAX (fraction, <= 0.25)"),
                  given.stretch)
                 ->check(CLI::Range(0.0, 0.25))
                 ->capture_default_str();
  rs->excludes(sx);
  rs->excludes(sy);
  auto* rot = mark(cmd.add_option("--rotation-deg", p.rotation_deg,
                                  "turn the sketch counter-clockwise (as displayed) by D degrees, |D| <= 3"),
                   given.rotation)
                  ->check(CLI::Range(-3.0, 3.0))
                  ->capture_default_str();
  mark(cmd.add_option("--random-rotation-deg", p.random_rotation_deg,
                      "draw the rotation uniformly in +-MAX degrees (<= 3)"),
       given.rotation)
      ->check(CLI::Range(0.0, 3.0))
      ->capture_default_str()
      ->excludes(rot);
  mark(cmd.add_option("--warp-cells", p.warp_cells, "smooth warp: largest displacement per axis, cells (<= 2)"),
       given.warp_cells)
      ->check(CLI::Range(0.0, 2.0))
      ->capture_default_str();
  mark(cmd.add_option("--warp-length-m", p.warp_length_m,
                      "smooth warp: correlation length, m (wavelengths 2..4 times this)"),
       given.warp_length)
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  mark(cmd.add_option("--drop-furniture", p.drop_furniture,
                      "probability of leaving out each small occupied blob (not the outer walls)"),
       given.drop_furniture)
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd.add_option("--furniture-max-m2", p.furniture_max_m2, "blobs up to this area (m^2) are furniture")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd.add_option("--thick-walls", p.thick_walls,
                 "probability per pen stroke (connected occupied cells) of one more cell on one side")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd.add_option("--thin-walls", p.thin_walls,
                 "probability per pen stroke of one cell less on one side where it is 2+ thick")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  mark(cmd.add_option("--wrong-cells", p.wrong_cells, "flip this many cells off the border"), given.wrong_cells)
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd.add_flag("--moderate", moderate,
               "preset: --random-stretch 0.2 --random-rotation-deg 2 --warp-cells 1 --warp-length-m 3 "
               "--drop-furniture 0.5 --wrong-cells 3 (options given explicitly win)");
}

int dispatch(int argc, char** argv) {
  CLI::App app{"cmn-map: make and inspect coarse maps for cmn", "cmn-map"};
  app.footer(kFooter);
  app.require_subcommand(1);
  app.set_help_all_flag("--help-all", "help for every subcommand");

  ConvertOptions conv;
  auto* convert = app.add_subcommand("convert", "convert a drawing, photo or map to a coarse map");
  convert->add_option("IN", conv.in, "input file")->required();
  convert->add_option("OUT", conv.out, "output file (.cmap, .png, .pgm, .yaml)")->required();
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
  derive->add_option("OUT", der.out, "output coarse map (.cmap, .png, .pgm, .yaml)")->required();
  derive->add_option("--cell-size-m", der.params.cell_size_m, "cell size in metres")
      ->required()
      ->check(CLI::PositiveNumber);
  derive->add_option("--occupied-fraction", der.params.occupied_fraction,
                     "a cell is occupied from this fraction of occupied area")
      ->check(CLI::Range(0.001, 1.0))
      ->capture_default_str();
  derive->add_flag_callback("--no-crop", [&der] { der.params.crop_to_known = false; },
                            "keep the whole world image, even where it is all unknown");

  SketchOptions sk;
  auto* sketch = app.add_subcommand(
      "sketch", "a hand-drawn-like coarse map of a ROS world map (seeded distortions), plus its .reg.yaml");
  bool moderate = false;
  SketchGiven given;
  add_sketch_options(*sketch, sk, moderate, given);

  SetScaleOptions ss;
  auto* set_scale = app.add_subcommand(
      "set-scale", "record a cell size in a .cmap's metadata: given, or learned by cmnd (cmnctl status --json)");
  set_scale->add_option("MAP", ss.map, "the coarse map (.cmap) to update")->required();
  auto* ss_cell = set_scale->add_option_function<double>("--cell-size-m", [&ss](double v) { ss.cell_size_m = v; },
                                                         "the cell size, metres")
                      ->check(CLI::PositiveNumber);
  auto* ss_status = set_scale->add_option("--from-status", ss.from_status,
                                          "a `cmnctl status --json` reply of a run that estimated the scale");
  ss_cell->excludes(ss_status);
  set_scale->add_option("--max-spread", ss.max_spread, "with --from-status: refuse an estimate spread more than this")
      ->check(CLI::Range(0.0, 10.0))
      ->capture_default_str();
  set_scale->add_option("--out", ss.out, "write here instead of rewriting MAP");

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

  RgbGridOptions rgbg;
  auto* rgb_grid = app.add_subcommand(
      "rgb-grid", "the local occupancy an RGB panorama network (ONNX) predicts from four saved views");
  rgb_grid->add_option("MODEL", rgbg.model, "the network (.onnx): 1x3x224x896 in, 1x1x128x128 p(occupied) out")->required();
  rgb_grid->add_option("FRONT", rgbg.views[0], "the view ahead")->required();
  rgb_grid->add_option("RIGHT", rgbg.views[1], "the view to the right (the first quarter turn clockwise)")->required();
  rgb_grid->add_option("BACK", rgbg.views[2], "the view behind")->required();
  rgb_grid->add_option("LEFT", rgbg.views[3], "the view to the left")->required();
  rgb_grid->add_option("OUT", rgbg.out, "output .png (white free, black occupied)")->required();
  rgb_grid->add_option("--scale", rgbg.scale, "output pixels per grid pixel")->check(CLI::Range(1, 16))->capture_default_str();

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
                     "' (convert, derive, info, preview, rgb-grid, set-scale, sketch, tune; see cmn-map --help)");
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
  if (*rgb_grid) return run_rgb_grid(rgbg);
  if (*set_scale) {
    if (!ss.cell_size_m && ss.from_status.empty()) throw UsageError("set-scale: give --cell-size-m or --from-status");
    return run_set_scale(ss);
  }
  if (*sketch) {
    if (moderate) apply_moderate_preset(sk.params, given);
    return run_sketch(sk);
  }
  return run_tune(tun);
}

}  // namespace

int main(int argc, char** argv) {
  // OpenCV's own warnings (e.g. from imread) would be a second, less clear line for one error.
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
  return guarded_main("cmn-map", [&] { return dispatch(argc, argv); });
}
