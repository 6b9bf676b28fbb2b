#include "eval/report.h"

#include <cstdio>

#include <nlohmann/json.hpp>

namespace mhslam::eval {
namespace {

std::string Fixed(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.6f", v);
  return buf;
}

void AppendStatsText(std::string* out, const ErrorStatistics& s) {
  const std::pair<const char*, double> rows[] = {{"max", s.max},   {"mean", s.mean}, {"median", s.median},
                                                 {"min", s.min},   {"rmse", s.rmse}, {"sse", s.sse},
                                                 {"std", s.std}};
  for (const auto& [name, value] : rows) {
    char buf[96];
    std::snprintf(buf, sizeof(buf), "%10s\t%s\n", name, Fixed(value).c_str());
    *out += buf;
  }
}

nlohmann::json StatsJson(const ErrorStatistics& s) {
  return {{"pairs", s.count}, {"rmse", s.rmse}, {"mean", s.mean}, {"median", s.median}, {"std", s.std},
          {"min", s.min},     {"max", s.max},   {"sse", s.sse}};
}

nlohmann::json Sim3Json(const Sim3& S) {
  nlohmann::json R = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) R.push_back({S.rotation(r, 0), S.rotation(r, 1), S.rotation(r, 2)});
  return {{"rotation", R},
          {"translation", {S.translation.x(), S.translation.y(), S.translation.z()}},
          {"scale", S.scale}};
}

std::string StatsCsvRow(const ErrorStatistics& s) {
  std::string row = std::to_string(s.count);
  for (double v : {s.rmse, s.mean, s.median, s.std, s.min, s.max, s.sse}) {
    char buf[40];
    std::snprintf(buf, sizeof(buf), ",%.9g", v);
    row += buf;
  }
  return row;
}

std::string AssociationName(const AssociationOptions& a) {
  return a.method == AssociationMethod::kNearest ? "nearest" : "one-to-one";
}

}  // namespace

std::string FormatAteText(const AteReport& report) {
  const AteResult& r = *report.result;
  const PoseRelation rel = report.options.relation;
  std::string out = std::string("APE w.r.t. ") + PoseRelationDescription(rel);
  if (*PoseRelationUnit(rel)) out += std::string(" (") + PoseRelationUnit(rel) + ")";
  out += "\n(with " + AlignmentDescription(report.options.alignment) + ")\n\n";
  char buf[128];
  std::snprintf(buf, sizeof(buf), "%10s\t%zu\n", "pairs", r.stats.count);
  out += buf;
  AppendStatsText(&out, r.stats);
  std::snprintf(buf, sizeof(buf), "%10s\t%.9f\n", "scale", r.alignment.scale);
  out += buf;
  return out;
}

std::string FormatAteJson(const AteReport& report) {
  const AteResult& r = *report.result;
  nlohmann::json j = StatsJson(r.stats);
  j["metric"] = "ape";
  j["reference"] = report.ref_name;
  j["estimate"] = report.est_name;
  j["pose_relation"] = PoseRelationName(report.options.relation);
  j["unit"] = PoseRelationUnit(report.options.relation);
  j["alignment"] = AlignmentModeName(report.options.alignment);
  j["association"] = AssociationName(report.options.association);
  j["t_max_diff_s"] = report.options.association.MaxDiff();
  j["t_offset_s"] = report.options.association.t_offset;
  j["scale"] = r.alignment.scale;
  j["S_ref_est"] = Sim3Json(r.alignment);
  return j.dump(2) + "\n";
}

std::string FormatAteCsv(const AteReport& report) {
  const AteResult& r = *report.result;
  std::string out = "metric,reference,estimate,pose_relation,unit,alignment,association,pairs,rmse,mean,median,std,min,max,sse,scale\n";
  char scale[40];
  std::snprintf(scale, sizeof(scale), ",%.12g", r.alignment.scale);
  out += "ape," + report.ref_name + "," + report.est_name + "," + PoseRelationName(report.options.relation) + "," +
         PoseRelationUnit(report.options.relation) + "," + AlignmentModeName(report.options.alignment) + "," +
         AssociationName(report.options.association) + "," + StatsCsvRow(r.stats) + scale + "\n";
  return out;
}

std::string FormatRpeText(const RpeReport& report) {
  const RpeResult& r = *report.result;
  char head[160];
  std::snprintf(head, sizeof(head), "for delta = %g (%s) using %s pairs\n(with %s)\n", report.options.delta,
                DeltaUnitName(report.options.delta_unit), report.options.all_pairs ? "all" : "consecutive",
                AlignmentDescription(report.options.alignment).c_str());
  std::string out = std::string("RPE w.r.t. translation part (m)\n") + head + "\n";
  char buf[96];
  std::snprintf(buf, sizeof(buf), "%10s\t%zu\n", "pairs", r.translation.count);
  out += buf;
  AppendStatsText(&out, r.translation);
  out += std::string("\nRPE w.r.t. rotation angle in degrees (deg)\n") + head + "\n";
  AppendStatsText(&out, r.rotation_deg);
  return out;
}

std::string FormatRpeJson(const RpeReport& report) {
  const RpeResult& r = *report.result;
  nlohmann::json j;
  j["metric"] = "rpe";
  j["reference"] = report.ref_name;
  j["estimate"] = report.est_name;
  j["delta"] = report.options.delta;
  j["delta_unit"] = DeltaUnitName(report.options.delta_unit);
  j["all_pairs"] = report.options.all_pairs;
  j["alignment"] = AlignmentModeName(report.options.alignment);
  j["association"] = AssociationName(report.options.association);
  j["translation_m"] = StatsJson(r.translation);
  j["rotation_deg"] = StatsJson(r.rotation_deg);
  j["scale"] = r.alignment.scale;
  return j.dump(2) + "\n";
}

std::string FormatRpeCsv(const RpeReport& report) {
  const RpeResult& r = *report.result;
  std::string out = "metric,reference,estimate,delta,delta_unit,all_pairs,pose_relation,unit,pairs,rmse,mean,median,std,min,max,sse\n";
  char delta[64];
  std::snprintf(delta, sizeof(delta), "%g,%s,%d", report.options.delta, DeltaUnitName(report.options.delta_unit),
                report.options.all_pairs ? 1 : 0);
  const std::string prefix = "rpe," + report.ref_name + "," + report.est_name + "," + delta + ",";
  out += prefix + "trans_part,m," + StatsCsvRow(r.translation) + "\n";
  out += prefix + "angle_deg,deg," + StatsCsvRow(r.rotation_deg) + "\n";
  return out;
}

}  // namespace mhslam::eval
