// Tables over evaluated runs (metrics.json of `mhslam eval SEQ OUT`), in the form of
// the paper's Table II: one row per sequence, per mode the SE(3) ATE RMSE and STD in
// metres, the lower RMSE of a row in bold. Several runs of one (sequence, mode) — seeds
// — are shown as mean ± standard deviation over the runs.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace mhslam::eval {

struct RunRow {
  std::string sequence, mode, source;  // source: the metrics.json it came from
  std::optional<double> rmse, std;     // SE(3) ATE, metres; absent when nothing was tracked
  double tracked_ratio = 0.0;
};

// Reads metrics.json (or a run folder holding one); InputError names the file and key.
RunRow ReadRunRow(const std::string& path);

enum class TableFormat { kMarkdown, kCsv, kLatex };
std::optional<TableFormat> ParseTableFormat(const std::string& name);  // md | csv | tex

// Modes in the order baseline, semantic, then the others alphabetically.
std::string FormatAteTable(const std::vector<RunRow>& rows, TableFormat format);

}  // namespace mhslam::eval
