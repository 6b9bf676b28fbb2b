#include "eval/tables.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/file_util.h"

namespace mhslam::eval {
namespace {

struct Cell {
  std::vector<double> rmse, std;
  size_t runs = 0;
  double tracked = 0.0;
};

double Mean(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

double StdDev(const std::vector<double>& v) {
  if (v.size() < 2) return 0.0;
  const double m = Mean(v);
  double s = 0.0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size() - 1));
}

std::string ModeTitle(const std::string& mode) {
  if (mode == "baseline") return "UcoSLAM (baseline)";
  if (mode == "semantic") return "Semantic";
  return mode;
}

std::string Number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3f", v);
  return buf;
}

std::string MetricsPath(const std::string& path) {
  return std::filesystem::is_directory(path) ? (std::filesystem::path(path) / "metrics.json").string() : path;
}

std::optional<double> JsonNumber(const nlohmann::json& j, std::initializer_list<const char*> keys) {
  const nlohmann::json* n = &j;
  for (const char* k : keys) {
    if (!n->is_object() || !n->contains(k)) return std::nullopt;
    n = &(*n)[k];
  }
  if (n->is_array()) return static_cast<double>(n->size());  // "matched": a count
  if (!n->is_number()) return std::nullopt;
  return n->get<double>();
}

// Rows grouped by (sequence, mode) in table order, the figures averaged over the runs.
struct MapCell {
  std::string sequence, mode;
  std::vector<const MapRow*> runs;
};

std::vector<MapCell> GroupMapRows(const std::vector<MapRow>& rows) {
  std::vector<MapCell> cells;
  for (const MapRow& r : rows) {
    auto it = std::find_if(cells.begin(), cells.end(), [&](const MapCell& c) { return c.sequence == r.sequence && c.mode == r.mode; });
    if (it == cells.end()) {
      cells.push_back({r.sequence, r.mode, {}});
      it = cells.end() - 1;
    }
    it->runs.push_back(&r);
  }
  auto rank = [](const std::string& m) { return m == "baseline" ? 0 : m == "semantic" ? 1 : 2; };
  std::sort(cells.begin(), cells.end(), [&](const MapCell& a, const MapCell& b) {
    if (a.sequence != b.sequence) return a.sequence < b.sequence;
    return rank(a.mode) != rank(b.mode) ? rank(a.mode) < rank(b.mode) : a.mode < b.mode;
  });
  return cells;
}

std::optional<double> CellMean(const MapCell& c, std::optional<double> MapRow::*field) {
  double s = 0.0;
  size_t n = 0;
  for (const MapRow* r : c.runs) {
    if (r->*field) s += *(r->*field), ++n;
  }
  if (!n) return std::nullopt;
  return s / static_cast<double>(n);
}

struct MapColumn {
  const char* title;
  std::optional<double> MapRow::*field;
  double scale;
  int digits;  // < 0: a count (decimals only when averaged)
};

std::string FormatMapTable(const std::vector<MapRow>& rows, TableFormat format, std::optional<double> MapRow::*present,
                           const std::vector<MapColumn>& columns) {
  std::string out;
  const bool md = format == TableFormat::kMarkdown, csv = format == TableFormat::kCsv;
  if (csv) {
    out = "sequence,mode,runs";
    for (const MapColumn& c : columns) out += std::string(",") + c.title;
    out += "\n";
  } else if (md) {
    out = "| Sequence | Mode |";
    for (const MapColumn& c : columns) out += std::string(" ") + c.title + " |";
    out += "\n|---|---|";
    for (size_t i = 0; i < columns.size(); ++i) out += "---:|";
    out += "\n";
  } else {
    out = "\\begin{tabular}{ll" + std::string(columns.size(), 'r') + "}\n\\toprule\nSequence & Mode";
    for (const MapColumn& c : columns) out += std::string(" & ") + c.title;
    out += " \\\\\n\\midrule\n";
  }
  for (const MapCell& c : GroupMapRows(rows)) {
    const auto mapped = CellMean(c, present);
    if (!mapped || *mapped <= 0) continue;  // the mode maps no walls (rooms)
    out += csv ? c.sequence + "," + c.mode + "," + std::to_string(c.runs.size()) : md ? "| " + c.sequence + " | " + c.mode + " |" : c.sequence + " & " + c.mode;
    for (const MapColumn& col : columns) {
      const auto v = CellMean(c, col.field);
      char buf[48] = "–";
      if (v) std::snprintf(buf, sizeof(buf), "%.*f", col.digits < 0 ? (c.runs.size() > 1 ? 1 : 0) : col.digits, *v * col.scale);
      const std::string cell = v || !csv ? buf : "";
      out += csv ? "," + cell : md ? " " + cell + " |" : " & " + cell;
    }
    out += csv || md ? "\n" : " \\\\\n";
  }
  if (format == TableFormat::kLatex) out += "\\bottomrule\n\\end{tabular}\n";
  return out;
}

}  // namespace

