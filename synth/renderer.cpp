#include "synth/renderer.h"

#include <embree3/rtcore.h>
#include <emmintrin.h>
#include <pmmintrin.h>
#include <xmmintrin.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <cmath>
#include <thread>

#include <opencv2/calib3d.hpp>

#include "core/aruco_dictionary.h"
#include "core/error.h"
#include "synth/random.h"
#include "synth/texture.h"

namespace mhslam::synth {
namespace {

using Clock = std::chrono::steady_clock;

// Whether the CPU runs Embree's AVX2 kernels: they need FMA3 and BMI1/2 beside AVX2 (and
// LZCNT, which every CPU with BMI2 has).
bool HasAvx2() {
  static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
                           __builtin_cpu_supports("bmi") && __builtin_cpu_supports("bmi2");
  return avx2;
}

double Seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

struct Surface {
  int texture = 0;
  int space = -1;               // lights of this space shade it (-1: all)
  Eigen::Vector3f origin, u_axis, v_axis, normal;  // world; texture (0,0) at origin
  float metres_per_tile_u = 1.0f, metres_per_tile_v = 1.0f;
  float tiles_per_metre_u = 1.0f, tiles_per_metre_v = 1.0f;  // reciprocals (set by Build)
  float texels_per_metre = 1.0f;                              // base-level texels a metre
};

// Lights as the shading reads them: single precision, converted once, in structure-of-
// arrays blocks of four (the last block padded with lights that add nothing).
struct ShadingLights {
  std::vector<float> x, y, z, intensity;
  int count = 0;
  ShadingLights() = default;
  explicit ShadingLights(const std::vector<Light>& lights) : count(static_cast<int>(lights.size())) {
    const size_t padded = (lights.size() + 3) / 4 * 4;
    x.assign(padded, 0.0f);
    y.assign(padded, 0.0f);
    z.assign(padded, 1e3f);  // far above: a finite, ignored contribution
    intensity.assign(padded, 0.0f);
    for (size_t i = 0; i < lights.size(); ++i) {
      const Eigen::Vector3f q = lights[i].position.cast<float>();
      x[i] = q.x();
      y[i] = q.y();
      z[i] = q.z();
      intensity[i] = static_cast<float>(lights[i].intensity);
    }
  }
};

struct PoseSample {
  Eigen::Matrix3f R;  // R_w_c
  Eigen::Vector3f p;  // p_w_c
};

// One image row's samples, k = x * spp + s, as the ray generation reads them.
struct RowSamples {
  std::vector<float> pixel_x, cell_x, cell_y, sample;  // the same every row: x - 0.5, the stratum, s
  std::vector<float> jitter_x, jitter_y, jitter_t;     // the row's uniforms in [0, 1)
};

}  // namespace

struct Renderer::Impl {
  const Scene& scene;
  RTCDevice device = nullptr;
  RTCScene rtc_scene = nullptr;
  std::vector<Surface> surfaces;  // by Embree primID
  std::vector<Texture> textures;
  std::vector<ShadingLights> lights_by_space;
  ShadingLights global_lights;
  // normalised undistorted coordinates at pixel corners (W+1) x (H+1), or empty
  std::vector<Eigen::Vector2f> undistort_grid;
  float cx = 0, cy = 0, inv_fx = 1, inv_fy = 1;  // pinhole, for the undistorted case

  explicit Impl(const Scene& s) : scene(s) {}
  ~Impl() {
    if (rtc_scene) rtcReleaseScene(rtc_scene);
    if (device) rtcReleaseDevice(device);
  }

  void AddQuad(std::vector<Eigen::Vector3f>* vertices, const std::array<Eigen::Vector3d, 4>& c, const Surface& s) {
    for (const auto& p : c) vertices->push_back(p.cast<float>());
    surfaces.push_back(s);
  }

