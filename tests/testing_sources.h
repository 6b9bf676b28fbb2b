// Test helper: a frame source that passes another one through, for tests that change
// what a recording delivers (interruptions, faults, black-outs) by overriding Next.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "slam/sources.h"

namespace mhslam::testing {

class WrappedSource : public slam::FrameSource {
 public:
  explicit WrappedSource(std::unique_ptr<slam::FrameSource> inner) : inner_(std::move(inner)) {}
  size_t size() const override { return inner_->size(); }
  bool Next(slam::InputFrame* f) override { return inner_->Next(f); }
  const CameraCalibration& calibration() const override { return inner_->calibration(); }
  const std::optional<slam::RoomDictionary>& rooms() const override { return inner_->rooms(); }
  std::string name() const override { return inner_->name(); }
  std::string kind() const override { return inner_->kind(); }
  std::string stopped() const override { return inner_->stopped(); }

 private:
  std::unique_ptr<slam::FrameSource> inner_;
};

}  // namespace mhslam::testing
