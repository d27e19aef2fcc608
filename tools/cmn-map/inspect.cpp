// cmn-map info and cmn-map preview.

#include <iostream>
#include <nlohmann/json.hpp>

#include "estimators/map_io/map_file.hpp"
#include "estimators/map_io/photo.hpp"
#include "estimators/map_io/render.hpp"
#include "tools/cmn-map/commands.hpp"

namespace cmn::tools {

namespace {

nlohmann::json describe(const std::filesystem::path& file, const CoarseMap& map) {
  const FreeComponents fc = free_components(map);
  const int largest = fc.largest();
  nlohmann::json j;
  j["file"] = file.string();
  std::error_code ec;
  const auto bytes = std::filesystem::file_size(file, ec);
  j["file_bytes"] = ec ? nlohmann::json() : nlohmann::json(bytes);
  j["rows"] = map.rows();
  j["cols"] = map.cols();
  j["free"] = map.count(Cell::kFree);
  j["occupied"] = map.count(Cell::kOccupied);
  j["unknown"] = map.count(Cell::kUnknown);
  j["free_fraction"] = map.free_fraction();
  j["free_regions"] = fc.count();
  j["largest_region"] = largest < 0 ? 0 : fc.sizes[static_cast<std::size_t>(largest)];
  const MapMetadata& md = map.metadata();
  j["nominal_cell_size_m"] =
      md.nominal_cell_size_m ? nlohmann::json(*md.nominal_cell_size_m) : nlohmann::json();
  j["source"] = md.source;
  j["processing"] = md.processing;
  return j;
}

void print_text(const nlohmann::json& j) {
  std::cout << "file:          " << j["file"].get<std::string>();
  if (!j["file_bytes"].is_null()) std::cout << " (" << j["file_bytes"] << " bytes)";
  const auto total = j["rows"].get<double>() * j["cols"].get<double>();
  const auto pct = [&](const char* k) { return 100.0 * j[k].get<double>() / total; };
  std::cout.setf(std::ios::fixed);
  std::cout.precision(1);
  std::cout << "\nsize:          " << j["rows"] << " rows x " << j["cols"] << " cols\n"
            << "cells:         " << j["free"] << " free (" << pct("free") << "%), "
            << j["occupied"] << " occupied (" << pct("occupied") << "%), " << j["unknown"]
            << " unknown\n"
            << "free regions:  " << j["free_regions"] << " (largest " << j["largest_region"]
            << " cells)\n"
            << "cell size:     "
            << (j["nominal_cell_size_m"].is_null()
                    ? std::string("not given")
                    : std::to_string(j["nominal_cell_size_m"].get<double>()) + " m (nominal, a hint)")
            << "\n";
  if (!j["source"].get<std::string>().empty())
    std::cout << "source:        " << j["source"].get<std::string>() << "\n";
  if (!j["processing"].get<std::string>().empty())
    std::cout << "processing:    " << j["processing"].get<std::string>() << "\n";
}

}  // namespace

int run_info(const std::filesystem::path& file, bool json) {
  const CoarseMap map = load_coarse_map(file);
  const nlohmann::json j = describe(file, map);
  if (json) std::cout << j.dump() << "\n";
  else print_text(j);
  return 0;
}

int run_preview(const PreviewOptions& o) {
  const CoarseMap map = load_coarse_map(o.in);
  PreviewParams p;
  p.cell_px = o.cell_px;
  p.grid = o.grid;
  p.labels = o.labels;
  write_png(o.out, render_preview(map, p));
  std::cerr << "cmn-map: wrote " << o.out.string() << ": " << summary_line(map) << "\n";
  return 0;
}

}  // namespace cmn::tools
