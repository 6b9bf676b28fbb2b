#include "core/trajectory_io.h"

#include <array>
#include <charconv>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <string>

#include "core/error.h"
#include "core/file_util.h"

namespace mhslam {
namespace {

constexpr int kMaxFields = 32;

bool IsSeparator(char c) { return c == ' ' || c == '\t' || c == ',' || c == '\r'; }

// One non-comment line split into fields (views into the text).
struct Line {
  int number = 0;  // 1-based
  int count = 0;   // number of fields (may exceed kMaxFields; only the first are kept)
  std::array<std::string_view, kMaxFields> fields;
};

// Iterates over the lines of a text, skipping blank lines and '#' comments.
class LineReader {
 public:
  explicit LineReader(std::string_view text) : text_(text) {}

  bool Next(Line* line) {
    while (pos_ < text_.size()) {
      const size_t end = std::min(text_.find('\n', pos_), text_.size());
      const std::string_view raw = text_.substr(pos_, end - pos_);
      pos_ = end + 1;
      ++number_;
      size_t i = 0;
      while (i < raw.size() && IsSeparator(raw[i])) ++i;
      if (i == raw.size() || raw[i] == '#') continue;
      line->number = number_;
      line->count = 0;
      while (i < raw.size()) {
        size_t j = i;
        while (j < raw.size() && !IsSeparator(raw[j])) ++j;
        if (line->count < kMaxFields) line->fields[line->count] = raw.substr(i, j - i);
        ++line->count;
        // a comma-separated line may have spaces around the commas
        while (j < raw.size() && IsSeparator(raw[j])) ++j;
        i = j;
      }
      return true;
    }
    return false;
  }

 private:
  std::string_view text_;
  size_t pos_ = 0;
  int number_ = 0;
};

std::string Quote(std::string_view s) {
  constexpr size_t kMax = 40;
  std::string out = "'";
  out += s.size() > kMax ? std::string(s.substr(0, kMax)) + "..." : std::string(s);
  return out + "'";
}

// A header line without the leading '#' ("timestamp,p_x,...") starts with a letter.
bool IsHeaderField(std::string_view field) {
  return !field.empty() && std::isalpha(static_cast<unsigned char>(field.front()));
}

double ParseDouble(const Line& line, int index, const std::string& name) {
  std::string_view s = line.fields[index];
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  double value = 0.0;
  const auto result = std::from_chars(s.data(), s.data() + s.size(), value);
  if (result.ec == std::errc::result_out_of_range) {
    throw InputError(name, line.number,
                     "value " + std::to_string(index + 1) + " " + Quote(line.fields[index]) +
                         " is out of the range of a double");
  }
  if (result.ec != std::errc() || result.ptr != s.data() + s.size()) {
    throw InputError(name, line.number,
                     "value " + std::to_string(index + 1) + " " + Quote(line.fields[index]) +
                         " is not a number");
  }
  if (!std::isfinite(value)) {
    throw InputError(name, line.number,
                     "value " + std::to_string(index + 1) + " " + Quote(line.fields[index]) +
                         " is not finite");
  }
  return value;
}

void ExpectFieldCount(const Line& line, int expected, bool at_least, const char* layout,
                      const std::string& name) {
  if (line.count == expected || (at_least && line.count > expected)) return;
  throw InputError(name, line.number,
                   std::string("expected ") + (at_least ? "at least " : "") +
                       std::to_string(expected) + " values \"" + layout + "\", found " +
                       std::to_string(line.count));
}

Eigen::Quaterniond CheckedQuaternion(double w, double x, double y, double z, const Line& line,
                                     const std::string& name) {
  Eigen::Quaterniond q(w, x, y, z);  // Eigen's constructor order: w x y z
  const double n = q.norm();
  if (!(n > 1e-12)) throw InputError(name, line.number, "quaternion has zero norm");
  q.coeffs() /= n;
  return q;
}

// Enforces increasing stamps; Accept() is false for a duplicate that is to be dropped.
class StampChecker {
 public:
  StampChecker(const std::string& name, DuplicateStamps policy, std::vector<std::string>* warnings)
      : name_(name), policy_(policy), warnings_(warnings) {}
  bool Accept(double stamp, int line) {
    if (previous_line_ > 0 && !(stamp > previous_)) {
      std::string prev, cur;
      AppendDouble(&prev, previous_);
      AppendDouble(&cur, stamp);
      if (stamp == previous_ && policy_ == DuplicateStamps::kKeepFirst) {
        if (warnings_) {
          warnings_->push_back(name_ + ":" + std::to_string(line) + ": timestamp " + cur +
                               " repeats the one of line " + std::to_string(previous_line_) +
                               "; keeping the first pose (as evo's nearest-stamp matching does)");
        }
        return false;
      }
      throw InputError(name_, line,
                       "timestamp " + cur + (stamp == previous_ ? " repeats" : " is before") +
                           " the previous one (" + prev + ", line " + std::to_string(previous_line_) +
                           "): stamps must be strictly increasing (sorted, no duplicates)");
    }
    previous_ = stamp;
    previous_line_ = line;
    return true;
  }

