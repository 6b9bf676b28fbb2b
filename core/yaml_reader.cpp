#include "core/yaml_reader.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace mhslam {

size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

void YamlMap::Fail(const YAML::Node& at, const std::string& key, const std::string& what) const {
  const YAML::Mark mark = at.Mark();
  const int line = YamlLine(at);
  const std::string col = mark.column >= 0 ? "column " + std::to_string(mark.column + 1) + ": " : "";
  throw InputError(file_, line, col + Path(key) + ": " + what);
}

std::string YamlMap::Path(const std::string& key) const {
  if (key.empty()) return path_.empty() ? "(top level)" : path_;
  return path_.empty() ? key : path_ + "." + key;
}

void YamlMap::ExpectMap() const {
  if (!node_.IsMap()) Fail("expected a map of keys");
}

std::vector<YamlMap> YamlMap::Items(const std::string& key) {
  const YAML::Node seq = Raw(key);
  if (!seq.IsSequence()) Fail(seq, key, "expected a sequence");
  std::vector<YamlMap> out;
  for (size_t i = 0; i < seq.size(); ++i) out.emplace_back(seq[i], Path(key) + "[" + std::to_string(i) + "]", file_);
  return out;
}

std::vector<std::string> YamlMap::Keys() const {
  std::vector<std::string> keys;
  if (!node_.IsMap()) return keys;
  for (const auto& kv : node_) {
    if (!kv.first.IsScalar()) Fail(kv.first, "", "expected a name as key");
    keys.push_back(kv.first.Scalar());
  }
  return keys;
}

void YamlMap::Done() const {
  if (!node_.IsMap()) return;
  for (const auto& kv : node_) {
    const std::string key = kv.first.as<std::string>();
    if (seen_.count(key)) continue;
    std::string best;
    size_t best_d = 1000;
    for (const std::string& k : seen_) {
      const size_t d = EditDistance(key, k);
      if (d < best_d) best_d = d, best = k;
    }
    Fail(kv.first, key, "unknown key" + (best.empty() ? std::string() : " (did you mean '" + best + "'?)"));
  }
}

template <>
double YamlMap::Convert<double>(const YAML::Node& n, const std::string& key) const {
  double v = 0.0;
  if (!n.IsScalar() || !YAML::convert<double>::decode(n, v) || !std::isfinite(v)) Fail(n, key, "expected a number");
  return v;
}
template <>
int YamlMap::Convert<int>(const YAML::Node& n, const std::string& key) const {
  int v = 0;
  if (!n.IsScalar() || !YAML::convert<int>::decode(n, v)) Fail(n, key, "expected an integer");
  return v;
}
template <>
uint32_t YamlMap::Convert<uint32_t>(const YAML::Node& n, const std::string& key) const {
  long long v = 0;
  if (!n.IsScalar() || !YAML::convert<long long>::decode(n, v) || v < 0 || v > 0xffffffffLL) {
    Fail(n, key, "expected a non-negative integer (32 bits)");
  }
  return static_cast<uint32_t>(v);
}
template <>
bool YamlMap::Convert<bool>(const YAML::Node& n, const std::string& key) const {
  bool v = false;
  if (!n.IsScalar() || !YAML::convert<bool>::decode(n, v)) Fail(n, key, "expected true or false");
  return v;
}
template <>
std::string YamlMap::Convert<std::string>(const YAML::Node& n, const std::string& key) const {
  if (!n.IsScalar()) Fail(n, key, "expected a string");
  return n.Scalar();
}
template <>
Eigen::Vector2d YamlMap::Convert<Eigen::Vector2d>(const YAML::Node& n, const std::string& key) const {
  if (!n.IsSequence() || n.size() != 2) Fail(n, key, "expected [x, y] (2 numbers)");
  return {Convert<double>(n[0], key), Convert<double>(n[1], key)};
}
template <>
Eigen::Vector3d YamlMap::Convert<Eigen::Vector3d>(const YAML::Node& n, const std::string& key) const {
  if (!n.IsSequence() || n.size() != 3) Fail(n, key, "expected [x, y, z] (3 numbers)");
  return {Convert<double>(n[0], key), Convert<double>(n[1], key), Convert<double>(n[2], key)};
}
template <>
std::vector<std::string> YamlMap::Convert<std::vector<std::string>>(const YAML::Node& n, const std::string& key) const {
  if (!n.IsSequence()) Fail(n, key, "expected a sequence of strings");
  std::vector<std::string> out;
  for (const auto& e : n) out.push_back(Convert<std::string>(e, key));
  return out;
}

YAML::Node ParseYaml(const std::string& text, const std::string& file) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(file, e.mark.line >= 0 ? e.mark.line + 1 : 0,
                     (e.mark.column >= 0 ? "column " + std::to_string(e.mark.column + 1) + ": " : std::string()) +
                         "not valid YAML: " + e.msg);
  }
}

}  // namespace mhslam
