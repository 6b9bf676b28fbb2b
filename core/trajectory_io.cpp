#include "core/trajectory_io.h"

#include <sys/stat.h>

#include <array>
#include <cerrno>
#include <cstdio>
#include <memory>
#include <charconv>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>

#include "core/error.h"
#include "core/file_util.h"

namespace mhslam {
namespace {

constexpr int kMaxFields = 32;

bool IsSeparator(char c) { return c == ' ' || c == '\t' || c == ',' || c == '\r'; }

// One non-comment line, and its fields (views into the text) once split.
struct Line {
  int number = 0;        // 1-based
  std::string_view raw;  // the line without its '\n'
  int count = 0;         // number of fields (may exceed kMaxFields; only the first are kept)
  std::array<std::string_view, kMaxFields> fields;

  void Split() {
    count = 0;
    size_t i = 0;
    while (i < raw.size() && IsSeparator(raw[i])) ++i;
    while (i < raw.size()) {
      size_t j = i;
      while (j < raw.size() && !IsSeparator(raw[j])) ++j;
      if (count < kMaxFields) fields[count] = raw.substr(i, j - i);
      ++count;
      // a comma-separated line may have spaces around the commas
      while (j < raw.size() && IsSeparator(raw[j])) ++j;
      i = j;
    }
  }
};

// Iterates over the lines of a text, skipping blank lines and '#' comments.
class LineReader {
 public:
  explicit LineReader(std::string_view text, int lines_before = 0) : text_(text), number_(lines_before) {}
  // The number of the last line read (blank and comment lines included).
  int number() const { return number_; }

  // With split = false only `number` and `raw` are set (the fast path).
  bool Next(Line* line, bool split = true) {
    while (pos_ < text_.size()) {
      const void* nl = std::memchr(text_.data() + pos_, '\n', text_.size() - pos_);
      const size_t end = nl ? static_cast<size_t>(static_cast<const char*>(nl) - text_.data()) : text_.size();
      const std::string_view raw = text_.substr(pos_, end - pos_);
      pos_ = end + 1;
      ++number_;
      size_t i = 0;
      while (i < raw.size() && IsSeparator(raw[i])) ++i;
      if (i == raw.size() || raw[i] == '#') continue;
      line->number = number_;
      line->raw = raw;
      if (split) line->Split();
      return true;
    }
    return false;
  }

 private:
  std::string_view text_;
  size_t pos_ = 0;
  int number_ = 0;
};

// The fast path of every reader: parses a line of exactly `expected` finite numbers
// into `out`. Returns false on anything else; the caller then splits the line and
// reports what is wrong with it.
bool ScanNumbers(std::string_view raw, int expected, double* out) {
  const char* p = raw.data();
  const char* const end = p + raw.size();
  int n = 0;
  while (true) {
    while (p != end && IsSeparator(*p)) ++p;
    if (p == end) break;
    if (n == expected) return false;
    const auto result = std::from_chars(p, end, out[n]);
    if (result.ec != std::errc() || !std::isfinite(out[n])) return false;
    p = result.ptr;
    if (p != end && !IsSeparator(*p)) return false;
    ++n;
  }
  return n == expected;
}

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

// Incremental parser: Feed() pieces of text that end at a line break (the last piece
// may end anywhere), then Finish(). Lets ReadTrajectory stream a file through one
// small buffer instead of holding all of it.
class TrajectoryParser {
 public:
  TrajectoryParser(TrajectoryFormat format, const std::string& name, DuplicateStamps duplicates,
                   std::vector<std::string>* warnings, size_t expected_poses)
      : format_(format), name_(name), stamps_(name, duplicates, warnings) {
    MHSLAM_CHECK(format != TrajectoryFormat::kAuto, "format not resolved");
    traj_.Reserve(expected_poses, format != TrajectoryFormat::kKitti);
  }

  void Feed(std::string_view lines) {
    LineReader reader(lines, lines_before_);
    Line line;
    while (reader.Next(&line, false)) {
      switch (format_) {
        case TrajectoryFormat::kTum: TumLine(line); break;
        case TrajectoryFormat::kEuroc: EurocLine(line); break;
        case TrajectoryFormat::kKitti: KittiLine(line); break;
        case TrajectoryFormat::kAuto: break;
      }
    }
    lines_before_ = reader.number();
  }

  Trajectory Finish() {
    if (traj_.empty()) {
      throw InputError(name_, 0,
                       std::string("no poses found (empty file or only comments; read as ") +
                           TrajectoryFormatName(format_) + ")");
    }
    return std::move(traj_);
  }

 private:
  void TumLine(Line& line) {
    double v[8];
    if (!ScanNumbers(line.raw, 8, v)) {
      line.Split();
      ExpectFieldCount(line, 8, false, "t tx ty tz qx qy qz qw", name_);
      for (int i = 0; i < 8; ++i) v[i] = ParseDouble(line, i, name_);
    }
    if (!stamps_.Accept(v[0], line.number)) return;
    traj_.stamps.push_back(v[0]);
    traj_.positions.emplace_back(v[1], v[2], v[3]);
    traj_.orientations.push_back(CheckedQuaternion(v[7], v[4], v[5], v[6], line, name_));
  }

