#include "eval/map_view.h"

#include <GL/osmesa.h>
#include <GL/gl.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/file_util.h"
#include "core/trajectory_io.h"
#include "eval/reference_walls.h"
#include "eval/run_metrics.h"

namespace mhslam::eval {
namespace fs = std::filesystem;
namespace {

// map.ply as `mhslam run` writes it, read by its header: binary little-endian vertices
// with float x, y, z and optionally uchar red, green, blue and int wall.
std::vector<MapView::Point> ReadMapPly(const std::string& path) {
  const std::string data = ReadFile(path);
  const size_t end = data.find("end_header\n");
  if (data.rfind("ply\n", 0) != 0 || end == std::string::npos) {
    throw InputError(path, 1, "not a PLY file (expected 'ply' ... 'end_header')");
  }
  std::istringstream header(data.substr(0, end));
  std::string line;
  long long count = -1;
  struct Property {
    std::string name, type;
    size_t offset;
  };
  std::vector<Property> properties;
  size_t stride = 0;
  int line_no = 0;
  bool in_vertex = false;
  while (std::getline(header, line)) {
    ++line_no;
    std::istringstream words(line);
    std::string key;
    words >> key;
    if (key == "format") {
      std::string f;
      words >> f;
      if (f != "binary_little_endian") throw InputError(path, line_no, "format '" + f + "': expected binary_little_endian (as mhslam run writes)");
    } else if (key == "element") {
      std::string name;
      long long n = -1;
      words >> name >> n;
      in_vertex = name == "vertex";
      if (in_vertex) count = n;
      else if (n != 0) throw InputError(path, line_no, "element '" + name + "': only vertices are read");
      if (in_vertex && n < 0) throw InputError(path, line_no, "element vertex: expected a count >= 0");
    } else if (key == "property" && in_vertex) {
      std::string type, name;
      words >> type >> name;
      size_t size = 0;
      if (type == "float" || type == "float32" || type == "int" || type == "int32") size = 4;
      else if (type == "uchar" || type == "uint8") size = 1;
      else if (type == "double" || type == "float64") size = 8;
      else throw InputError(path, line_no, "property type '" + type + "': expected float, double, uchar or int");
      properties.push_back({name, type, stride});
      stride += size;
    }
  }
  if (count < 0) throw InputError(path, 0, "no 'element vertex' in the header");
  auto find = [&](const std::string& name) -> const Property* {
    for (const Property& p : properties) {
      if (p.name == name) return &p;
    }
    return nullptr;
  };
  const Property *px = find("x"), *py = find("y"), *pz = find("z");
  if (!px || !py || !pz) throw InputError(path, 0, "the vertices have no x, y, z properties");
  const size_t body = end + std::strlen("end_header\n");
  if (static_cast<unsigned long long>(count) > (data.size() - body) / std::max<size_t>(stride, 1)) {
    throw InputError(path, 0, "holds " + std::to_string(count) + " vertices of " + std::to_string(stride) + " bytes in its header but " +
                                  std::to_string(data.size() - body) + " bytes after it: cut short");
  }
  auto real = [&](const char* at, const Property& p) -> double {
    if (p.type == "double" || p.type == "float64") {
      double v;
      std::memcpy(&v, at + p.offset, 8);
      return v;
    }
    if (p.type == "int" || p.type == "int32") {
      int32_t v;
      std::memcpy(&v, at + p.offset, 4);
      return v;
    }
    if (p.type == "uchar" || p.type == "uint8") return static_cast<unsigned char>(at[p.offset]);
    float v;
    std::memcpy(&v, at + p.offset, 4);
    return v;
  };
  const Property *pr = find("red"), *pg = find("green"), *pb = find("blue"), *pw = find("wall");
  std::vector<MapView::Point> points;
  points.reserve(static_cast<size_t>(count));
  for (long long i = 0; i < count; ++i) {
    const char* at = data.data() + body + static_cast<size_t>(i) * stride;
    MapView::Point p;
    p.position = Eigen::Vector3f(static_cast<float>(real(at, *px)), static_cast<float>(real(at, *py)),
                                 static_cast<float>(real(at, *pz)));
    if (!p.position.allFinite()) continue;
    p.rgb = {160, 160, 160};
    if (pr && pg && pb) {
      p.rgb = {static_cast<unsigned char>(real(at, *pr)), static_cast<unsigned char>(real(at, *pg)),
               static_cast<unsigned char>(real(at, *pb))};
    }
    if (pw) p.wall = static_cast<int>(real(at, *pw));
    points.push_back(p);
  }
  return points;
}

// A TUM file; one with no pose lines (a run that tracked nothing) is an empty trajectory.
Trajectory ReadTum(const std::string& path) {
  const std::string text = ReadFile(path);
  bool any = false;
  size_t start = 0;
  while (start < text.size() && !any) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    const size_t first = text.find_first_not_of(" \t\r", start);
    any = first < end && text[first] != '#';
    start = end + 1;
  }
  if (!any) return {};
  TrajectoryReadOptions o;
  o.format = TrajectoryFormat::kTum;
  o.duplicates = DuplicateStamps::kKeepFirst;
  return ReadTrajectory(path, o);
}

}  // namespace

