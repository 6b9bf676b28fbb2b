// Text, JSON and CSV renderings of trajectory-error results (for the CLI and the suite).
#pragma once

#include <string>

#include "eval/pose_error.h"

namespace mhslam::eval {

struct AteReport {
  std::string ref_name, est_name;
  AteOptions options;
  const AteResult* result = nullptr;
};

struct RpeReport {
  std::string ref_name, est_name;
  RpeOptions options;
  const RpeResult* result = nullptr;
};

// An aligned table in evo's layout ("APE w.r.t. translation part (m)", then the
// statistics with 6 decimals), plus the pair count and the alignment's scale.
std::string FormatAteText(const AteReport& report);
std::string FormatAteJson(const AteReport& report);
// A header line and one row: metric,...,rmse,mean,median,std,min,max,sse,scale
std::string FormatAteCsv(const AteReport& report);

std::string FormatRpeText(const RpeReport& report);
std::string FormatRpeJson(const RpeReport& report);
std::string FormatRpeCsv(const RpeReport& report);

}  // namespace mhslam::eval
