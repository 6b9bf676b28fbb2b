#include "slam/place_recognition.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "core/error.h"

namespace mhslam::slam {

void VocabularyOptions::Check() const {
  if (branching < 2 || depth < 1 || iterations < 1 || max_descriptors < static_cast<size_t>(branching)) {
    throw InputError("vocabulary options: branching >= 2, depth >= 1, iterations >= 1, max_descriptors >= branching");
  }
}

namespace {

// The per-bit majority of the members (ties to 0).
Descriptor Majority(const std::vector<Descriptor>& all, const std::vector<int>& members) {
  int count[256] = {};
  for (int i : members) {
    const Descriptor& d = all[static_cast<size_t>(i)];
    for (int w = 0; w < 4; ++w) {
      for (uint64_t bits = d[static_cast<size_t>(w)]; bits; bits &= bits - 1) ++count[64 * w + __builtin_ctzll(bits)];
    }
  }
  Descriptor c{};
  for (int b = 0; b < 256; ++b) {
    if (2 * count[b] > static_cast<int>(members.size())) c[static_cast<size_t>(b / 64)] |= uint64_t{1} << (b % 64);
  }
  return c;
}

int Nearest(const std::vector<Descriptor>& centres, const Descriptor& d) {
  int best = 257, best_i = 0;
  for (size_t c = 0; c < centres.size(); ++c) {
    const int h = HammingDistance(centres[c], d);
    if (h < best) {
      best = h;
      best_i = static_cast<int>(c);
    }
  }
  return best_i;
}

// k-majority clustering of `members` into at most k groups (fewer when there are fewer
// distinct descriptors), k-means++ seeded.
std::vector<std::vector<int>> Cluster(const std::vector<Descriptor>& all, const std::vector<int>& members, int k,
                                      int iterations, std::mt19937* rng) {
  std::vector<Descriptor> centres;
  std::vector<double> d2(members.size(), 0.0);
  centres.push_back(all[static_cast<size_t>(members[(*rng)() % members.size()])]);
  while (static_cast<int>(centres.size()) < k) {
    double total = 0.0;
    for (size_t m = 0; m < members.size(); ++m) {
      const double h = HammingDistance(all[static_cast<size_t>(members[m])], centres[static_cast<size_t>(Nearest(centres, all[static_cast<size_t>(members[m])]))]);
      d2[m] = h * h;
      total += d2[m];
    }
    if (total <= 0.0) break;  // every member coincides with a centre
    double u = (static_cast<double>((*rng)()) / 4294967296.0) * total;
    size_t pick = 0;
    for (; pick + 1 < members.size(); ++pick) {
      u -= d2[pick];
      if (u < 0.0 && d2[pick] > 0.0) break;
    }
    centres.push_back(all[static_cast<size_t>(members[pick])]);
  }
  std::vector<int> of(members.size(), -1);
  std::vector<std::vector<int>> groups;
  for (int it = 0; it < iterations; ++it) {
    bool changed = false;
    for (size_t m = 0; m < members.size(); ++m) {
      const int c = Nearest(centres, all[static_cast<size_t>(members[m])]);
      changed = changed || c != of[m];
      of[m] = c;
    }
    groups.assign(centres.size(), {});
    for (size_t m = 0; m < members.size(); ++m) groups[static_cast<size_t>(of[m])].push_back(members[m]);
    if (!changed) break;
    for (size_t c = 0; c < centres.size(); ++c) {
      if (!groups[c].empty()) centres[c] = Majority(all, groups[c]);
    }
  }
  groups.erase(std::remove_if(groups.begin(), groups.end(), [](const std::vector<int>& g) { return g.empty(); }),
               groups.end());
  return groups;
}

}  // namespace

Vocabulary Vocabulary::Train(const std::vector<const std::vector<Descriptor>*>& images, const VocabularyOptions& o) {
  o.Check();
  Vocabulary v;
  size_t total = 0;
  for (const auto* im : images) total += im->size();
  if (total == 0) return v;
  const size_t stride = (total + o.max_descriptors - 1) / o.max_descriptors;
  std::vector<Descriptor> sample;
  sample.reserve(total / stride + 1);
  size_t n = 0;
  for (const auto* im : images) {
    for (const Descriptor& d : *im) {
      if (n++ % stride == 0) sample.push_back(d);
    }
  }
  v.depth_ = o.depth;
  std::mt19937 rng(o.seed);
  // Breadth first: a node's children are contiguous in nodes_.
  struct Pending {
    int node;
    int level;
    std::vector<int> members;
  };
  std::vector<int> all(sample.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  v.nodes_.push_back({Majority(sample, all), -1, 0, -1});
  std::vector<Pending> queue{{0, 0, std::move(all)}};
  int words = 0;
  for (size_t q = 0; q < queue.size(); ++q) {
    Pending p = std::move(queue[q]);
    std::vector<std::vector<int>> groups;
    if (p.level < o.depth && p.members.size() > 1) groups = Cluster(sample, p.members, o.branching, o.iterations, &rng);
    if (groups.size() < 2) {
      v.nodes_[static_cast<size_t>(p.node)].word = words++;
      continue;
    }
    v.nodes_[static_cast<size_t>(p.node)].first_child = static_cast<int>(v.nodes_.size());
    v.nodes_[static_cast<size_t>(p.node)].children = static_cast<int>(groups.size());
    for (auto& g : groups) {
      queue.push_back({static_cast<int>(v.nodes_.size()), p.level + 1, std::move(g)});
      v.nodes_.push_back({Majority(sample, queue.back().members), -1, 0, -1});
    }
  }
  // idf over the training images (every descriptor, not only the sample).
  std::vector<int> images_with(static_cast<size_t>(words), 0);
  std::vector<int> seen(static_cast<size_t>(words), -1);
  v.idf_.assign(static_cast<size_t>(words), 0.0);  // Word() needs idf_ sized
  for (size_t i = 0; i < images.size(); ++i) {
    for (const Descriptor& d : *images[i]) {
      const int w = v.Word(d);
      if (seen[static_cast<size_t>(w)] != static_cast<int>(i)) {
        seen[static_cast<size_t>(w)] = static_cast<int>(i);
        ++images_with[static_cast<size_t>(w)];
      }
    }
  }
  const double N = static_cast<double>(images.size());
  for (int w = 0; w < words; ++w) {
    // A word no training image holds (possible only through the majority centres) gets
    // the rarest weight.
    v.idf_[static_cast<size_t>(w)] = std::log(N / std::max(1, images_with[static_cast<size_t>(w)]));
  }
  return v;
}

int Vocabulary::Word(const Descriptor& d) const { return nodes_[static_cast<size_t>(NodeAt(d, depth_))].word; }

int Vocabulary::NodeAt(const Descriptor& d, int level) const {
  int node = 0;
  for (int l = 0; l < level && nodes_[static_cast<size_t>(node)].children > 0; ++l) {
    const Node& n = nodes_[static_cast<size_t>(node)];
    int best = 257, best_c = n.first_child;
    for (int c = n.first_child; c < n.first_child + n.children; ++c) {
      const int h = HammingDistance(nodes_[static_cast<size_t>(c)].centre, d);
      if (h < best) {
        best = h;
        best_c = c;
      }
    }
    node = best_c;
  }
  return node;
}

BowVector Vocabulary::Transform(const std::vector<Descriptor>& descriptors) const {
  BowVector bow;
  if (empty() || descriptors.empty()) return bow;
  std::map<int, int> count;
  for (const Descriptor& d : descriptors) ++count[Word(d)];
  double sum = 0.0;
  for (const auto& [w, c] : count) {
    const double weight = Idf(w) * c;
    if (weight <= 0.0) continue;
    bow.emplace_back(w, weight);
    sum += weight;
  }
  for (auto& [w, weight] : bow) weight /= sum;
  return bow;
}

double Vocabulary::Score(const BowVector& a, const BowVector& b) {
  // For L1-normalised vectors 1 - |a - b|_1 / 2 = sum over common words of
  // (|a_w| + |b_w| - |a_w - b_w|) / 2.
  double s = 0.0;
  for (size_t i = 0, j = 0; i < a.size() && j < b.size();) {
    if (a[i].first < b[j].first) {
      ++i;
    } else if (b[j].first < a[i].first) {
      ++j;
    } else {
      s += a[i].second + b[j].second - std::abs(a[i].second - b[j].second);
      ++i;
      ++j;
    }
  }
  return 0.5 * s;
}

void KeyFrameDatabase::Clear() {
  inverted_.clear();
  vectors_.clear();
}

void KeyFrameDatabase::Add(int keyframe, BowVector bow) {
  Remove(keyframe);
  for (const auto& [w, weight] : bow) {
    if (static_cast<size_t>(w) >= inverted_.size()) inverted_.resize(static_cast<size_t>(w) + 1);
    inverted_[static_cast<size_t>(w)].push_back(keyframe);
  }
  vectors_[keyframe] = std::move(bow);
}

void KeyFrameDatabase::Remove(int keyframe) {
  const auto it = vectors_.find(keyframe);
  if (it == vectors_.end()) return;
  for (const auto& [w, weight] : it->second) {
    auto& list = inverted_[static_cast<size_t>(w)];
    list.erase(std::remove(list.begin(), list.end(), keyframe), list.end());
  }
  vectors_.erase(it);
}

const BowVector* KeyFrameDatabase::Find(int keyframe) const {
  const auto it = vectors_.find(keyframe);
  return it == vectors_.end() ? nullptr : &it->second;
}

std::vector<std::pair<double, int>> KeyFrameDatabase::Query(const BowVector& bow, double min_score,
                                                            const std::function<bool(int)>& skip) const {
  // Words in common per keyframe, counted in a vector over the ids (keyframe ids are dense).
  std::vector<int> common;
  std::vector<int> touched;
  for (const auto& [w, weight] : bow) {
    if (static_cast<size_t>(w) >= inverted_.size()) continue;
    for (int k : inverted_[static_cast<size_t>(w)]) {
      if (static_cast<size_t>(k) >= common.size()) common.resize(static_cast<size_t>(k) + 1, 0);
      if (common[static_cast<size_t>(k)]++ == 0) touched.push_back(k);
    }
  }
  std::sort(touched.begin(), touched.end());
  int most = 0;
  std::vector<int> kept;
  for (int k : touched) {
    if (skip(k)) continue;
    kept.push_back(k);
    most = std::max(most, common[static_cast<size_t>(k)]);
  }
  std::vector<std::pair<double, int>> out;
  for (int k : kept) {
    if (common[static_cast<size_t>(k)] < 0.8 * most) continue;
    const double s = Vocabulary::Score(bow, vectors_.at(k));
    if (s >= min_score) out.emplace_back(s, k);
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.first != b.first ? a.first > b.first : a.second < b.second; });
  return out;
}

}  // namespace mhslam::slam