MapView ReadMapView(const MapViewSources& s) {
  const fs::path dir(s.run_dir);
  if (!fs::is_directory(dir)) throw InputError(s.run_dir, 0, "not a folder (expected the output folder of mhslam run)");
  MapView v;
  const std::string ply = (dir / "map.ply").string(), yaml = (dir / "map.yaml").string(),
                    traj = (dir / "trajectory.txt").string(), aligned = (dir / "trajectory_aligned.txt").string();
  for (const std::string& f : {ply, yaml, traj}) {
    if (!fs::is_regular_file(f)) throw InputError(f, 0, "missing (expected the outputs of mhslam run)");
  }
  v.points = ReadMapPly(ply);
  const SlamMap map = ReadSlamMap(yaml);
  const Trajectory est = ReadTum(traj);
  // The frame: the one the evaluation brought the map in by (metrics.json's
  // map_alignment), else the ATE's, recovered exactly from one pose pair
  // (trajectory_aligned is S * trajectory, pose by pose).
  Sim3 S;
  const std::string metrics = (dir / "metrics.json").string();
  if (fs::is_regular_file(metrics)) {
    try {
      const nlohmann::json j = nlohmann::json::parse(ReadFile(metrics));
      if (j.contains("map_alignment")) {
        const auto& q = j.at("map_alignment").at("quaternion_xyzw");
        const auto& t = j.at("map_alignment").at("translation");
        S.rotation = Eigen::Quaterniond(q.at(3).get<double>(), q.at(0).get<double>(), q.at(1).get<double>(),
                                        q.at(2).get<double>())
                         .normalized()
                         .toRotationMatrix();
        S.translation = Eigen::Vector3d(t.at(0).get<double>(), t.at(1).get<double>(), t.at(2).get<double>());
        v.aligned = true;
      }
    } catch (const nlohmann::json::exception& e) {
      throw InputError(metrics, 0, std::string("map_alignment: expected {quaternion_xyzw: [4], translation: [3]}: ") +
                                       e.what());
    }
  }
  if (!v.aligned && fs::is_regular_file(aligned) && !est.empty()) {
    const Trajectory al = ReadTum(aligned);
    std::map<double, size_t> index;
    for (size_t i = 0; i < est.size(); ++i) index[est.stamps[i]] = i;
    for (size_t k = 0; k < al.size() && !v.aligned; ++k) {
      auto it = index.find(al.stamps[k]);
      if (it == index.end()) continue;
      const Pose3 Te = est.pose(it->second), Ta = al.pose(k);
      S.rotation = Ta.rotation() * Te.rotation().transpose();
      S.translation = Ta.translation() - S.rotation * Te.translation();
      v.aligned = true;
    }
  }
  if (!v.aligned && (!s.reference_cloud.empty() || !s.ground_truth.empty())) {
    throw InputError(aligned, 0, "missing: a reference cloud or ground truth is drawn in the reference frame, which "
                                 "the evaluation gives (run `mhslam eval SEQ " + s.run_dir + "` first)");
  }
  auto to_view = [&](const Eigen::Vector3d& p) { return S * p; };
  for (auto& p : v.points) p.position = to_view(p.position.cast<double>()).cast<float>();
  for (const SlamMapMarker& m : map.markers) {
    Pose3 T = m.T_w_m;
    if (v.aligned) T = S.Apply(T);
    v.markers.push_back({m.id, m.size, T});
  }
  std::map<std::string, Eigen::Vector3d> wall_centre;
  for (const WallPlane& w : map.walls) wall_centre[w.id] = to_view(w.centre);
  for (const SlamMapRoom& r : map.rooms) {
    MapView::Room room;
    room.centre = to_view(r.centre);
    for (const auto& side : r.sides) {
      for (const std::string& id : side) {
        if (auto it = wall_centre.find(id); it != wall_centre.end()) room.wall_centres.push_back(it->second);
      }
    }
    v.rooms.push_back(room);
  }
  for (size_t i = 0; i < est.size(); ++i) v.trajectory.push_back(to_view(est.positions[i]));
  if (v.aligned) {
    v.up = Eigen::Vector3d::UnitZ();
  } else {
    Eigen::Vector3d down = Eigen::Vector3d::Zero();
    for (const auto& q : est.orientations) down += q * Eigen::Vector3d::UnitY();
    v.up = down.norm() > 0.1 * static_cast<double>(std::max<size_t>(est.size(), 1)) ? Eigen::Vector3d(-down.normalized())
                                                                                   : Eigen::Vector3d(-Eigen::Vector3d::UnitY());
  }
  if (!s.ground_truth.empty()) {
    const Trajectory gt = ReadTum(s.ground_truth);
    v.ground_truth = gt.positions;
  }
  if (!s.reference_cloud.empty()) {
    std::vector<Eigen::Vector3f> cloud = ReadPointCloud(s.reference_cloud);
    const size_t step = std::max<size_t>(1, (cloud.size() + s.max_reference_points - 1) / std::max<size_t>(s.max_reference_points, 1));
    for (size_t i = 0; i < cloud.size(); i += step) v.reference_cloud.push_back(cloud[i]);
  }
  return v;
}