  void Build(const SceneGeometry& g) {
    device = rtcNewDevice(HasAvx2() ? "threads=1,isa=avx2" : "threads=1,max_isa=avx");  // TraceIsa()
    if (!device) throw std::runtime_error("Embree: rtcNewDevice failed");
    rtc_scene = rtcNewScene(device);
    rtcSetSceneBuildQuality(rtc_scene, RTC_BUILD_QUALITY_HIGH);

    std::map<std::string, int> material_texture;
    auto texture_of = [&](const std::string& name) {
      auto it = material_texture.find(name);
      if (it != material_texture.end()) return it->second;
      const Material* m = scene.FindMaterial(name);
      MHSLAM_CHECK(m != nullptr, "material " << name);
      textures.push_back(MakeMaterialTexture(*m));
      material_texture[name] = static_cast<int>(textures.size()) - 1;
      return static_cast<int>(textures.size()) - 1;
    };
    auto space_index = [&](const std::string& id) {
      for (size_t i = 0; i < scene.spaces.size(); ++i) {
        if (scene.spaces[i].id == id) return static_cast<int>(i);
      }
      return -1;
    };

    std::vector<Eigen::Vector3f> vertices;
    for (const WallGeometry& w : g.walls) {
      const Material* m = scene.FindMaterial(*w.material);
      Surface s;
      s.texture = texture_of(*w.material);
      s.space = space_index(w.space);
      s.origin = w.Point(0.0, w.height).cast<float>();
      s.u_axis = w.axis.cast<float>();
      s.v_axis = -Eigen::Vector3f::UnitZ();
      s.normal = w.normal.cast<float>();
      s.metres_per_tile_u = s.metres_per_tile_v = static_cast<float>(m->tile_m);
      for (const Eigen::Vector4d& r : w.SolidRects()) {
        AddQuad(&vertices, {w.Point(r[0], r[2]), w.Point(r[1], r[2]), w.Point(r[1], r[3]), w.Point(r[0], r[3])}, s);
      }
    }
    for (size_t i = 0; i < scene.spaces.size(); ++i) {
      const Space& sp = scene.spaces[i];
      const Eigen::Vector3d a(sp.min.x(), sp.min.y(), 0), b(sp.max.x(), sp.min.y(), 0), c(sp.max.x(), sp.max.y(), 0),
          d(sp.min.x(), sp.max.y(), 0);
      const Eigen::Vector3d up(0, 0, sp.height);
      Surface floor;
      floor.texture = texture_of(sp.materials.floor);
      floor.space = static_cast<int>(i);
      floor.origin = Eigen::Vector3f::Zero();
      floor.u_axis = Eigen::Vector3f::UnitX();
      floor.v_axis = Eigen::Vector3f::UnitY();
      floor.normal = Eigen::Vector3f::UnitZ();
      floor.metres_per_tile_u = floor.metres_per_tile_v = static_cast<float>(scene.FindMaterial(sp.materials.floor)->tile_m);
      AddQuad(&vertices, {a, b, c, d}, floor);
      Surface ceiling = floor;
      ceiling.texture = texture_of(sp.materials.ceiling);
      ceiling.normal = -Eigen::Vector3f::UnitZ();
      ceiling.metres_per_tile_u = ceiling.metres_per_tile_v =
          static_cast<float>(scene.FindMaterial(sp.materials.ceiling)->tile_m);
      AddQuad(&vertices, {a + up, b + up, c + up, d + up}, ceiling);
      // ceiling fixtures on a grid
      std::vector<Light> fixtures;
      const double spacing = scene.lighting.fixture_spacing;
      if (spacing > 0.0) {
        const int nx = std::max(1, static_cast<int>(std::round((sp.max.x() - sp.min.x()) / spacing)));
        const int ny = std::max(1, static_cast<int>(std::round((sp.max.y() - sp.min.y()) / spacing)));
        for (int ix = 0; ix < nx; ++ix) {
          for (int iy = 0; iy < ny; ++iy) {
            Light l;
            l.position = Eigen::Vector3d(sp.min.x() + (ix + 0.5) * (sp.max.x() - sp.min.x()) / nx,
                                         sp.min.y() + (iy + 0.5) * (sp.max.y() - sp.min.y()) / ny, sp.height - 0.05);
            l.intensity = scene.lighting.fixture_intensity;
            fixtures.push_back(l);
          }
        }
      }
      lights_by_space.emplace_back(fixtures);
    }
    global_lights = ShadingLights(scene.lighting.lights);
    const auto dict = FindArucoDictionary(scene.marker_options.dictionary);
    for (const MarkerGeometry& mg : g.markers) {
      const double half = 0.5 * mg.size * (dict->cells() + 2.0 * scene.marker_options.margin_cells) / dict->cells();
      const Eigen::Vector3d tl(-half, half, 0), tr(half, half, 0), br(half, -half, 0), bl(-half, -half, 0);
      Surface s;
      textures.push_back(MakeMarkerTexture(scene.marker_options.dictionary, mg.id, scene.marker_options.margin_cells));
      s.texture = static_cast<int>(textures.size()) - 1;
      const WallGeometry* w = g.FindWall(mg.wall);
      s.space = w ? space_index(w->space) : -1;
      s.origin = (mg.T_w_m * tl).cast<float>();
      s.u_axis = mg.T_w_m.linear().col(0).cast<float>();
      s.v_axis = -mg.T_w_m.linear().col(1).cast<float>();
      s.normal = mg.T_w_m.linear().col(2).cast<float>();
      s.metres_per_tile_u = s.metres_per_tile_v = static_cast<float>(2.0 * half);
      AddQuad(&vertices, {mg.T_w_m * tl, mg.T_w_m * tr, mg.T_w_m * br, mg.T_w_m * bl}, s);
    }

    for (Surface& sf : surfaces) {
      sf.tiles_per_metre_u = 1.0f / sf.metres_per_tile_u;
      sf.tiles_per_metre_v = 1.0f / sf.metres_per_tile_v;
      sf.texels_per_metre = static_cast<float>(textures[sf.texture].width()) / sf.metres_per_tile_u;
    }
    RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_QUAD);
    auto* vb = static_cast<float*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), vertices.size()));
    for (size_t i = 0; i < vertices.size(); ++i) {
      vb[3 * i] = vertices[i].x();
      vb[3 * i + 1] = vertices[i].y();
      vb[3 * i + 2] = vertices[i].z();
    }
    auto* ib = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT4, 4 * sizeof(unsigned), surfaces.size()));
    for (size_t i = 0; i < 4 * surfaces.size(); ++i) ib[i] = static_cast<unsigned>(i);
    rtcCommitGeometry(geom);
    rtcAttachGeometry(rtc_scene, geom);
    rtcReleaseGeometry(geom);
    rtcCommitScene(rtc_scene);

    const CameraCalibration& k = scene.camera.calibration;
    cx = static_cast<float>(k.cx);
    cy = static_cast<float>(k.cy);
    inv_fx = static_cast<float>(1.0 / k.fx);
    inv_fy = static_cast<float>(1.0 / k.fy);
    if (k.HasDistortion()) {
      const int W = k.image_width, H = k.image_height;
      std::vector<cv::Point2f> pts;
      pts.reserve(static_cast<size_t>(W + 1) * (H + 1));
      for (int y = 0; y <= H; ++y) {
        for (int x = 0; x <= W; ++x) pts.emplace_back(x - 0.5f, y - 0.5f);
      }
      const cv::Matx33d K(k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
      const cv::Vec<double, 5> D(k.distortion[0], k.distortion[1], k.distortion[2], k.distortion[3], k.distortion[4]);
      std::vector<cv::Point2f> und;
      cv::undistortPoints(pts, und, K, D, cv::noArray(), cv::noArray(),
                          cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 50, 1e-10));
      undistort_grid.reserve(und.size());
      for (const auto& p : und) undistort_grid.emplace_back(p.x, p.y);
    }
  }

  // Normalised image coordinates (undistorted) of image point (x, y), pixels.
  Eigen::Vector2f Normalised(float x, float y) const {
    const CameraCalibration& k = scene.camera.calibration;
    if (undistort_grid.empty()) return {(x - cx) * inv_fx, (y - cy) * inv_fy};
    const int W = k.image_width;
    const float gx = std::clamp(x + 0.5f, 0.0f, static_cast<float>(W) - 1e-3f);
    const float gy = std::clamp(y + 0.5f, 0.0f, static_cast<float>(k.image_height) - 1e-3f);
    const int x0 = static_cast<int>(gx), y0 = static_cast<int>(gy);
    const float fx = gx - x0, fy = gy - y0;
    auto at = [&](int xi, int yi) { return undistort_grid[static_cast<size_t>(yi) * (W + 1) + xi]; };
    return (1 - fy) * ((1 - fx) * at(x0, y0) + fx * at(x0 + 1, y0)) + fy * ((1 - fx) * at(x0, y0 + 1) + fx * at(x0 + 1, y0 + 1));
  }

  // Albedo at the hit of the ray org + t dir on primitive `prim`, mip level from the
  // sample footprint (pixel_angle radians a sample).
  Eigen::Vector3f Albedo(const Eigen::Vector3f& p, const Eigen::Vector3f& dir, float t, unsigned prim,
                         float pixel_angle) const {
    const Surface& s = surfaces[prim];
    const Eigen::Vector3f rel = p - s.origin;
    const float u = rel.dot(s.u_axis) * s.tiles_per_metre_u, v = rel.dot(s.v_axis) * s.tiles_per_metre_v;
    const float cos_view = std::max(0.2f, std::abs(s.normal.dot(dir)));
    // the mip level follows the geometric mean of the footprint axes (the long axis
    // grows with 1 / cos): isotropic filtering by the long axis over-blurs grazing edges
    const float footprint_m = t * pixel_angle / std::sqrt(cos_view);
    return textures[s.texture].Sample(u, v, footprint_m * s.texels_per_metre);
  }

  // Irradiance (relative units) at point p of primitive `prim`: ambient plus the
  // fixtures of its space (they shine downwards) and the global lights; no shadows.
  // Four lights at a time, each by the operations (and in the order) of
  //   d = light - p;  dist2 = |d|^2;  dn = d / sqrt(dist2);  cos_s = n . dn;
  //   if (cos_s > 0) irradiance += I * cos_s * (0.3 + 0.7 * max(0, -dn.z)) / (dist2 + 0.25)
  // with Eigen's sums of three (a0 + (a1 + a2)) and the lights added one by one in
  // order, so the sum is the scalar loop's to the bit.
  float Irradiance(const Eigen::Vector3f& p, unsigned prim) const {
    const Surface& s = surfaces[prim];
    float irradiance = static_cast<float>(scene.lighting.ambient);
    const __m128 px = _mm_set1_ps(p.x()), py = _mm_set1_ps(p.y()), pz = _mm_set1_ps(p.z());
    const __m128 nx = _mm_set1_ps(s.normal.x()), ny = _mm_set1_ps(s.normal.y()), nz = _mm_set1_ps(s.normal.z());
    const __m128 zero = _mm_setzero_ps();
    auto add = [&](const ShadingLights& L) {
      for (int i = 0; i < L.count; i += 4) {
        const __m128 dx = _mm_sub_ps(_mm_loadu_ps(&L.x[static_cast<size_t>(i)]), px);
        const __m128 dy = _mm_sub_ps(_mm_loadu_ps(&L.y[static_cast<size_t>(i)]), py);
        const __m128 dz = _mm_sub_ps(_mm_loadu_ps(&L.z[static_cast<size_t>(i)]), pz);
        const __m128 dist2 = _mm_add_ps(_mm_mul_ps(dx, dx), _mm_add_ps(_mm_mul_ps(dy, dy), _mm_mul_ps(dz, dz)));
        const __m128 r = _mm_sqrt_ps(dist2);
        const __m128 ux = _mm_div_ps(dx, r), uy = _mm_div_ps(dy, r), uz = _mm_div_ps(dz, r);
        const __m128 cos_s = _mm_add_ps(_mm_mul_ps(nx, ux), _mm_add_ps(_mm_mul_ps(ny, uy), _mm_mul_ps(nz, uz)));
        const __m128 cos_f = _mm_max_ps(zero, _mm_sub_ps(zero, uz));
        const __m128 c = _mm_div_ps(
            _mm_mul_ps(_mm_mul_ps(_mm_loadu_ps(&L.intensity[static_cast<size_t>(i)]), cos_s),
                       _mm_add_ps(_mm_set1_ps(0.3f), _mm_mul_ps(_mm_set1_ps(0.7f), cos_f))),
            _mm_add_ps(dist2, _mm_set1_ps(0.25f)));
        alignas(16) float lit[4], cs[4];
        _mm_store_ps(lit, c);
        _mm_store_ps(cs, cos_s);
        const int lanes = std::min(4, L.count - i);
        for (int k = 0; k < lanes; ++k) {
          if (cs[k] > 0.0f) irradiance += lit[k];
        }
      }
    };
    if (s.space >= 0) add(lights_by_space[static_cast<size_t>(s.space)]);
    add(global_lights);
    return irradiance;
  }
};

