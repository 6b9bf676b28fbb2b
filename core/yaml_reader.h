// A strict reader of YAML option files (scene files, suite profiles): a map node read
// key by key, every value converted with a message that names the file, line, column
// and dotted key path, and Done() rejecting the keys nobody read ("did you mean ...").
// Include only in the parsers (it pulls yaml-cpp).
#pragma once

#include <functional>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <yaml-cpp/yaml.h>

namespace mhslam {

// Levenshtein distance (for "did you mean").
size_t EditDistance(const std::string& a, const std::string& b);

// The 1-based line a node starts on in its file, 0 when yaml-cpp has no mark for it.
inline int YamlLine(const YAML::Node& n) {
  const YAML::Mark mark = n.Mark();
  return mark.line >= 0 ? mark.line + 1 : 0;
}

class YamlMap {
 public:
  YamlMap(const YAML::Node& node, std::string path, const std::string& file)
      : node_(node), path_(std::move(path)), file_(file) {}

  [[noreturn]] void Fail(const YAML::Node& at, const std::string& key, const std::string& what) const;
  [[noreturn]] void Fail(const std::string& what) const { Fail(node_, "", what); }

  // "a.b[2].key"
  std::string Path(const std::string& key) const;
  void ExpectMap() const;

  bool Has(const std::string& key) {
    seen_.insert(key);
    return node_[key].IsDefined() && !node_[key].IsNull();
  }
  YAML::Node Raw(const std::string& key) {
    seen_.insert(key);
    return node_[key];
  }
  YamlMap Child(const std::string& key) {
    YamlMap child(Raw(key), Path(key), file_);
    child.ExpectMap();
    return child;
  }
  // Children of a sequence-valued key.
  std::vector<YamlMap> Items(const std::string& key);
  // The keys of this map, in file order (for maps keyed by name).
  std::vector<std::string> Keys() const;

  template <typename T>
  void Get(const std::string& key, T* out) {
    if (Has(key)) *out = Convert<T>(node_[key], key);
  }
  template <typename T>
  void Get(const std::string& key, std::optional<T>* out) {
    if (Has(key)) *out = Convert<T>(node_[key], key);
  }
  template <typename T>
  T Required(const std::string& key) {
    if (!Has(key)) Fail(node_, key, "missing (required)");
    return Convert<T>(node_[key], key);
  }
  template <typename E>
  void GetEnum(const std::string& key, E* out, const std::function<std::optional<E>(const std::string&)>& parse,
               const std::string& choices) {
    if (!Has(key)) return;
    const std::string s = Convert<std::string>(node_[key], key);
    const auto v = parse(s);
    if (!v) Fail(node_[key], key, "'" + s + "' is not one of " + choices);
    *out = *v;
  }

  // Throws for the first key that was not read, naming the nearest one that was.
  void Done() const;

  const YAML::Node& yaml() const { return node_; }
  const std::string& path() const { return path_; }
  const std::string& file() const { return file_; }

  // Defined for double, int, uint32_t, bool, std::string, Eigen::Vector2d/3d and
  // std::vector<std::string>.
  template <typename T>
  T Convert(const YAML::Node& n, const std::string& key) const;

 private:
  YAML::Node node_;
  std::string path_;
  const std::string& file_;
  std::set<std::string> seen_;
};

template <> double YamlMap::Convert<double>(const YAML::Node& n, const std::string& key) const;
template <> int YamlMap::Convert<int>(const YAML::Node& n, const std::string& key) const;
template <> uint32_t YamlMap::Convert<uint32_t>(const YAML::Node& n, const std::string& key) const;
template <> bool YamlMap::Convert<bool>(const YAML::Node& n, const std::string& key) const;
template <> std::string YamlMap::Convert<std::string>(const YAML::Node& n, const std::string& key) const;
template <> Eigen::Vector2d YamlMap::Convert<Eigen::Vector2d>(const YAML::Node& n, const std::string& key) const;
template <> Eigen::Vector3d YamlMap::Convert<Eigen::Vector3d>(const YAML::Node& n, const std::string& key) const;
template <>
std::vector<std::string> YamlMap::Convert<std::vector<std::string>>(const YAML::Node& n, const std::string& key) const;

// Parses YAML text; a syntax error becomes an InputError naming the file and line.
YAML::Node ParseYaml(const std::string& text, const std::string& file);

}  // namespace mhslam