MapRow ReadMapRow(const std::string& path_in) {
  const std::string path = MetricsPath(path_in);
  MapRow r;
  r.source = path;
  try {
    const auto j = nlohmann::json::parse(ReadFile(path));
    r.sequence = j.at("sequence").get<std::string>();
    r.mode = j.at("mode").get<std::string>();
    r.walls_mapped = JsonNumber(j, {"walls", "map"});
    r.wall_matched = JsonNumber(j, {"walls", "truth", "matched"});
    r.wall_truth = JsonNumber(j, {"walls", "truth", "reference_walls"});
    r.wall_reached = JsonNumber(j, {"walls", "truth", "reached_walls"});
    r.wall_precision = JsonNumber(j, {"walls", "truth", "precision"});
    r.wall_recall = JsonNumber(j, {"walls", "truth", "recall"});
    r.wall_angle_deg = JsonNumber(j, {"walls", "truth", "median_angle_deg"});
    r.wall_offset_m = JsonNumber(j, {"walls", "truth", "median_offset_m"});
    r.lidar_matched = JsonNumber(j, {"walls", "lidar", "matched"});
    r.lidar_walls = JsonNumber(j, {"walls", "lidar", "reference_walls"});
    r.lidar_angle_deg = JsonNumber(j, {"walls", "lidar", "median_angle_deg"});
    r.lidar_offset_m = JsonNumber(j, {"walls", "lidar", "median_offset_m"});
    r.lidar_rms_m = JsonNumber(j, {"walls", "lidar", "median_rms_m"});
    r.rooms_mapped = JsonNumber(j, {"rooms", "map"});
    r.room_matched = JsonNumber(j, {"rooms", "truth", "matched"});
    r.room_truth = JsonNumber(j, {"rooms", "truth", "reference_rooms"});
    r.room_reached = JsonNumber(j, {"rooms", "truth", "reached_rooms"});
    r.room_precision = JsonNumber(j, {"rooms", "truth", "precision"});
    r.room_recall = JsonNumber(j, {"rooms", "truth", "recall"});
    r.room_centre_m = JsonNumber(j, {"rooms", "truth", "median_centre_m"});
    r.room_lidar_centre_m = JsonNumber(j, {"rooms", "lidar", "median_centre_m"});
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path, 0, std::string("not a metrics.json of mhslam eval: ") + e.what());
  }
  return r;
}

std::string FormatWallTable(const std::vector<MapRow>& rows, TableFormat format) {
  return FormatMapTable(rows, format, &MapRow::walls_mapped,
                        {{"walls", &MapRow::walls_mapped, 1, -1},
                         {"matched", &MapRow::wall_matched, 1, -1},
                         {"labelled walls", &MapRow::wall_truth, 1, -1},
                         {"reached", &MapRow::wall_reached, 1, -1},
                         {"precision", &MapRow::wall_precision, 1, 2},
                         {"recall", &MapRow::wall_recall, 1, 2},
                         {"median angle (deg)", &MapRow::wall_angle_deg, 1, 2},
                         {"median offset (cm)", &MapRow::wall_offset_m, 100, 1},
                         {"LiDAR matched", &MapRow::lidar_matched, 1, -1},
                         {"LiDAR median angle (deg)", &MapRow::lidar_angle_deg, 1, 2},
                         {"LiDAR median offset (cm)", &MapRow::lidar_offset_m, 100, 1},
                         {"LiDAR median RMS (cm)", &MapRow::lidar_rms_m, 100, 1}});
}

std::string FormatRoomTable(const std::vector<MapRow>& rows, TableFormat format) {
  return FormatMapTable(rows, format, &MapRow::rooms_mapped,
                        {{"rooms", &MapRow::rooms_mapped, 1, -1},
                         {"matched", &MapRow::room_matched, 1, -1},
                         {"true rooms", &MapRow::room_truth, 1, -1},
                         {"reached", &MapRow::room_reached, 1, -1},
                         {"precision", &MapRow::room_precision, 1, 2},
                         {"recall", &MapRow::room_recall, 1, 2},
                         {"median centre (cm)", &MapRow::room_centre_m, 100, 1},
                         {"LiDAR median centre (cm)", &MapRow::room_lidar_centre_m, 100, 1}});
}

RunRow ReadRunRow(const std::string& path_in) {
  const std::string path = MetricsPath(path_in);
  RunRow r;
  r.source = path;
  try {
    const auto j = nlohmann::json::parse(ReadFile(path));
    r.sequence = j.at("sequence").get<std::string>();
    r.mode = j.at("mode").get<std::string>();
    r.tracked_ratio = j.at("tracked_ratio").get<double>();
    const auto& se3 = j.at("ate").at("se3");
    if (!se3.is_null()) {
      r.rmse = se3.at("rmse").get<double>();
      r.std = se3.at("std").get<double>();
    }
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path, 0, std::string("not a metrics.json of mhslam eval: ") + e.what());
  }
  return r;
}