const char* TraceIsa() { return HasAvx2() ? "avx2" : "sse-avx"; }

Renderer::Renderer(const Scene& scene, const SceneGeometry& geometry) : impl_(std::make_unique<Impl>(scene)) {
  impl_->Build(geometry);
}

Renderer::~Renderer() = default;

std::optional<double> Renderer::Cast(const Eigen::Vector3d& origin_w, const Eigen::Vector3d& direction_w,
                                     double max_range) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh{};
  const Eigen::Vector3d d = direction_w.normalized();
  rh.ray.org_x = static_cast<float>(origin_w.x());
  rh.ray.org_y = static_cast<float>(origin_w.y());
  rh.ray.org_z = static_cast<float>(origin_w.z());
  rh.ray.dir_x = static_cast<float>(d.x());
  rh.ray.dir_y = static_cast<float>(d.y());
  rh.ray.dir_z = static_cast<float>(d.z());
  rh.ray.tnear = 0.0f;
  rh.ray.tfar = static_cast<float>(max_range);
  rh.ray.mask = 0xffffffffu;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->rtc_scene, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
  return static_cast<double>(rh.ray.tfar);
}

cv::Mat Renderer::RenderFrame(const Motion& motion, double t, uint64_t frame_index, FrameTimings* timings) const {
  const Impl& im = *impl_;
  const Scene& scene = im.scene;
  const CameraCalibration& k = scene.camera.calibration;
  const int W = k.image_width, H = k.image_height;
  const SensorOptions& sensor = scene.sensor;
  const double line_s = sensor.rolling_shutter && H > 1 ? scene.camera.readout_s / (H - 1) : 0.0;
  const double exposure = sensor.motion_blur ? scene.camera.exposure_s : 0.0;
  const int spp = scene.render.spp;
  const int grid = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(spp))));

  // Poses over the frame's whole exposure window, interpolated per sample.
  const double t_begin = t - 0.5 * (H - 1) * line_s - 0.5 * exposure;
  const double t_end = t + 0.5 * (H - 1) * line_s + 0.5 * exposure;
  // 1024 poses span the window (28 ms at the defaults: 27 us apart, 0.03 mm at 1 m/s);
  // a sample takes the nearest.
  const int n_poses = t_end > t_begin ? 1024 : 1;
  std::vector<PoseSample> poses(n_poses);
  for (int i = 0; i < n_poses; ++i) {
    const double ti = n_poses == 1 ? t : t_begin + (t_end - t_begin) * i / (n_poses - 1);
    const Pose3 T = motion.T_w_c(ti);
    poses[i] = {T.linear().cast<float>(), T.translation().cast<float>()};
  }

  const float pixel_angle = 1.0f / static_cast<float>(std::sqrt(k.fx * k.fy) * grid);
  cv::Mat out(H, W, sensor.grey ? CV_8UC1 : CV_8UC3);
  const double exposure_scale = scene.camera.exposure_s / 0.008;
  const float inv_gamma = 1.0f / static_cast<float>(sensor.gamma);
  const double r_max2 = std::max({k.cx * k.cx + k.cy * k.cy, (W - k.cx) * (W - k.cx) + k.cy * k.cy,
                                  k.cx * k.cx + (H - k.cy) * (H - k.cy), (W - k.cx) * (W - k.cx) + (H - k.cy) * (H - k.cy)});

  const int threads = scene.render.threads > 0 ? scene.render.threads
                                               : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::vector<FrameTimings> per_thread(threads);
  const auto wall_start = Clock::now();
  // Sensor model tables: the tone curve on 2^14 signal levels, and standard normal
  // numbers drawn by hashed index (one hash a pixel feeds its three channels).
  constexpr int kToneLevels = 1 << 14;
  std::vector<uint8_t> tone(kToneLevels + 1);
  for (int i = 0; i <= kToneLevels; ++i) {
    const float v = static_cast<float>(i) / kToneLevels;
    tone[i] = static_cast<uint8_t>(std::lround(255.0f * (sensor.enabled ? std::pow(v, inv_gamma) : v)));
  }
  static const std::vector<float> normal_table = [] {
    std::vector<float> table(1 << 16);
    HashRng rng(12345, 0, 0, 0);
    for (float& v : table) v = static_cast<float>(rng.Gaussian());
    return table;
  }();
  const float full_well = static_cast<float>(sensor.full_well_e);
  const float read_var = static_cast<float>(sensor.read_noise_e * sensor.read_noise_e);
  const float signal_scale = static_cast<float>(sensor.gain * exposure_scale) * 0.5f;  // half the well at unit radiance

  const uint64_t jitter_base = Mix(Mix(scene.render.seed ^ 0x7a11e5ULL) ^ frame_index);
  const uint64_t noise_base = Mix(Mix(scene.render.seed ^ 0x5e5503ULL) ^ frame_index);
  const float inv_grid = 1.0f / static_cast<float>(grid);
  // Four samples of row y, i0 .. i0 + 3, into lanes l0 .. l0 + 3 of packet P, by the
  // operations (in the order) of the scalar
  //   px = (x - 0.5f) + (sx + jx) / grid;  py = (y - 0.5f) + (sy + jy) / grid
  //   ts = t + (py - (H - 1) / 2) line_s + ((s + jt) / spp - 0.5) exposure      (double)
  //   R, p = poses[int(clamp((ts - t_begin) / (t_end - t_begin), 0, 1) (n_poses - 1) + 0.5)]
  //   d = R (nx, ny, 1), d /= |d|   (sums of three as Eigen's: a0 + (a1 + a2))
  // so each ray is the scalar code's to the bit; a sample takes the pose nearest its time.
  const double half_rows = 0.5 * (H - 1);
  auto generate = [&](int y, const RowSamples& row, size_t i0, RTCRayHit16* P, int l0) {
    const __m128 g = _mm_set1_ps(inv_grid);
    const __m128 px = _mm_add_ps(_mm_loadu_ps(&row.pixel_x[i0]),
                                 _mm_mul_ps(_mm_add_ps(_mm_loadu_ps(&row.cell_x[i0]), _mm_loadu_ps(&row.jitter_x[i0])), g));
    const __m128 py = _mm_add_ps(_mm_set1_ps(static_cast<float>(y) - 0.5f),
                                 _mm_mul_ps(_mm_add_ps(_mm_loadu_ps(&row.cell_y[i0]), _mm_loadu_ps(&row.jitter_y[i0])), g));
    alignas(16) int index[4] = {0, 0, 0, 0};
    if (n_poses > 1) {
      const __m128 in_exposure =
          _mm_div_ps(_mm_add_ps(_mm_loadu_ps(&row.sample[i0]), _mm_loadu_ps(&row.jitter_t[i0])), _mm_set1_ps(static_cast<float>(spp)));
      for (int half = 0; half < 2; ++half) {  // two lanes a time in double
        const __m128d pyd = _mm_cvtps_pd(half == 0 ? py : _mm_movehl_ps(py, py));
        __m128d ts = _mm_add_pd(_mm_set1_pd(t), _mm_mul_pd(_mm_sub_pd(pyd, _mm_set1_pd(half_rows)), _mm_set1_pd(line_s)));
        if (exposure > 0) {
          const __m128d e = _mm_cvtps_pd(half == 0 ? in_exposure : _mm_movehl_ps(in_exposure, in_exposure));
          ts = _mm_add_pd(ts, _mm_mul_pd(_mm_sub_pd(e, _mm_set1_pd(0.5)), _mm_set1_pd(exposure)));
        }
        __m128d f = _mm_div_pd(_mm_sub_pd(ts, _mm_set1_pd(t_begin)), _mm_set1_pd(t_end - t_begin));
        f = _mm_min_pd(_mm_max_pd(f, _mm_setzero_pd()), _mm_set1_pd(1.0));
        const __m128i i = _mm_cvttpd_epi32(_mm_add_pd(_mm_mul_pd(f, _mm_set1_pd(n_poses - 1)), _mm_set1_pd(0.5)));
        index[2 * half] = _mm_cvtsi128_si32(i);
        index[2 * half + 1] = _mm_cvtsi128_si32(_mm_shuffle_epi32(i, 1));
      }
    }
    __m128 nx, ny;
    if (im.undistort_grid.empty()) {
      nx = _mm_mul_ps(_mm_sub_ps(px, _mm_set1_ps(im.cx)), _mm_set1_ps(im.inv_fx));
      ny = _mm_mul_ps(_mm_sub_ps(py, _mm_set1_ps(im.cy)), _mm_set1_ps(im.inv_fy));
    } else {
      alignas(16) float xs[4], ys[4], nxs[4], nys[4];
      _mm_store_ps(xs, px);
      _mm_store_ps(ys, py);
      for (int l = 0; l < 4; ++l) {
        const Eigen::Vector2f n = im.Normalised(xs[l], ys[l]);
        nxs[l] = n.x();
        nys[l] = n.y();
      }
      nx = _mm_load_ps(nxs);
      ny = _mm_load_ps(nys);
    }
    const PoseSample &q0 = poses[index[0]], &q1 = poses[index[1]], &q2 = poses[index[2]], &q3 = poses[index[3]];
    __m128 d[3];
    for (int r = 0; r < 3; ++r) {
      const __m128 a0 = _mm_setr_ps(q0.R(r, 0), q1.R(r, 0), q2.R(r, 0), q3.R(r, 0));
      const __m128 a1 = _mm_setr_ps(q0.R(r, 1), q1.R(r, 1), q2.R(r, 1), q3.R(r, 1));
      const __m128 a2 = _mm_setr_ps(q0.R(r, 2), q1.R(r, 2), q2.R(r, 2), q3.R(r, 2));
      d[r] = _mm_add_ps(_mm_mul_ps(a0, nx), _mm_add_ps(_mm_mul_ps(a1, ny), a2));
    }
    const __m128 norm2 = _mm_add_ps(_mm_mul_ps(d[0], d[0]), _mm_add_ps(_mm_mul_ps(d[1], d[1]), _mm_mul_ps(d[2], d[2])));
    const __m128 inv_norm = _mm_div_ps(_mm_set1_ps(1.0f), _mm_sqrt_ps(norm2));
    _mm_storeu_ps(&P->ray.dir_x[l0], _mm_mul_ps(d[0], inv_norm));
    _mm_storeu_ps(&P->ray.dir_y[l0], _mm_mul_ps(d[1], inv_norm));
    _mm_storeu_ps(&P->ray.dir_z[l0], _mm_mul_ps(d[2], inv_norm));
    _mm_storeu_ps(&P->ray.org_x[l0], _mm_setr_ps(q0.p.x(), q1.p.x(), q2.p.x(), q3.p.x()));
    _mm_storeu_ps(&P->ray.org_y[l0], _mm_setr_ps(q0.p.y(), q1.p.y(), q2.p.y(), q3.p.y()));
    _mm_storeu_ps(&P->ray.org_z[l0], _mm_setr_ps(q0.p.z(), q1.p.z(), q2.p.z(), q3.p.z()));
    _mm_storeu_ps(&P->ray.tfar[l0], _mm_set1_ps(1e4f));  // Embree writes the hit's distance here, and the hit
    const __m128i invalid = _mm_set1_epi32(static_cast<int>(RTC_INVALID_GEOMETRY_ID));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(&P->hit.geomID[l0]), invalid);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(&P->hit.instID[0][l0]), invalid);
  };
  auto work = [&](int tid) {
    _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
    _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    // a row's samples in 16-wide packets: sample k = x * spp + s is lane k % 16 of packet k / 16
    const size_t n_samples = static_cast<size_t>(W) * spp;
    std::vector<RTCRayHit16> packets((n_samples + 15) / 16);
    for (RTCRayHit16& P : packets) {  // what Embree only reads, set once
      for (int l = 0; l < 16; ++l) {
        P.ray.tnear[l] = 0.0f;
        P.ray.time[l] = 0.0f;
        P.ray.mask[l] = 0xffffffffu;
        P.ray.id[l] = 0;
        P.ray.flags[l] = 0;
      }
    }
    // Per flattened sample k = x * spp + s of a row, padded to a multiple of four (the
    // padding lanes are traced by no one): what does not change from row to row, and
    // the row's jitter.
    const size_t n_lanes = (n_samples + 3) / 4 * 4;
    RowSamples row;
    for (std::vector<float>* v : {&row.pixel_x, &row.cell_x, &row.cell_y, &row.sample, &row.jitter_x, &row.jitter_y,
                                  &row.jitter_t}) {
      v->assign(n_lanes, 0.0f);
    }
    for (size_t i = 0; i < n_lanes; ++i) {
      const size_t sample = std::min(i, n_samples - 1);
      const int x = static_cast<int>(sample / spp), s = static_cast<int>(sample % spp);
      row.pixel_x[i] = x - 0.5f;
      row.cell_x[i] = static_cast<float>(s % grid);
      row.cell_y[i] = static_cast<float>(s / grid);
      row.sample[i] = static_cast<float>(s);
    }
    std::vector<Eigen::Vector3f> radiance(W);
    std::vector<float> vignette(W, 1.0f);
    alignas(64) int valid[16];
    FrameTimings& tm = per_thread[tid];
    for (int y = tid; y < H; y += threads) {
      const auto t0 = Clock::now();
      for (int x = 0; x < W; ++x) {
        uint64_t pixel_hash = Mix(jitter_base ^ (static_cast<uint64_t>(y) * W + x));
        for (int s = 0; s < spp; ++s) {
          // one hash a sample: three 21-bit uniforms (x, y jitter and time)
          const uint64_t h = pixel_hash = Mix(pixel_hash);
          constexpr float k21 = 1.0f / 2097152.0f;
          const size_t i = static_cast<size_t>(x) * spp + s;
          row.jitter_x[i] = static_cast<float>(h & 0x1fffff) * k21;
          row.jitter_y[i] = static_cast<float>((h >> 21) & 0x1fffff) * k21;
          row.jitter_t[i] = static_cast<float>((h >> 42) & 0x1fffff) * k21;
        }
      }
      for (size_t i = 0; i < n_lanes; i += 4) generate(y, row, i, &packets[i / 16], static_cast<int>(i % 16));
      for (size_t p = 0; p < packets.size(); ++p) {
        const size_t lanes = std::min<size_t>(16, n_samples - 16 * p);
        for (int l = 0; l < 16; ++l) valid[l] = static_cast<size_t>(l) < lanes ? -1 : 0;
        rtcIntersect16(valid, im.rtc_scene, &ctx, &packets[p]);
      }
      const auto t1 = Clock::now();
      for (int x = 0; x < W; ++x) {
        Eigen::Vector3f sum = Eigen::Vector3f::Zero();
        unsigned lit_prim = RTC_INVALID_GEOMETRY_ID;
        float lit = 0.0f;
        for (int s = 0; s < spp; ++s) {
          const size_t idx = static_cast<size_t>(x) * spp + s;
          const RTCRayHit16& P = packets[idx / 16];
          const int l = static_cast<int>(idx % 16);
          if (P.hit.geomID[l] == RTC_INVALID_GEOMETRY_ID) continue;
          const unsigned prim = P.hit.primID[l];
          const Eigen::Vector3f dir(P.ray.dir_x[l], P.ray.dir_y[l], P.ray.dir_z[l]);
          const Eigen::Vector3f hit = Eigen::Vector3f(P.ray.org_x[l], P.ray.org_y[l], P.ray.org_z[l]) + P.ray.tfar[l] * dir;
          // lighting varies over metres, not within a pixel: once a pixel and surface
          if (prim != lit_prim) {
            lit_prim = prim;
            lit = im.Irradiance(hit, prim);
          }
          sum += lit * im.Albedo(hit, dir, P.ray.tfar[l], prim, pixel_angle);
        }
        radiance[x] = sum / static_cast<float>(spp);
      }
      const auto t2 = Clock::now();
      if (sensor.enabled) {
        const double dy = y - k.cy;
        for (int x = 0; x < W; ++x) {
          const double dx = x - k.cx;
          vignette[x] = static_cast<float>(1.0 - sensor.vignetting * (dx * dx + dy * dy) / r_max2);
        }
      }
      for (int x = 0; x < W; ++x) {
        const Eigen::Vector3f L = radiance[x] * (signal_scale * vignette[x]);
        uint64_t bits = Mix(noise_base ^ (static_cast<uint64_t>(y) * W + x));
        // electrons -> shot noise (variance = signal) + read noise, one normal draw each channel
        auto encode = [&](float radiance_channel) {
          float e = radiance_channel * full_well;
          if (sensor.enabled) {
            e += std::sqrt(std::max(e, 0.0f) + read_var) * normal_table[bits & 0xffff];
            bits >>= 16;
          }
          const float v = std::clamp(e / full_well, 0.0f, 1.0f);
          return tone[static_cast<int>(v * kToneLevels + 0.5f)];
        };
        if (sensor.grey) {
          out.at<uint8_t>(y, x) = encode(0.299f * L.x() + 0.587f * L.y() + 0.114f * L.z());
        } else {
          cv::Vec3b& px = out.at<cv::Vec3b>(y, x);  // BGR
          px[2] = encode(L.x());
          px[1] = encode(L.y());
          px[0] = encode(L.z());
        }
      }
      const auto t3 = Clock::now();
      tm.trace_s += Seconds(t0, t1);
      tm.shade_s += Seconds(t1, t2);
      tm.sensor_s += Seconds(t2, t3);
      tm.rays += n_samples;
    }
  };
  if (threads == 1) {
    work(0);
  } else {
    std::vector<std::thread> pool;
    for (int i = 0; i < threads; ++i) pool.emplace_back(work, i);
    for (auto& th : pool) th.join();
  }
  if (timings) {
    *timings = FrameTimings();
    for (const FrameTimings& f : per_thread) {
      timings->trace_s += f.trace_s;
      timings->shade_s += f.shade_s;
      timings->sensor_s += f.sensor_s;
      timings->rays += f.rays;
    }
    timings->wall_s = Seconds(wall_start, Clock::now());
  }
  return out;
}

}  // namespace mhslam::synth
