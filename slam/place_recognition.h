// Appearance-based place recognition for keypoint loop detection: a vocabulary of binary
// visual words trained on the map's own ORB descriptors (nothing is downloaded or
// shipped), bag-of-words vectors and an inverted-file keyframe database, in the manner of
// DBoW2 (Galvez-Lopez & Tardos, T-RO 2012) as ORB-SLAM uses it.
//
// The vocabulary is a tree: a node's descriptors are split into `branching` clusters by
// k-majority (k-means in Hamming space, where a centre is the per-bit majority of its
// members; seeded k-means++ starts), down to `depth` levels; the leaves are the words. A
// word's weight is its idf, log(N / n_w) over the N training images (a word in every
// image weighs nothing); an image's vector holds its words' tf-idf, L1-normalised, and
// two vectors score 1 - |a - b|_1 / 2: 1 for the same words in the same proportions, 0
// for none in common. Everything is deterministic: the same descriptors and seed give
// the same vocabulary.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <utility>
#include <vector>

#include "slam/frame.h"

namespace mhslam::slam {

struct VocabularyOptions {
  int branching = 10;
  // Up to branching^depth words. 10^4 words from 10^5 descriptors: on a corridor walked
  // there and back and there again, 3.4x fewer consistent false candidates than 10^3
  // (the same place seen the other way round scores like a revisit with few words).
  int depth = 4;
  int iterations = 8;               // k-majority rounds per node, at most
  size_t max_descriptors = 100000;  // training sample (evenly strided over all images)
  uint32_t seed = 1;
  void Check() const;  // throws InputError
};

using BowVector = std::vector<std::pair<int, double>>;  // (word, weight), ascending words

class Vocabulary {
 public:
  // Trains on the descriptors of `images` (one vector per image, for the idf).
  static Vocabulary Train(const std::vector<const std::vector<Descriptor>*>& images,
                          const VocabularyOptions& options = {});
  bool empty() const { return idf_.empty(); }
  int words() const { return static_cast<int>(idf_.size()); }
  int Word(const Descriptor& d) const;  // the leaf reached by the nearest centres
  // The node the descent reaches after `level` steps (0: the root; a leaf above that
  // level is its own node): descriptors in the same node are candidate matches, as
  // ORB-SLAM's direct index has them (a match across a node border is lost).
  int NodeAt(const Descriptor& d, int level) const;
  int depth() const { return depth_; }
  double Idf(int word) const { return idf_[static_cast<size_t>(word)]; }
  BowVector Transform(const std::vector<Descriptor>& descriptors) const;
  static double Score(const BowVector& a, const BowVector& b);

 private:
  struct Node {
    Descriptor centre{};
    int first_child = -1;  // children are contiguous
    int children = 0;
    int word = -1;         // leaves only
  };
  std::vector<Node> nodes_;  // nodes_[0] is the root
  std::vector<double> idf_;  // by word
  int depth_ = 0;
};

// Keyframes by their bag-of-words vectors, with an inverted file (word -> keyframes).
class KeyFrameDatabase {
 public:
  void Clear();
  void Add(int keyframe, BowVector bow);
  void Remove(int keyframe);
  const BowVector* Find(int keyframe) const;
  size_t size() const { return vectors_.size(); }
  // The keyframes scoring at least min_score against `bow`, best first (ties by id),
  // among those that share at least 80 % of the most words any keyframe shares with it
  // (ORB-SLAM's pre-selection) and for which `skip` is false.
  std::vector<std::pair<double, int>> Query(const BowVector& bow, double min_score,
                                            const std::function<bool(int)>& skip) const;

 private:
  std::vector<std::vector<int>> inverted_;
  std::map<int, BowVector> vectors_;
};

}  // namespace mhslam::slam
