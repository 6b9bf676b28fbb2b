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

}  // namespace

RunRow ReadRunRow(const std::string& path_in) {
  std::string path = path_in;
  if (std::filesystem::is_directory(path)) path = (std::filesystem::path(path) / "metrics.json").string();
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
