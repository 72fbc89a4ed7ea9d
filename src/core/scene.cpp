#include "stereoplanes/core/scene.h"

#include "stereoplanes/core/error.h"

namespace stereoplanes {

const char* ToString(PlaneClass c) {
  switch (c) {
    case PlaneClass::kFloor:
      return "floor";
    case PlaneClass::kCeiling:
      return "ceiling";
    case PlaneClass::kWall:
      return "wall";
    case PlaneClass::kSlanted:
      return "slanted";
    case PlaneClass::kUnknown:
      break;
  }
  return "unknown";
}

Eigen::Vector3d CentroidOnPlane(const ScenePlane& p) {
  const Plane& pl = p.plane_in_cam;
  if (p.centroid_in_cam.isZero()) return -pl.offset_m * pl.normal;
  return p.centroid_in_cam - pl.SignedDistance(p.centroid_in_cam) * pl.normal;
}

const char* ToString(OrientationSource s) {
  switch (s) {
    case OrientationSource::kParallel:
      return "parallel";
    case OrientationSource::kPerpendicular:
      return "perpendicular";
    case OrientationSource::kGravity:
      return "gravity";
    case OrientationSource::kContact:
      return "contact";
    case OrientationSource::kMeasured:
      break;
  }
  return "measured";
}

const char* ToString(MeasuredFrom m) {
  switch (m) {
    case MeasuredFrom::kStereo:
      return "stereo";
    case MeasuredFrom::kRange:
      return "range";
    case MeasuredFrom::kTruth:
      return "truth";
    case MeasuredFrom::kUnknown:
      break;
  }
  return "unknown";
}

const char* ToString(TransitionType t) {
  switch (t) {
    case TransitionType::kConcave:
      return "concave";
    case TransitionType::kConvex:
      return "convex";
    case TransitionType::kOcclusion:
      return "occlusion";
    case TransitionType::kUnknown:
      break;
  }
  return "unknown";
}

PlaneClass PlaneClassFromString(const std::string& s) {
  for (PlaneClass c : {PlaneClass::kUnknown, PlaneClass::kFloor, PlaneClass::kCeiling,
                       PlaneClass::kWall, PlaneClass::kSlanted}) {
    if (s == ToString(c)) return c;
  }
  ThrowBadInput("plane class '" + s + "' is not one of unknown, floor, ceiling, wall, slanted");
}

TransitionType TransitionTypeFromString(const std::string& s) {
  for (TransitionType t : {TransitionType::kUnknown, TransitionType::kConcave,
                           TransitionType::kConvex, TransitionType::kOcclusion}) {
    if (s == ToString(t)) return t;
  }
  ThrowBadInput("transition '" + s + "' is not one of unknown, concave, convex, occlusion");
}

const ScenePlane* PlanarScene::FindPlane(int id) const {
  for (const ScenePlane& p : planes) {
    if (p.id == id) return &p;
  }
  return nullptr;
}

OrientationSource OrientationSourceFromString(const std::string& s) {
  for (OrientationSource o : {OrientationSource::kMeasured, OrientationSource::kParallel,
                              OrientationSource::kPerpendicular, OrientationSource::kGravity,
                              OrientationSource::kContact}) {
    if (s == ToString(o)) return o;
  }
  ThrowBadInput("plane orientation '" + s +
                "' is not one of measured, parallel, perpendicular, gravity, contact");
}

MeasuredFrom MeasuredFromFromString(const std::string& s) {
  for (MeasuredFrom m : {MeasuredFrom::kUnknown, MeasuredFrom::kStereo, MeasuredFrom::kRange,
                         MeasuredFrom::kTruth}) {
    if (s == ToString(m)) return m;
  }
  ThrowBadInput("measured_from '" + s + "' is not one of unknown, stereo, range, truth");
}

}  // namespace stereoplanes