std::optional<MapViewKind> ParseMapViewKind(const std::string& name) {
  if (name == "top") return MapViewKind::kTop;
  if (name == "perspective") return MapViewKind::kPerspective;
  if (name == "both") return MapViewKind::kBoth;
  return std::nullopt;
}

namespace {

struct Frame {
  Eigen::Vector3d centre, e1, e2, up;  // e1, e2: horizontal axes (e1 right in the top view)
  double half_1 = 1, half_2 = 1, half_up = 1, radius = 1;
};

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

// The extent of what is drawn (robust to a few far points), in the view's axes.
Frame FrameOf(const MapView& v) {
  Frame f;
  f.up = v.up.normalized();
  Eigen::Vector3d x = Eigen::Vector3d::UnitX();
  if (std::abs(x.dot(f.up)) > 0.9) x = Eigen::Vector3d::UnitY();
  f.e1 = (x - x.dot(f.up) * f.up).normalized();
  f.e2 = f.up.cross(f.e1);
  auto in_view = [&](const Eigen::Vector3d& p) { return Eigen::Vector3d(p.dot(f.e1), p.dot(f.e2), p.dot(f.up)); };
  // Point clouds by their 1st..99th percentiles (a few far points must not shrink the
  // view), the trajectories, markers and rooms whole.
  std::array<std::vector<double>, 3> cloud;
  auto add = [&](const Eigen::Vector3d& p) {
    const Eigen::Vector3d q = in_view(p);
    for (int k = 0; k < 3; ++k) cloud[static_cast<size_t>(k)].push_back(q[k]);
  };
  for (const auto& p : v.points) add(p.position.cast<double>());
  for (const auto& p : v.reference_cloud) add(p.cast<double>());
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = Eigen::Vector3d::Constant(-1e300);
  if (!cloud[0].empty()) {
    for (int k = 0; k < 3; ++k) {
      lo[k] = Percentile(cloud[static_cast<size_t>(k)], 0.01);
      hi[k] = Percentile(cloud[static_cast<size_t>(k)], 0.99);
    }
  }
  auto extend = [&](const Eigen::Vector3d& p) {
    const Eigen::Vector3d q = in_view(p);
    lo = lo.cwiseMin(q), hi = hi.cwiseMax(q);
  };
  for (const auto& p : v.trajectory) extend(p);
  for (const auto& p : v.ground_truth) extend(p);
  for (const auto& m : v.markers) extend(m.T_w_m.translation());
  for (const auto& r : v.rooms) extend(r.centre);
  const Eigen::Vector3d mid = 0.5 * (lo + hi);
  f.centre = mid.x() * f.e1 + mid.y() * f.e2 + mid.z() * f.up;
  f.half_1 = std::max(0.5, 0.5 * (hi[0] - lo[0]));
  f.half_2 = std::max(0.5, 0.5 * (hi[1] - lo[1]));
  f.half_up = std::max(0.5, 0.5 * (hi[2] - lo[2]));
  f.radius = std::sqrt(f.half_1 * f.half_1 + f.half_2 * f.half_2 + f.half_up * f.half_up);
  return f;
}

void Vertex(const Eigen::Vector3d& p) { glVertex3d(p.x(), p.y(), p.z()); }

// gluLookAt and gluPerspective, without linking GLU (OSMesa is the only GL here).
void LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& centre, const Eigen::Vector3d& up) {
  const Eigen::Vector3d f = (centre - eye).normalized();
  const Eigen::Vector3d s = f.cross(up).normalized();
  const Eigen::Vector3d u = s.cross(f);
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.block<1, 3>(0, 0) = s.transpose();
  m.block<1, 3>(1, 0) = u.transpose();
  m.block<1, 3>(2, 0) = -f.transpose();
  m.block<3, 1>(0, 3) = -m.block<3, 3>(0, 0) * eye;
  glLoadMatrixd(m.data());  // column-major, as GL wants
}