std::optional<TableFormat> ParseTableFormat(const std::string& name) {
  if (name == "md" || name == "markdown") return TableFormat::kMarkdown;
  if (name == "csv") return TableFormat::kCsv;
  if (name == "tex" || name == "latex") return TableFormat::kLatex;
  return std::nullopt;
}

std::string FormatAteTable(const std::vector<RunRow>& rows, TableFormat format) {
  std::vector<std::string> sequences, modes;
  std::map<std::pair<std::string, std::string>, Cell> cells;
  for (const RunRow& r : rows) {
    if (std::find(sequences.begin(), sequences.end(), r.sequence) == sequences.end()) sequences.push_back(r.sequence);
    if (std::find(modes.begin(), modes.end(), r.mode) == modes.end()) modes.push_back(r.mode);
    Cell& c = cells[{r.sequence, r.mode}];
    ++c.runs;
    c.tracked += r.tracked_ratio;
    if (r.rmse) {
      c.rmse.push_back(*r.rmse);
      c.std.push_back(*r.std);
    }
  }
  std::sort(sequences.begin(), sequences.end());
  std::sort(modes.begin(), modes.end(), [](const std::string& a, const std::string& b) {
    auto rank = [](const std::string& m) { return m == "baseline" ? 0 : m == "semantic" ? 1 : 2; };
    return rank(a) != rank(b) ? rank(a) < rank(b) : a < b;
  });
  const bool seeds = std::any_of(cells.begin(), cells.end(), [](const auto& kv) { return kv.second.runs > 1; });

  std::string out;
  if (format == TableFormat::kCsv) {
    out = "sequence,mode,runs,ate_rmse_m,ate_std_m,ate_rmse_std_over_runs_m,tracked_ratio,best\n";
  } else if (format == TableFormat::kMarkdown) {
    out = "| Sequence |";
    for (const auto& m : modes) out += " " + ModeTitle(m) + " RMSE (m) | STD (m) |";
    out += "\n|---|";
    for (size_t i = 0; i < modes.size(); ++i) out += "---:|---:|";
    out += "\n";
  } else {
    out = "\\begin{tabular}{l" + std::string(2 * modes.size(), 'r') + "}\n\\toprule\nSequence";
    for (const auto& m : modes) out += " & \\multicolumn{2}{c}{" + ModeTitle(m) + "}";
    out += " \\\\\n";
    for (size_t i = 0; i < modes.size(); ++i) out += " & RMSE & STD";
    out += " \\\\\n\\midrule\n";
  }
  for (const auto& s : sequences) {
    // the best (lowest mean RMSE) mode of the row
    std::string best;
    double best_rmse = 1e300;
    for (const auto& m : modes) {
      auto it = cells.find({s, m});
      if (it == cells.end() || it->second.rmse.empty()) continue;
      const double v = Mean(it->second.rmse);
      if (v < best_rmse) best_rmse = v, best = m;
    }
    if (format == TableFormat::kCsv) {
      for (const auto& m : modes) {
        auto it = cells.find({s, m});
        if (it == cells.end()) continue;
        const Cell& c = it->second;
        out += s + "," + m + "," + std::to_string(c.runs) + ",";
        out += c.rmse.empty() ? ",," : Number(Mean(c.rmse)) + "," + Number(Mean(c.std)) + "," + Number(StdDev(c.rmse));
        out += "," + Number(c.tracked / static_cast<double>(c.runs)) + "," + (m == best ? "1" : "0") + "\n";
      }
      continue;
    }
    out += format == TableFormat::kMarkdown ? "| " + s + " |" : s;
    for (const auto& m : modes) {
      auto it = cells.find({s, m});
      std::string rmse = "–", std = "–";
      if (it != cells.end() && !it->second.rmse.empty()) {
        const Cell& c = it->second;
        rmse = Number(Mean(c.rmse));
        if (seeds) rmse += (format == TableFormat::kLatex ? " $\\pm$ " : " ± ") + Number(StdDev(c.rmse));
        std = Number(Mean(c.std));
        if (m == best) rmse = format == TableFormat::kMarkdown ? "**" + rmse + "**" : "\\textbf{" + rmse + "}";
      }
      out += format == TableFormat::kMarkdown ? " " + rmse + " | " + std + " |" : " & " + rmse + " & " + std;
    }
    out += format == TableFormat::kMarkdown ? "\n" : " \\\\\n";
  }
  if (format == TableFormat::kLatex) out += "\\bottomrule\n\\end{tabular}\n";
  return out;
}

}  // namespace mhslam::eval
