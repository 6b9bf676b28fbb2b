// Replays the inputs the fuzzers found (tests/fuzz_regressions/<target>/, see
// scripts/fuzz.sh) through the same entry points: each must be read or rejected with
// a named error, never crash (under the sanitizer build too).
#include <filesystem>

#include <gtest/gtest.h>

#include "core/file_util.h"
#include "fuzz/fuzz_targets.h"
#include "testing.h"

namespace mhslam::fuzz {
namespace {

namespace fs = std::filesystem;

TEST(FuzzRegressions, EveryKeptInputIsReadOrRejectedCleanly) {
  const fs::path root = fs::path(mhslam::testing::SourceDir()) / "tests" / "fuzz_regressions";
  size_t replayed = 0;
  for (const NamedTarget& t : Targets()) {
    const fs::path dir = root / t.name;
    if (!fs::is_directory(dir)) continue;
    for (const auto& e : fs::directory_iterator(dir)) {
      if (!e.is_regular_file()) continue;
      const std::string bytes = ReadFile(e.path().string());
      SCOPED_TRACE(e.path().string());
      EXPECT_NO_THROW(t.run(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()));
      ++replayed;
    }
  }
  EXPECT_GT(replayed, 0u) << "no inputs under " << root;
}

// Empty and one-byte inputs for every target.
TEST(FuzzRegressions, EmptyAndTinyInputs) {
  for (const NamedTarget& t : Targets()) {
    SCOPED_TRACE(t.name);
    EXPECT_NO_THROW(t.run(nullptr, 0));
    const uint8_t one[1] = {'{'};
    EXPECT_NO_THROW(t.run(one, 1));
  }
}

}  // namespace
}  // namespace mhslam::fuzz
