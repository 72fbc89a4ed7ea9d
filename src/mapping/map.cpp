#include "stereoplanes/mapping/map.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <set>
#include <utility>

#include <Eigen/Dense>

#include "stereoplanes/core/error.h"

namespace stereoplanes::mapping {
namespace {

// An orthonormal basis (u, v) of a plane, and the 2D coordinates of points on it.
struct Basis {
  Eigen::Vector3d origin, u, v;
  explicit Basis(const Plane& p) {
    origin = -p.offset_m * p.normal;
    const Eigen::Vector3d a =
        std::abs(p.normal.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    u = p.normal.cross(a).normalized();
    v = p.normal.cross(u);
  }
  Eigen::Vector2d To(const Eigen::Vector3d& x) const {
    return {(x - origin).dot(u), (x - origin).dot(v)};
  }
  Eigen::Vector3d From(const Eigen::Vector2d& q) const { return origin + q.x() * u + q.y() * v; }
};

double Cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
}

// Andrew's monotone chain, counter-clockwise, no repeated points.
std::vector<Eigen::Vector2d> Hull(std::vector<Eigen::Vector2d> p) {
  std::sort(p.begin(), p.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  if (p.size() < 3) return p;
  std::vector<Eigen::Vector2d> h(2 * p.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && Cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && Cross(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
  return h;
}

double Area(const std::vector<Eigen::Vector2d>& h) {
  double a = 0;
  for (std::size_t i = 0; i < h.size(); ++i) {
    const auto& p = h[i];
    const auto& q = h[(i + 1) % h.size()];
    a += p.x() * q.y() - q.x() * p.y();
  }
  return 0.5 * std::abs(a);
}

bool Inside(const std::vector<Eigen::Vector2d>& h, const Eigen::Vector2d& p) {
  if (h.size() < 3) return false;
  for (std::size_t i = 0; i < h.size(); ++i) {
    if (Cross(h[i], h[(i + 1) % h.size()], p) < 0) return false;
  }
  return true;
}

double SegmentDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                       const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double t =
      ab.squaredNorm() > 0 ? std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

// Gap between two convex polygons: 0 when they overlap.
double Gap(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b) {
  for (const auto& p : a) {
    if (Inside(b, p)) return 0;
  }
  for (const auto& p : b) {
    if (Inside(a, p)) return 0;
  }
  double best = std::numeric_limits<double>::infinity();
  for (const auto& p : a) {
    for (std::size_t i = 0; i < b.size(); ++i) {
      best = std::min(best, SegmentDistance(p, b[i], b[(i + 1) % b.size()]));
    }
  }
  for (const auto& p : b) {
    for (std::size_t i = 0; i < a.size(); ++i) {
      best = std::min(best, SegmentDistance(p, a[i], a[(i + 1) % a.size()]));
    }
  }
  return best;
}

// The boundary of a frame's plane in the world, on the plane.
// Boundary pixels near the horizon of a receding plane meet it very far away: points more than
// four times the patch centroid's distance from the camera are left out of the extent.
std::vector<Eigen::Vector3d> BoundaryInWorld(const ScenePlane& p, const Pose& world_from_cam) {
  std::vector<Eigen::Vector3d> out;
  const double reach = 4 * std::max(p.centroid_in_cam.norm(), 0.1);
  for (const auto& x : p.boundary_in_cam) {
    if (x.norm() <= reach) out.push_back(world_from_cam * x);
  }
  if (out.empty()) out.push_back(world_from_cam * p.centroid_in_cam);
  return out;
}

void SetHull(MapPlane& m, const std::vector<Eigen::Vector3d>& points) {
  const Basis basis(m.plane_in_world);
  std::vector<Eigen::Vector2d> q;
  for (const auto& x : points) q.push_back(basis.To(x));
  const std::vector<Eigen::Vector2d> h = Hull(q);
  m.hull_in_world.clear();
  for (const auto& p : h) m.hull_in_world.push_back(basis.From(p));
  m.area_m2 = Area(h);
}

// How well a plane w through `centroid`, of `weight` pixels and seen nearest from `nearest_m`,
// with extent points `points` fits map plane m: the sum of its angle, distance and extent gap
// over their merge tolerances; nullopt when any is beyond its tolerance. The distance is each
// plane's distance to the other's centroid, weighted by the pixels behind the plane: a small
// patch's orientation extrapolated to a large wall's centroid metres away says little, the
// wall's plane at the patch says much. Its tolerance grows with the farther of the two nearest
// views (MapOptions::merge_offset_share).
std::optional<double> MergeScore(const MapPlane& m, const Plane& w, const Eigen::Vector3d& centroid,
                                 double weight, double nearest_m,
                                 const std::vector<Eigen::Vector3d>& points, const MapOptions& o,
                                 bool both_ground) {
  const double angle = w.AngleToDeg(m.plane_in_world);
  const double doff = (m.weight * std::abs(m.plane_in_world.SignedDistance(centroid)) +
                       weight * std::abs(w.SignedDistance(m.centroid_in_world))) /
                      std::max(m.weight + weight, 1e-9);
  const double offset_tolerance = MergeOffsetToleranceM(o, std::max(nearest_m, m.nearest_m));
  if (angle > o.merge_angle_max_deg || doff > offset_tolerance) return std::nullopt;
  if (angle > o.merge_angle_deg) {
    // Each plane's farthest distance from the other over the other's extent.
    double apart = 0;
    for (const auto& x : points) {
      apart = std::max(apart, std::abs(m.plane_in_world.SignedDistance(x)));
    }
    for (const auto& x : m.hull_in_world) apart = std::max(apart, std::abs(w.SignedDistance(x)));
    if (apart > offset_tolerance) return std::nullopt;
  }
  const Basis basis(m.plane_in_world);
  std::vector<Eigen::Vector2d> a, b;
  for (const auto& x : m.hull_in_world) a.push_back(basis.To(x));
  for (const auto& x : points) b.push_back(basis.To(x));
  // The ground is one plane: its pieces merge however far apart.
  const double gap = both_ground ? 0.0 : Gap(Hull(a), Hull(b));
  if (gap > o.merge_gap_m) return std::nullopt;
  return angle / o.merge_angle_deg + doff / offset_tolerance + gap / o.merge_gap_m;
}

// Folds a plane w through `centroid` (weight = its pixels) into map plane m: the normal the
// weighted mean of the normals (same side), the plane through the weighted mean of the
// centroids, the extent the hull of both.
void Absorb(MapPlane& m, const Plane& w, const Eigen::Vector3d& centroid, double weight,
            double nearest_m, const std::vector<Eigen::Vector3d>& points) {
  m.nearest_m = std::min(m.nearest_m, nearest_m);
  const Eigen::Vector3d n = m.weight * m.plane_in_world.normal + weight * w.normal;
  const Eigen::Vector3d c =
      (m.weight * m.centroid_in_world + weight * centroid) / (m.weight + weight);
  if (n.norm() > 0) {
    if (auto p = Plane::FromNormalOffset(n.normalized(), -n.normalized().dot(c))) {
      m.plane_in_world = *p;
      m.centroid_in_world = c;
    }
  }
  m.weight += weight;
  std::vector<Eigen::Vector3d> all = m.hull_in_world;
  all.insert(all.end(), points.begin(), points.end());
  SetHull(m, all);
}

// Per frame, the pairs of its planes (smaller id first) that are two surfaces
// (MapOptions::distinct_offset_m): never one map plane.
using DistinctPairs = std::vector<std::set<std::pair<int, int>>>;

// The standard deviation of a plane's offset where it was seen (MapOptions::distinct_offset_m).
double OffsetSigma(const ScenePlane& p, const registration::View& v, const MapOptions& o) {
  if (!registration::RangeMeasured(v)) {
    return registration::StereoOffsetSigmaM(v.scene.calibration, p.plane_in_cam, p.centroid_in_cam,
                                            o.registration.stereo_disparity_sigma_px);
  }
  return p.fit_inliers > 0 ? p.fit_rms_m / std::sqrt(static_cast<double>(p.fit_inliers)) : 0.0;
}

DistinctPairs FindDistinctPairs(const std::vector<registration::View>& views, const MapOptions& o) {
  DistinctPairs out(views.size());
  if (o.distinct_offset_m < 0) return out;
  for (std::size_t k = 0; k < views.size(); ++k) {
    const PlanarScene& s = views[k].scene;
    for (std::size_t i = 0; i < s.planes.size(); ++i) {
      const ScenePlane& a = s.planes[i];
      if (a.area_px < o.min_plane_px) continue;
      for (std::size_t j = i + 1; j < s.planes.size(); ++j) {
        const ScenePlane& b = s.planes[j];
        const double angle_deg = a.plane_in_cam.AngleToDeg(b.plane_in_cam);
        if (b.area_px < o.min_plane_px || angle_deg > o.merge_angle_deg) continue;
        // Each plane's distance from the other's patch centroid against its deviation there:
        // both offsets', the larger of the fits' RMS (the per-point scatter bounds what no fit's
        // statistics show: a sensor's range cut biasing a far wall near, a stereo fit's bias) and
        // the orientation's over the lever between the centroids, at least the angle between
        // the two planes (a tilt cannot be told from a step there).
        const Eigen::Vector3d ca = CentroidOnPlane(a), cb = CentroidOnPlane(b);
        const double sa = OffsetSigma(a, views[k], o), sb = OffsetSigma(b, views[k], o);
        const double to_rad = std::numbers::pi / 180;
        const double tilt = to_rad *
                            std::max({a.fit_normal_sigma_deg, b.fit_normal_sigma_deg, angle_deg}) *
                            (ca - cb).norm();
        const double rms = std::max(a.fit_rms_m, b.fit_rms_m);
        const double sigma = std::sqrt(sa * sa + sb * sb + rms * rms + tilt * tilt);
        const double apart = std::min(std::abs(b.plane_in_cam.SignedDistance(ca)),
                                      std::abs(a.plane_in_cam.SignedDistance(cb)));
        if (apart > o.distinct_offset_m && apart > o.distinct_sigmas * sigma) {
          out[k].emplace(std::min(a.id, b.id), std::max(a.id, b.id));
        }
      }
    }
  }
  return out;
}

// Whether some frame saw an observation of `a` and one of `b` as two surfaces.
bool Distinct(const std::vector<Observation>& a, const std::vector<Observation>& b,
              const DistinctPairs& distinct) {
  for (const Observation& x : a) {
    const auto& pairs = distinct[static_cast<std::size_t>(x.frame)];
    if (pairs.empty()) continue;
    for (const Observation& y : b) {
      if (y.frame == x.frame &&
          pairs.count({std::min(x.plane_id, y.plane_id), std::max(x.plane_id, y.plane_id)})) {
        return true;
      }
    }
  }
  return false;
}

// Adds one observed plane to the map: merged with the best-fitting map plane, or new.
void Add(std::vector<MapPlane>& map, const ScenePlane& sp, int frame, const Pose& world_from_cam,
         bool is_ground, const DistinctPairs& distinct, const MapOptions& o) {
  const Plane w = sp.plane_in_cam.Transformed(world_from_cam);
  const Eigen::Vector3d centroid = world_from_cam * CentroidOnPlane(sp);
  const std::vector<Eigen::Vector3d> boundary = BoundaryInWorld(sp, world_from_cam);
  const double nearest_m = sp.distance_m;
  const double weight = std::max(1, sp.area_px);
  int best = -1;
  double best_score = std::numeric_limits<double>::infinity();
  const std::vector<Observation> self = {{frame, sp.id}};
  for (std::size_t k = 0; k < map.size(); ++k) {
    const std::optional<double> score =
        MergeScore(map[k], w, centroid, weight, nearest_m, boundary, o, is_ground && map[k].ground);
    if (score && *score < best_score && !Distinct(map[k].observations, self, distinct)) {
      best_score = *score;
      best = static_cast<int>(k);
    }
  }
  if (best < 0) {
    MapPlane m;
    m.id = static_cast<int>(map.size());
    m.plane_in_world = w;
    m.plane_class = sp.plane_class;
    m.ground = is_ground;
    m.weight = weight;
    m.centroid_in_world = centroid;
    m.nearest_m = nearest_m;
    m.observations.push_back({frame, sp.id});
    SetHull(m, boundary);
    map.push_back(std::move(m));
    return;
  }
  MapPlane& m = map[best];
  Absorb(m, w, centroid, weight, nearest_m, boundary);
  m.observations.push_back({frame, sp.id});
}

// Merges map planes that have become the same plane (two patches of one wall first seen apart,
// joined by later views), repeatedly; ids stay dense in order of creation.
void MergeMapPlanes(std::vector<MapPlane>& map, const DistinctPairs& distinct,
                    const MapOptions& o) {
  for (bool merged = true; merged;) {
    merged = false;
    for (std::size_t i = 0; i < map.size() && !merged; ++i) {
      for (std::size_t j = i + 1; j < map.size() && !merged; ++j) {
        MapPlane& a = map[i];
        const MapPlane& b = map[j];
        if (!MergeScore(a, b.plane_in_world, b.centroid_in_world, b.weight, b.nearest_m,
                        b.hull_in_world, o, a.ground && b.ground) ||
            Distinct(a.observations, b.observations, distinct)) {
          continue;
        }
        Absorb(a, b.plane_in_world, b.centroid_in_world, b.weight, b.nearest_m, b.hull_in_world);
        a.observations.insert(a.observations.end(), b.observations.begin(), b.observations.end());
        std::sort(a.observations.begin(), a.observations.end(),
                  [](const Observation& x, const Observation& y) {
                    return x.frame < y.frame || (x.frame == y.frame && x.plane_id < y.plane_id);
                  });
        map.erase(map.begin() + static_cast<long>(j));
        merged = true;
      }
    }
  }
  for (std::size_t k = 0; k < map.size(); ++k) map[k].id = static_cast<int>(k);
}

// The motion of one frame under constant velocity, from the motion over `gap` frames.
Pose PerFrame(const Pose& b_from_a, int gap) {
  if (gap <= 1) return b_from_a;
  Pose p;
  p.rotation = Eigen::Quaterniond::Identity().slerp(1.0 / gap, b_from_a.rotation).normalized();
  p.translation = b_from_a.translation / gap;
  return p;
}

}  // namespace

double MergeOffsetToleranceM(const MapOptions& o, double nearest_m) {
  return std::max(o.merge_offset_m, o.merge_offset_share * nearest_m);
}

int FramesSeen(const MapPlane& plane) {
  std::vector<int> frames;
  for (const Observation& ob : plane.observations) frames.push_back(ob.frame);
  std::sort(frames.begin(), frames.end());
  return static_cast<int>(std::unique(frames.begin(), frames.end()) - frames.begin());
}

void MapOptions::Check() const {
  registration.Check();
  CheckOption(min_frames >= 1, "MapOptions.min_frames", min_frames, "must be >= 1");
  CheckOption(min_seen_share >= 0 && min_seen_share <= 1, "MapOptions.min_seen_share",
              min_seen_share, "must be in [0, 1]");
  CheckOption(min_plane_px >= 1, "MapOptions.min_plane_px", min_plane_px, "must be >= 1");
  CheckOption(merge_angle_deg > 0, "MapOptions.merge_angle_deg", merge_angle_deg, "must be > 0");
  CheckOption(merge_offset_m > 0, "MapOptions.merge_offset_m", merge_offset_m, "must be > 0");
  CheckOption(std::isfinite(merge_offset_share) && merge_offset_share >= 0,
              "MapOptions.merge_offset_share", merge_offset_share, "must be >= 0");
  CheckOption(std::isfinite(merge_angle_max_deg) && merge_angle_max_deg >= merge_angle_deg &&
                  merge_angle_max_deg < 90,
              "MapOptions.merge_angle_max_deg", merge_angle_max_deg,
              "must be >= merge_angle_deg and < 90");
  CheckOption(merge_gap_m >= 0, "MapOptions.merge_gap_m", merge_gap_m, "must be >= 0");
  CheckOption(!std::isnan(distinct_offset_m), "MapOptions.distinct_offset_m", distinct_offset_m,
              "must be a number (< 0 turns the test off)");
  CheckOption(distinct_sigmas > 0, "MapOptions.distinct_sigmas", distinct_sigmas, "must be > 0");
  CheckOption(std::isfinite(ground_tolerance_deg) && ground_tolerance_deg > 0,
              "MapOptions.ground_tolerance_deg", ground_tolerance_deg, "must be > 0");
  CheckOption(std::isfinite(ground_tolerance_m) && ground_tolerance_m > 0,
              "MapOptions.ground_tolerance_m", ground_tolerance_m, "must be > 0");
}

MapResult BuildMap(const std::vector<registration::View>& views, const MapOptions& o) {
  o.Check();
  MapResult res;
  if (views.empty()) return res;
  const DistinctPairs distinct = FindDistinctPairs(views, o);
  int last = 0;  // the last frame that registered
  // The camera's displacement per frame over the last registered step, in the frame of the
  // step's first camera; at rest before the first.
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
  // The motion per frame over the last registered step (b_from_a for one frame), for the next
  // registration's predicted motion (constant velocity); none before the first step.
  std::optional<Pose> per_frame;
  for (std::size_t k = 0; k < views.size(); ++k) {
    if (views[k].scene.plane_labels.empty()) {
      ThrowBadInput("map: frame " + std::to_string(k) + " has no plane labels");
    }
    res.timings.emplace_back();
    Stopwatch clock(res.timings.back());
    if (k == 0) {
      res.world_from_cam.push_back(Pose::Identity());
      res.registered.push_back(true);
      res.failures.emplace_back();
      res.from_velocity.push_back(false);
    } else {
      const int gap = static_cast<int>(k) - last;
      std::optional<Pose> predicted;
      if (per_frame) {
        predicted = Pose::Identity();
        for (int i = 0; i < gap; ++i) predicted = *per_frame * *predicted;
      }
      registration::RegisterResult r =
          registration::RegisterViews(views[last], views[k], o.registration, predicted);
      const bool by_velocity = !r.success && r.unconstrained && o.free_motion_from_velocity;
      if (r.success || by_velocity) {
        Pose b_from_a = r.b_from_a;
        const Eigen::Matrix3d rot = b_from_a.RotationMatrix();
        Eigen::Vector3d centre = -rot.transpose() * b_from_a.translation;  // b's, in a
        if (by_velocity) {
          const Eigen::Vector3d u = r.weakest_direction.normalized();
          centre += (gap * velocity - centre).dot(u) * u;
          b_from_a = Pose::FromRotationTranslation(rot, -rot * centre);
        }
        velocity = centre / gap;
        per_frame = PerFrame(b_from_a, gap);
        res.world_from_cam.push_back(res.world_from_cam[last] * b_from_a.Inverse());
        res.registered.push_back(true);
        res.failures.emplace_back();
        res.from_velocity.push_back(by_velocity);
        last = static_cast<int>(k);
      } else {
        res.world_from_cam.push_back(res.world_from_cam[last]);
        res.registered.push_back(false);
        res.failures.push_back(r.failure);
        res.from_velocity.push_back(false);
      }
      res.registrations.push_back(std::move(r));
      clock.Lap("register");
      // A frame placed in part by the velocity adds no planes: their extents would move with the
      // assumed component.
      if (!res.registered.back() || res.from_velocity.back()) continue;
    }
    const std::optional<Plane>& ground = views[k].ground_in_cam;
    // Largest first: a frame's best-measured planes claim their map planes before its small
    // ones, which a distinct larger neighbour (MapOptions::distinct_offset_m) then keeps out.
    std::vector<const ScenePlane*> order;
    for (const ScenePlane& sp : views[k].scene.planes) {
      if (sp.area_px >= o.min_plane_px) order.push_back(&sp);
    }
    std::stable_sort(order.begin(), order.end(), [](const ScenePlane* a, const ScenePlane* b) {
      return a->area_px > b->area_px;
    });
    for (const ScenePlane* p : order) {
      const ScenePlane& sp = *p;
      const bool is_ground =
          ground && sp.plane_in_cam.AngleToDeg(*ground) <= o.ground_tolerance_deg &&
          std::abs(sp.plane_in_cam.offset_m - ground->offset_m) <= o.ground_tolerance_m;
      Add(res.planes, sp, static_cast<int>(k), res.world_from_cam[k], is_ground, distinct, o);
    }
    MergeMapPlanes(res.planes, distinct, o);
    clock.Lap("map");
  }
  // Which mapped frames, from the plane's first observation on, had its centroid in view: in the
  // image, in front of the camera, and no deeper than the frame's deepest plane reaches (its
  // farthest boundary vertex; a sensor's range or a search range's smallest disparity ends
  // there). The frames before do not count: a far wall seen wrong until the camera comes near
  // enough is confirmed from then on.
  for (MapPlane& p : res.planes) p.frames_in_view = 0;
  for (std::size_t k = 0; k < views.size(); ++k) {
    if (!res.registered[k] || res.from_velocity[k]) continue;
    const Pose cam_from_world = res.world_from_cam[k].Inverse();
    const StereoCalibration& calib = views[k].scene.calibration;
    const cv::Size size = views[k].scene.plane_labels.size();
    double reach = 0;
    for (const ScenePlane& sp : views[k].scene.planes) {
      reach = std::max(reach, sp.centroid_in_cam.z());
      for (const Eigen::Vector3d& q : sp.boundary_in_cam) reach = std::max(reach, q.z());
    }
    for (MapPlane& p : res.planes) {
      if (static_cast<int>(k) < p.observations.front().frame) continue;  // before it was seen
      const Eigen::Vector3d c = cam_from_world * p.centroid_in_world;
      if (!(c.z() > 0) || c.z() > reach) continue;
      const Eigen::Vector2d q = calib.Project(c);
      p.frames_in_view +=
          q.x() >= -0.5 && q.y() >= -0.5 && q.x() < size.width - 0.5 && q.y() < size.height - 0.5;
    }
  }
  if (o.min_frames > 1 || o.min_seen_share > 0) {
    std::erase_if(res.planes, [&](const MapPlane& p) {
      const int seen = FramesSeen(p);
      return seen < o.min_frames || seen < o.min_seen_share * p.frames_in_view;
    });
    for (std::size_t k = 0; k < res.planes.size(); ++k) res.planes[k].id = static_cast<int>(k);
  }
  return res;
}

}  // namespace stereoplanes::mapping