void Perspective(double fov_y_deg, double aspect, double z_near, double z_far) {
  const double t = 1.0 / std::tan(0.5 * fov_y_deg * M_PI / 180.0);
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  m(0, 0) = t / aspect;
  m(1, 1) = t;
  m(2, 2) = (z_far + z_near) / (z_near - z_far);
  m(2, 3) = 2.0 * z_far * z_near / (z_near - z_far);
  m(3, 2) = -1.0;
  glLoadMatrixd(m.data());
}

void DrawScene(const MapView& v, const MapViewOptions& o, bool top, const Frame& f) {
  // reference cloud: a background (no depth writes), so that its walls and ceiling never
  // hide the map drawn over it
  if (!v.reference_cloud.empty()) {
    glDepthMask(GL_FALSE);
    glPointSize(1.0f);
    glColor3f(0.78f, 0.78f, 0.78f);
    glBegin(GL_POINTS);
    for (const auto& p : v.reference_cloud) glVertex3f(p.x(), p.y(), p.z());
    glEnd();
    glDepthMask(GL_TRUE);
  }
  // map points, by wall
  glPointSize(o.point_size);
  glBegin(GL_POINTS);
  for (const auto& p : v.points) {
    if (p.wall < 0) glColor3ub(120, 120, 120);
    else glColor3ub(p.rgb[0], p.rgb[1], p.rgb[2]);
    glVertex3f(p.position.x(), p.position.y(), p.position.z());
  }
  glEnd();
  // markers: black squares (from above, on top of the wall's points: a marker is on its wall)
  if (top) glDisable(GL_DEPTH_TEST);
  for (const auto& m : v.markers) {
    const double h = 0.5 * std::max(m.size, 0.05);
    const Eigen::Matrix3d R = m.T_w_m.rotation();
    const Eigen::Vector3d c = m.T_w_m.translation() + 0.01 * R.col(2);
    const Eigen::Vector3d x = R.col(0), y = R.col(1);
    glColor3f(0.0f, 0.0f, 0.0f);
    glBegin(GL_QUADS);
    Vertex(c - h * x - h * y), Vertex(c + h * x - h * y), Vertex(c + h * x + h * y), Vertex(c - h * x + h * y);
    glEnd();
    glLineWidth(top ? 4.0f : 2.0f);
    glBegin(GL_LINE_LOOP);
    Vertex(c - h * x - h * y), Vertex(c + h * x - h * y), Vertex(c + h * x + h * y), Vertex(c - h * x + h * y);
    glEnd();
  }
  if (top) glEnable(GL_DEPTH_TEST);
  // rooms: cubes at the centres, lines to their walls
  const double s = std::clamp(0.02 * f.radius, 0.08, 0.4);
  for (const auto& r : v.rooms) {
    glColor3f(0.95f, 0.45f, 0.05f);
    glLineWidth(2.0f);
    glBegin(GL_LINES);
    for (const auto& w : r.wall_centres) Vertex(r.centre), Vertex(w);
    glEnd();
    const Eigen::Vector3d a = f.e1 * s, b = f.e2 * s, u = f.up * s;
    const Eigen::Vector3d c = r.centre;
    const Eigen::Vector3d corner[8] = {c - a - b - u, c + a - b - u, c + a + b - u, c - a + b - u,
                                       c - a - b + u, c + a - b + u, c + a + b + u, c - a + b + u};
    const int faces[6][4] = {{0, 1, 2, 3}, {4, 5, 6, 7}, {0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
    const float shade[6] = {0.6f, 1.0f, 0.8f, 0.7f, 0.8f, 0.7f};
    glBegin(GL_QUADS);
    for (int k = 0; k < 6; ++k) {
      glColor3f(0.95f * shade[k], 0.45f * shade[k], 0.05f * shade[k]);
      for (int i : faces[k]) Vertex(corner[i]);
    }
    glEnd();
  }
  // trajectories, over everything in the top view
  if (top) glDisable(GL_DEPTH_TEST);
  if (!v.ground_truth.empty()) {
    glColor3f(0.25f, 0.25f, 0.25f);
    glLineWidth(1.5f);
    glBegin(GL_LINE_STRIP);
    for (const auto& p : v.ground_truth) Vertex(p);
    glEnd();
  }
  glColor3f(0.1f, 0.3f, 0.9f);
  glLineWidth(2.0f);
  glBegin(GL_LINE_STRIP);
  for (const auto& p : v.trajectory) Vertex(p);
  glEnd();
  if (top) glEnable(GL_DEPTH_TEST);
}

// Sets up the top view (orthographic, looking down `up`) in a viewport of w x h; returns
// its world -> pixel mapping (pixel rows from the top of the viewport).
Eigen::Matrix<double, 2, 4> SetupTop(const Frame& f, int w, int h) {
  const double aspect = static_cast<double>(w) / h;
  double hw = 1.08 * f.half_1, hh = 1.08 * f.half_2;
  if (hw / hh > aspect) hh = hw / aspect;
  else hw = hh * aspect;
  glMatrixMode(GL_PROJECTION);
  glLoadIdentity();
  glOrtho(-hw, hw, -hh, hh, -10.0 * f.radius - 10, 10.0 * f.radius + 10);
  glMatrixMode(GL_MODELVIEW);
  glLoadIdentity();
  const Eigen::Vector3d eye = f.centre + f.up * (2.0 * f.radius + 1.0);
  LookAt(eye, f.centre, f.e2);
  Eigen::Matrix<double, 2, 4> P;
  // column = (e1·(X - c) + hw) / (2 hw) * w; row = (hh - e2·(X - c)) / (2 hh) * h
  P.row(0) << f.e1.transpose() * (w / (2 * hw)), -f.e1.dot(f.centre) * (w / (2 * hw)) + w / 2.0;
  P.row(1) << -f.e2.transpose() * (h / (2 * hh)), f.e2.dot(f.centre) * (h / (2 * hh)) + h / 2.0;
  return P;
}

void SetupPerspective(const Frame& f, int w, int h) {
  const double fov = 40.0, az = -55.0 * M_PI / 180.0, el = 38.0 * M_PI / 180.0;
  const double dist = 1.05 * f.radius / std::sin(0.5 * fov * M_PI / 180.0);
  glMatrixMode(GL_PROJECTION);
  glLoadIdentity();
  Perspective(fov, static_cast<double>(w) / h, std::max(0.05, dist - 3 * f.radius), dist + 3 * f.radius);
  glMatrixMode(GL_MODELVIEW);
  glLoadIdentity();
  const Eigen::Vector3d dir = std::cos(el) * (std::cos(az) * f.e1 + std::sin(az) * f.e2) + std::sin(el) * f.up;
  const Eigen::Vector3d eye = f.centre + dist * dir;
  LookAt(eye, f.centre, f.up);
}

}  // namespace

MapRender RenderMapView(const MapView& v, const MapViewOptions& o) {
  if (o.width < 64 || o.height < 64 || o.width > 8192 || o.height > 8192) {
    throw InputError("image size " + std::to_string(o.width) + "x" + std::to_string(o.height) + ": expected 64..8192 on each side");
  }
  if (v.points.empty() && v.trajectory.empty() && v.markers.empty() && v.reference_cloud.empty()) {
    throw InputError("nothing to draw: the run has no map points, markers or trajectory");
  }
  const Frame f = FrameOf(v);
  OSMesaContext ctx = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, nullptr);
  if (!ctx) throw LogicError("OSMesa: cannot create an offscreen context");
  std::vector<unsigned char> buffer(static_cast<size_t>(o.width) * o.height * 4);
  if (!OSMesaMakeCurrent(ctx, buffer.data(), GL_UNSIGNED_BYTE, o.width, o.height)) {
    OSMesaDestroyContext(ctx);
    throw LogicError("OSMesa: cannot make the context current");
  }
  glClearColor(1.0f, 1.0f, 1.0f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glEnable(GL_POINT_SMOOTH);
  glEnable(GL_LINE_SMOOTH);
  MapRender out;
  out.width = o.width;
  out.height = o.height;
  const bool both = o.kind == MapViewKind::kBoth;
  const int half = both ? o.width / 2 : o.width;
  if (o.kind != MapViewKind::kPerspective) {
    glViewport(0, 0, half, o.height);
    out.top_projection = SetupTop(f, half, o.height);
    DrawScene(v, o, true, f);
  }
  if (o.kind != MapViewKind::kTop) {
    const int x0 = both ? half : 0;
    glViewport(x0, 0, o.width - x0, o.height);
    glClear(GL_DEPTH_BUFFER_BIT);
    SetupPerspective(f, o.width - x0, o.height);
    DrawScene(v, o, false, f);
  }
  glFinish();
  OSMesaDestroyContext(ctx);
  // bottom-up RGBA -> top-down RGB
  out.rgb.resize(static_cast<size_t>(o.width) * o.height * 3);
  for (int r = 0; r < o.height; ++r) {
    const unsigned char* src = buffer.data() + static_cast<size_t>(o.height - 1 - r) * o.width * 4;
    unsigned char* dst = out.rgb.data() + static_cast<size_t>(r) * o.width * 3;
    for (int c = 0; c < o.width; ++c) std::memcpy(dst + 3 * c, src + 4 * c, 3);
  }
  if (o.labels) {
    cv::Mat img(o.height, o.width, CV_8UC3, out.rgb.data());  // RGB
    const cv::Scalar ink(40, 40, 40);
    const double scale = std::clamp(o.height / 900.0, 0.4, 1.2);
    const int th = std::max(1, static_cast<int>(std::lround(2 * scale)));
    if (o.kind != MapViewKind::kPerspective) cv::putText(img, "top view", {12, static_cast<int>(30 * scale)}, cv::FONT_HERSHEY_SIMPLEX, scale, ink, th, cv::LINE_AA);
    if (o.kind != MapViewKind::kTop) cv::putText(img, "perspective", {(both ? half : 0) + 12, static_cast<int>(30 * scale)}, cv::FONT_HERSHEY_SIMPLEX, scale, ink, th, cv::LINE_AA);
    std::string legend = "points by wall (grey: none), markers black, rooms orange, trajectory blue";
    if (!v.ground_truth.empty()) legend += ", ground truth dark grey";
    if (!v.reference_cloud.empty()) legend += ", reference cloud light grey";
    cv::putText(img, legend, {12, o.height - static_cast<int>(14 * scale)}, cv::FONT_HERSHEY_SIMPLEX, 0.7 * scale, ink,
                std::max(1, th - 1), cv::LINE_AA);
    if (both) cv::line(img, {half, 0}, {half, o.height - 1}, cv::Scalar(200, 200, 200), 1);
  }
  return out;
}

void WriteMapRenderPng(const MapRender& render, const std::string& path) {
  cv::Mat rgb(render.height, render.width, CV_8UC3, const_cast<unsigned char*>(render.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", bgr, png)) throw InputError(path, 0, "cannot encode the PNG");
  WriteFileAtomic(path, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

}  // namespace mhslam::eval