 private:
  const std::string& name_;
  DuplicateStamps policy_;
  std::vector<std::string>* warnings_;
  double previous_ = 0.0;
  int previous_line_ = 0;
};

Trajectory ParseTum(std::string_view text, const std::string& name, StampChecker& stamps) {
  Trajectory traj;
  traj.Reserve(text.size() / 80, true);
  LineReader reader(text);
  Line line;
  while (reader.Next(&line)) {
    ExpectFieldCount(line, 8, false, "t tx ty tz qx qy qz qw", name);
    double v[8];
    for (int i = 0; i < 8; ++i) v[i] = ParseDouble(line, i, name);
    if (!stamps.Accept(v[0], line.number)) continue;
    traj.stamps.push_back(v[0]);
    traj.positions.emplace_back(v[1], v[2], v[3]);
    traj.orientations.push_back(CheckedQuaternion(v[7], v[4], v[5], v[6], line, name));
  }
  return traj;
}

Trajectory ParseEuroc(std::string_view text, const std::string& name, StampChecker& stamps) {
  Trajectory traj;
  traj.Reserve(text.size() / 100, true);
  LineReader reader(text);
  Line line;
  bool first = true;
  while (reader.Next(&line)) {
    const std::string_view stamp_field = line.fields[0];
    int64_t ns = 0;
    const auto result =
        std::from_chars(stamp_field.data(), stamp_field.data() + stamp_field.size(), ns);
    const bool stamp_ok =
        result.ec == std::errc() && result.ptr == stamp_field.data() + stamp_field.size();
    if (first && IsHeaderField(stamp_field)) {
      first = false;  // a header line without the leading '#'
      continue;
    }
    first = false;
    if (!stamp_ok) {
      throw InputError(name, line.number,
                       "timestamp " + Quote(stamp_field) +
                           " is not an integer number of nanoseconds (EuRoC CSV)");
    }
    ExpectFieldCount(line, 8, true, "timestamp_ns,px,py,pz,qw,qx,qy,qz", name);
    double v[8];
    for (int i = 1; i < 8; ++i) v[i] = ParseDouble(line, i, name);
    // As evo: the integer stamp becomes a double, then seconds.
    const double stamp = static_cast<double>(ns) / 1e9;
    if (!stamps.Accept(stamp, line.number)) continue;
    traj.stamps.push_back(stamp);
    traj.positions.emplace_back(v[1], v[2], v[3]);
    traj.orientations.push_back(CheckedQuaternion(v[4], v[5], v[6], v[7], line, name));
  }
  return traj;
}

Trajectory ParseKitti(std::string_view text, const std::string& name) {
  Trajectory traj;
  traj.Reserve(text.size() / 120, false);
  LineReader reader(text);
  Line line;
  while (reader.Next(&line)) {
    ExpectFieldCount(line, 12, false, "r11 r12 r13 tx r21 r22 r23 ty r31 r32 r33 tz", name);
    double v[12];
    for (int i = 0; i < 12; ++i) v[i] = ParseDouble(line, i, name);
    Eigen::Matrix3d R;
    R << v[0], v[1], v[2], v[4], v[5], v[6], v[8], v[9], v[10];
    const double orth = (R.transpose() * R - Eigen::Matrix3d::Identity()).norm();
    if (!(orth < 1e-3) || !(R.determinant() > 0.0)) {
      throw InputError(name, line.number,
                       "the 3x3 rotation block is not a rotation (|R^T R - I| = " +
                           std::to_string(orth) + ", det = " + std::to_string(R.determinant()) +
                           ")");
    }
    Eigen::Quaterniond q(R);
    q.normalize();
    traj.positions.emplace_back(v[3], v[7], v[11]);
    traj.orientations.push_back(q);
  }
  return traj;
}

bool EndsWith(const std::string& s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

std::optional<TrajectoryFormat> ParseTrajectoryFormat(std::string_view name) {
  if (name == "auto") return TrajectoryFormat::kAuto;
  if (name == "tum") return TrajectoryFormat::kTum;
  if (name == "euroc") return TrajectoryFormat::kEuroc;
  if (name == "kitti") return TrajectoryFormat::kKitti;
  return std::nullopt;
}

const char* TrajectoryFormatName(TrajectoryFormat format) {
  switch (format) {
    case TrajectoryFormat::kAuto: return "auto";
    case TrajectoryFormat::kTum: return "tum";
    case TrajectoryFormat::kEuroc: return "euroc";
    case TrajectoryFormat::kKitti: return "kitti";
  }
  return "?";
}

TrajectoryFormat DetectTrajectoryFormat(std::string_view text, const std::string& name) {
  if (EndsWith(name, ".csv")) return TrajectoryFormat::kEuroc;
  LineReader reader(text);
  Line line;
  if (!reader.Next(&line)) throw InputError(name, 0, "no poses found (empty file or only comments)");
  const std::string_view first = line.fields[0];
  const bool integer_stamp =
      first.size() >= 10 && first.find_first_not_of("0123456789") == std::string_view::npos;
  const bool has_comma = text.substr(0, 4096).find(',') != std::string_view::npos;
  if (has_comma && (integer_stamp || IsHeaderField(first))) return TrajectoryFormat::kEuroc;
  if (line.count == 8) return TrajectoryFormat::kTum;
  if (line.count == 12) return TrajectoryFormat::kKitti;
  throw InputError(name, line.number,
                   "cannot detect the trajectory format from " + std::to_string(line.count) +
                       " values a line: expected TUM (8 values: t tx ty tz qx qy qz qw), KITTI "
                       "(12 values: a 3x4 pose) or EuRoC CSV (ns,px,py,pz,qw,qx,qy,qz); give the "
                       "format explicitly if the file is one of these");
}

Trajectory ParseTrajectory(std::string_view text, const std::string& name,
                           const TrajectoryReadOptions& options, std::vector<std::string>* warnings) {
  TrajectoryFormat format = options.format;
  if (format == TrajectoryFormat::kAuto) format = DetectTrajectoryFormat(text, name);
  StampChecker stamps(name, options.duplicates, warnings);
  Trajectory traj;
  switch (format) {
    case TrajectoryFormat::kTum: traj = ParseTum(text, name, stamps); break;
    case TrajectoryFormat::kEuroc: traj = ParseEuroc(text, name, stamps); break;
    case TrajectoryFormat::kKitti: traj = ParseKitti(text, name); break;
    case TrajectoryFormat::kAuto: MHSLAM_CHECK(false, "format not resolved");
  }
  if (traj.empty()) {
    throw InputError(name, 0,
                     std::string("no poses found (empty file or only comments; read as ") +
                         TrajectoryFormatName(format) + ")");
  }
  return traj;
}

Trajectory ReadTrajectory(const std::string& path, const TrajectoryReadOptions& options,
                          std::vector<std::string>* warnings) {
  return ParseTrajectory(ReadFile(path), path, options, warnings);
}

Trajectory ReadTrajectory(const std::string& path, TrajectoryFormat format) {
  TrajectoryReadOptions options;
  options.format = format;
  return ReadTrajectory(path, options);
}

std::string FormatTum(const Trajectory& traj) {
  MHSLAM_CHECK(traj.has_stamps(), "TUM output needs timestamps");
  std::string out;
  out.reserve(traj.size() * 120);
  for (size_t i = 0; i < traj.size(); ++i) {
    const Eigen::Vector3d& p = traj.positions[i];
    const Eigen::Quaterniond& q = traj.orientations[i];
    const double values[8] = {traj.stamps[i], p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w()};
    for (int k = 0; k < 8; ++k) {
      if (k) out += ' ';
      AppendDouble(&out, values[k]);
    }
    out += '\n';
  }
  return out;
}

std::string FormatEuroc(const Trajectory& traj) {
  MHSLAM_CHECK(traj.has_stamps(), "EuRoC output needs timestamps");
  std::string out = "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],q_RS_z []\n";
  for (size_t i = 0; i < traj.size(); ++i) {
    out += std::to_string(static_cast<int64_t>(std::llround(traj.stamps[i] * 1e9)));
    const Eigen::Vector3d& p = traj.positions[i];
    const Eigen::Quaterniond& q = traj.orientations[i];
    const double values[7] = {p.x(), p.y(), p.z(), q.w(), q.x(), q.y(), q.z()};
    for (double v : values) {
      out += ',';
      AppendDouble(&out, v);
    }
    out += '\n';
  }
  return out;
}

std::string FormatKitti(const Trajectory& traj) {
  std::string out;
  for (size_t i = 0; i < traj.size(); ++i) {
    const Pose3 T = traj.pose(i);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) {
        if (r || c) out += ' ';
        AppendDouble(&out, T.matrix()(r, c));
      }
    }
    out += '\n';
  }
  return out;
}

void WriteTrajectory(const std::string& path, const Trajectory& traj, TrajectoryFormat format) {
  switch (format) {
    case TrajectoryFormat::kAuto:
    case TrajectoryFormat::kTum: WriteFileAtomic(path, FormatTum(traj)); return;
    case TrajectoryFormat::kEuroc: WriteFileAtomic(path, FormatEuroc(traj)); return;
    case TrajectoryFormat::kKitti: WriteFileAtomic(path, FormatKitti(traj)); return;
  }
}

}  // namespace mhslam
