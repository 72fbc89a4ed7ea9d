// A planar map of a sequence (issue 4 part 3, beyond seed 001's two-view registration): each
// frame's planes registered to the previous frame's (registration::RegisterViews), the motions
// chained into a trajectory (the first frame at the identity), and every plane put into one map
// in the first frame's coordinates, where a plane seen again — same orientation and offset within
// the merge tolerances, extents overlapping or within merge_gap_m — is merged with its earlier
// observation (parameters re-estimated, extent grown) instead of duplicated.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "stereoplanes/core/plane.h"
#include "stereoplanes/core/pose.h"
#include "stereoplanes/core/scene.h"
#include "stereoplanes/core/timing.h"
#include "stereoplanes/registration/registration.h"

namespace stereoplanes::mapping {

struct MapOptions {
  registration::RegisterOptions registration;
  int min_plane_px = 400;  ///< planes smaller than this stay out of the map, >= 1
  /// An observation merges with a map plane when their normals are within merge_angle_deg, each
  /// plane within merge_offset_m of the other's centroid (where they were seen: not the offsets,
  /// whose difference grows with the distance from the world origin for a small tilt) and their
  /// extents overlap or come within merge_gap_m.
  double merge_angle_deg = 3;
  double merge_offset_m = 0.04;
  /// ... or within merge_offset_share of the distance (>= 0; 0 = merge_offset_m alone) from
  /// which the plane was seen nearest, when that is more: a depth error grows with the distance
  /// (stereo's as its square: at 5 m, 12 cm baseline and fx 500 a tenth of a pixel is 4 cm), so
  /// two views of one wall seen from 5 m differ by more than of one seen from 1 m. The farther
  /// of the two planes' nearest views sets it; 0.01 is the 1 % of depth the planes are held to.
  double merge_offset_share = 0.01;
  /// Normals up to merge_angle_max_deg apart (>= merge_angle_deg) merge too when the two planes
  /// stay within that offset tolerance of each other across both extents: a small patch's
  /// orientation is known to a few degrees, and two estimates of one box front 3 degrees apart
  /// still coincide in space within millimetres; a wall's extent turns the same tilt into
  /// decimetres.
  double merge_angle_max_deg = 6;
  double merge_gap_m = 0.3;
  /// Two planes of one frame, within merge_angle_deg of parallel, each more than
  /// distinct_offset_m from the other where the other was seen (its patch centroid) and more
  /// than distinct_sigmas standard deviations of that distance, are two surfaces — a door proud
  /// of its wall, a panel on a cabinet — and never become one map plane, however close the
  /// tolerances above (which also absorb the registration's error) let them come: within a
  /// frame their relative offset is measured directly. The deviation: the offsets' (with range
  /// data each fit's RMS over the root of its inliers, from stereo the registration's model,
  /// RegisterOptions::stereo_disparity_sigma_px), the larger fit RMS (a per-point scatter bounds
  /// the biases no fit statistic shows: a sensor's range cut pulling a far wall near, a stereo
  /// fit's), and the orientation's over the lever between the two centroids, at least the angle
  /// between the planes (a tilt cannot be told from a step there). From stereo the deviation
  /// grows with the square of the distance: the bench room's door, 3 cm proud 6 m away (0.05 px
  /// of disparity at a 12 cm baseline and fx 500), stays with its wall. Planes without fit
  /// statistics (ground truth) are taken as exact. Each frame's planes go into the map largest
  /// first. distinct_offset_m < 0 turns it off: a door 3 cm proud then becomes part of its
  /// wall's map plane (docs/BENCHMARKS.md, session 32).
  double distinct_offset_m = 0.02;
  double distinct_sigmas = 3;  ///< > 0
  /// A frame's plane within ground_tolerance_deg (degrees, > 0) and ground_tolerance_m
  /// (offsets, metres, > 0) of its view's ground (View::ground_in_cam, given or estimated) is
  /// that frame's ground. The ground is one plane: its observations merge whatever the gap
  /// between their extents (a corridor's floor seen near and, beyond a box, far is one floor),
  /// under the angle and offset tolerances above.
  double ground_tolerance_deg = 0.5;
  double ground_tolerance_m = 0.005;
  /// A registration the planes leave free along one direction only (RegisterResult::
  /// unconstrained: a corridor of parallel walls and its floor) takes its motion along that
  /// direction from the camera's velocity over the last registered step (constant velocity; at
  /// rest before the first step); the frame then counts as registered, flagged in
  /// MapResult::from_velocity, and the next frame is registered to it. It adds no planes to the
  /// map (their extents would move with the assumed component). Off: such a frame does not
  /// register. docs/BENCHMARKS.md has the bench's corridors with and without.
  bool free_motion_from_velocity = true;
  /// Map planes seen in fewer distinct frames than this (>= 1) are left out of the result at the
  /// end of the sequence (ids dense again; merging saw them all). A plane one frame saw and no
  /// other confirmed is most often that frame's wrong plane: of the stereo room's 171 map planes,
  /// 114 are seen in one frame and 112 of those match no true plane (docs/BENCHMARKS.md). 1 sets
  /// no count (min_seen_share still applies); a count also drops the last frames' new planes.
  int min_frames = 1;
  /// Map planes seen in fewer than this share (in [0, 1]; 0 = off) of the frames that could have
  /// confirmed them (MapPlane::frames_in_view) are left out at the end of the sequence, like
  /// min_frames. A true surface in view is found in most frames, a frame's wrong plane recurs in
  /// a few: at 0.25 the bench's stereo room keeps 64 of its 171 map planes, 10 of the 11 copies
  /// of true planes and 54 of the 160 others (docs/BENCHMARKS.md). A plane first seen in the
  /// last frames has had few chances and is kept; one hidden in most of the frames that have
  /// its centroid in view is not.
  double min_seen_share = 0.25;
  void Check() const;
};

struct Observation {
  int frame = -1;
  int plane_id = -1;  ///< ScenePlane id in that frame
};

struct MapPlane {
  int id = -1;
  Plane plane_in_world;  ///< world = the first frame's camera frame
  PlaneClass plane_class = PlaneClass::kUnknown;
  /// The extent: the convex hull of every observation's boundary, on the plane, world frame.
  std::vector<Eigen::Vector3d> hull_in_world;
  double area_m2 = 0;  ///< of the hull
  double weight = 0;   ///< pixels behind the parameters (sum over observations)
  /// The observations' patch centroids, weighted by their pixels; the plane passes through it.
  Eigen::Vector3d centroid_in_world = Eigen::Vector3d::Zero();
  std::vector<Observation> observations;
  /// The smallest camera-to-patch-centroid distance among the observations, metres.
  double nearest_m = 0;
  /// The frames from the first observation on that added planes to the map (registered, not
  /// placed by the velocity) and in whose image the centroid lies, in front of the camera and no
  /// deeper than that frame's deepest plane reaches (its farthest boundary vertex): the frames
  /// that could have confirmed the plane, occlusion aside. Set at the end of BuildMap.
  int frames_in_view = 0;
  bool ground = false;  ///< made of frames' grounds (MapOptions::ground_tolerance_deg)
};

/// The number of distinct frames among a map plane's observations.
int FramesSeen(const MapPlane& plane);

/// The offset tolerance, metres, of planes whose nearest view was `nearest_m` away:
/// MapOptions::merge_offset_m, or merge_offset_share of that distance when more.
double MergeOffsetToleranceM(const MapOptions& options, double nearest_m);

struct MapResult {
  std::vector<Pose> world_from_cam;   ///< one per frame; the first is the identity
  std::vector<bool> registered;       ///< per frame: registered to the previous one (frame 0: true)
  std::vector<std::string> failures;  ///< per frame: why not ("" when registered)
  /// Per frame: registered with its motion along the registration's weakest_direction taken
  /// from the velocity (MapOptions::free_motion_from_velocity), not measured.
  std::vector<bool> from_velocity;
  std::vector<registration::RegisterResult> registrations;  ///< per frame > 0
  std::vector<MapPlane> planes;
  /// Per frame: "register" (frames > 0) and "map" (adding its planes; absent when it did not
  /// register or was placed in part by the velocity).
  std::vector<std::vector<StageTime>> timings;
};

/// Builds the map. Each registration gets the motion the last registered step predicts under
/// constant velocity (per frame, times the frames since) as registration::RegisterViews'
/// `predicted`. A frame that does not register to its predecessor (nor by the velocity, see
/// MapOptions::free_motion_from_velocity) keeps the predecessor's pose (reported in `registered`
/// and `failures`) and adds nothing to the map; the next frame is registered to the last frame
/// that did. Error(kBadInput) for views without plane labels.
MapResult BuildMap(const std::vector<registration::View>& views, const MapOptions& options);

}  // namespace stereoplanes::mapping