  void EurocLine(Line& line) {
    line.Split();
    const std::string_view stamp_field = line.fields[0];
    if (first_data_line_ && IsHeaderField(stamp_field)) {
      first_data_line_ = false;  // a header line without the leading '#'
      return;
    }
    first_data_line_ = false;
    int64_t ns = 0;
    const auto result = std::from_chars(stamp_field.data(), stamp_field.data() + stamp_field.size(), ns);
    if (result.ec != std::errc() || result.ptr != stamp_field.data() + stamp_field.size()) {
      throw InputError(name_, line.number,
                       "timestamp " + Quote(stamp_field) + " is not an integer number of nanoseconds (EuRoC CSV)");
    }
    ExpectFieldCount(line, 8, true, "timestamp_ns,px,py,pz,qw,qx,qy,qz", name_);
    double v[8];
    for (int i = 1; i < 8; ++i) v[i] = ParseDouble(line, i, name_);
    // As evo: the integer stamp becomes a double, then seconds.
    const double stamp = static_cast<double>(ns) / 1e9;
    if (!stamps_.Accept(stamp, line.number)) return;
    traj_.stamps.push_back(stamp);
    traj_.positions.emplace_back(v[1], v[2], v[3]);
    traj_.orientations.push_back(CheckedQuaternion(v[4], v[5], v[6], v[7], line, name_));
  }

  void KittiLine(Line& line) {
    double v[12];
    if (!ScanNumbers(line.raw, 12, v)) {
      line.Split();
      ExpectFieldCount(line, 12, false, "r11 r12 r13 tx r21 r22 r23 ty r31 r32 r33 tz", name_);
      for (int i = 0; i < 12; ++i) v[i] = ParseDouble(line, i, name_);
    }
    Eigen::Matrix3d R;
    R << v[0], v[1], v[2], v[4], v[5], v[6], v[8], v[9], v[10];
    const double orth = (R.transpose() * R - Eigen::Matrix3d::Identity()).norm();
    if (!(orth < 1e-3) || !(R.determinant() > 0.0)) {
      throw InputError(name_, line.number,
                       "the 3x3 rotation block is not a rotation (|R^T R - I| = " + std::to_string(orth) +
                           ", det = " + std::to_string(R.determinant()) + ")");
    }
    Eigen::Quaterniond q(R);
    q.normalize();
    traj_.positions.emplace_back(v[3], v[7], v[11]);
    traj_.orientations.push_back(q);
  }

  TrajectoryFormat format_;
  const std::string& name_;
  StampChecker stamps_;
  Trajectory traj_;
  int lines_before_ = 0;
  bool first_data_line_ = true;
};

// A generous estimate of the poses in `bytes` of text (the shortest TUM line has 16
// bytes); reserving address space is free, regrowing a vector is not.
size_t ExpectedPoses(size_t bytes) { return bytes / 40 + 16; }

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
  const TrajectoryFormat format =
      options.format == TrajectoryFormat::kAuto ? DetectTrajectoryFormat(text, name) : options.format;
  TrajectoryParser parser(format, name, options.duplicates, warnings, ExpectedPoses(text.size()));
  parser.Feed(text);
  return parser.Finish();
}

Trajectory ReadTrajectory(const std::string& path, const TrajectoryReadOptions& options,
                          std::vector<std::string>* warnings) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) throw InputError(path, 0, std::string("cannot open for reading: ") + std::strerror(errno));
  struct stat st {};
  if (::fstat(::fileno(f.get()), &st) == 0 && S_ISDIR(st.st_mode)) {
    throw InputError(path, 0, "is a directory, expected a trajectory file");
  }
  constexpr size_t kChunk = 1 << 20;
  std::string buffer(kChunk, '\0');
  size_t filled = 0;  // bytes of `buffer` holding data not yet parsed
  bool eof = false;
  auto fill = [&] {
    while (!eof && filled < buffer.size()) {
      const size_t n = std::fread(buffer.data() + filled, 1, buffer.size() - filled, f.get());
      if (n == 0) {
        if (std::ferror(f.get())) throw InputError(path, 0, std::string("read failed: ") + std::strerror(errno));
        eof = true;
      }
      filled += n;
    }
  };
  fill();
  TrajectoryFormat format = options.format;
  if (format == TrajectoryFormat::kAuto) {
    if (!eof) {
      // detection looks at the first data line: make sure the first chunk has one
      LineReader probe(std::string_view(buffer.data(), filled));
      Line line;
      if (!probe.Next(&line, false)) return ParseTrajectory(ReadFile(path), path, options, warnings);
    }
    format = DetectTrajectoryFormat(std::string_view(buffer.data(), filled), path);
  }
  const size_t size_hint = st.st_size > 0 ? static_cast<size_t>(st.st_size) : filled;
  TrajectoryParser parser(format, path, options.duplicates, warnings, ExpectedPoses(size_hint));
  while (true) {
    const std::string_view data(buffer.data(), filled);
    if (eof) {
      parser.Feed(data);
      break;
    }
    size_t cut = data.rfind('\n');
    if (cut == std::string_view::npos) {
      buffer.resize(buffer.size() * 2);  // a line longer than the buffer
    } else {
      ++cut;
      parser.Feed(data.substr(0, cut));
      std::memmove(buffer.data(), buffer.data() + cut, filled - cut);
      filled -= cut;
    }
    fill();
  }
  return parser.Finish();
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
