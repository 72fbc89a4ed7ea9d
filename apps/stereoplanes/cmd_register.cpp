// stereoplanes register: the motion between two views from their planar patches (seed 001).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_common.h"
#include "commands.h"
#include "stereoplanes/core/error.h"
#include "stereoplanes/io/atomic_file.h"
#include "stereoplanes/io/disparity_io.h"
#include "stereoplanes/io/image_io.h"
#include "stereoplanes/io/json_io.h"
#include "stereoplanes/registration/registration.h"

namespace stereoplanes::cli {
namespace {

struct RegisterFlags {
  std::string a, b, image_a, image_b, depth_a, depth_b, out, predicted;
  GroundFlags ground;
  registration::RegisterOptions options;
};

// A view from an output folder of `planes` or `patches`: planes.json and plane_id.png.
registration::View LoadView(const std::string& dir, const std::string& image) {
  registration::View v;
  const std::string planes = Join(dir, "planes.json"), labels = Join(dir, "plane_id.png");
  v.scene = io::SceneFromJson(io::ReadJson(planes), planes);
  v.scene.plane_labels = io::ReadLabelImage(labels);
  // The ground the folder's planes were computed with (given or estimated), when any.
  v.ground_in_cam = v.scene.ground_in_cam;
  if (v.scene.plane_labels.cols != v.scene.calibration.width ||
      v.scene.plane_labels.rows != v.scene.calibration.height) {
    ThrowBadInput(labels + ": " + std::to_string(v.scene.plane_labels.cols) + "x" +
                  std::to_string(v.scene.plane_labels.rows) + " differs from the " +
                  std::to_string(v.scene.calibration.width) + "x" +
                  std::to_string(v.scene.calibration.height) + " of " + planes);
  }
  if (!image.empty()) {
    v.image = io::ReadImage(image);
    if (v.image.size() != v.scene.plane_labels.size()) {
      ThrowBadInput(image + ": not the size of " + labels);
    }
  }
  return v;
}

// The measured depth of a view: the flag's file, else the filled depth `patches` wrote in its
// folder. A `planes` folder's depth.png is its planes' own depth, not a measurement: taken as
// one, the registration error and the point refinement would judge the planes against
// themselves, and the photometric alignment would be refused by that judge.
cv::Mat1f LoadDepth(const std::string& given, const std::string& dir, const char* view,
                    const cv::Size& size) {
  std::string path = given;
  if (path.empty() && std::filesystem::exists(Join(dir, "depth_filled.png"))) {
    path = Join(dir, "depth_filled.png");
  }
  if (path.empty()) return {};
  cv::Mat1f d = io::LowerExtension(path) == "pfm" ? io::ReadPfm(path) : io::ReadDepthPngMm(path);
  if (d.size() != size) {
    ThrowBadInput(path + ": not the size of view " + view + "'s plane labels");
  }
  return d;
}

// The b_from_a of a pose.json (stereoplanes.registration), e.g. the previous pair's.
Pose ReadPredicted(const std::string& path) {
  const nlohmann::json j = io::ReadJson(path);
  const auto bad = [&](const std::string& what) {
    ThrowBadInput(path + ": " + what + " (expected a stereoplanes.registration pose.json)");
  };
  if (!j.is_object() || !j.contains("schema") || !j["schema"].is_string() ||
      j["schema"].get<std::string>() != "stereoplanes.registration") {
    bad("not a registration");
  }
  if (!j.contains("b_from_a") || !j["b_from_a"].is_object()) bad("no b_from_a");
  const nlohmann::json& m = j["b_from_a"];
  const auto numbers = [&](const char* key, std::size_t n) {
    std::vector<double> v;
    if (m.contains(key) && m[key].is_array() && m[key].size() == n) {
      for (const auto& x : m[key]) {
        if (!x.is_number() || !std::isfinite(x.get<double>())) break;
        v.push_back(x.get<double>());
      }
    }
    if (v.size() != n)
      bad(std::string("b_from_a.") + key + " is not " + std::to_string(n) + " finite numbers");
    return v;
  };
  const std::vector<double> q = numbers("rotation_wxyz", 4), t = numbers("translation_m", 3);
  Eigen::Quaterniond rot(q[0], q[1], q[2], q[3]);
  if (!(std::abs(rot.norm() - 1) < 1e-3)) bad("b_from_a.rotation_wxyz is not a unit quaternion");
  Pose p;
  p.rotation = rot.normalized();
  p.translation = Eigen::Vector3d(t[0], t[1], t[2]);
  return p;
}

nlohmann::json ToJson(const registration::RegisterResult& r) {
  const Eigen::Quaterniond q = r.b_from_a.rotation.normalized();
  nlohmann::json pairs = nlohmann::json::array();
  for (const auto& p : r.pairs) {
    pairs.push_back({{"a", p.a}, {"b", p.b}, {"angle_deg", p.angle_deg}, {"offset_m", p.offset_m}});
  }
  const Eigen::Matrix4d m = r.b_from_a.Matrix4();
  nlohmann::json rows = nlohmann::json::array();
  for (int i = 0; i < 4; ++i) rows.push_back({m(i, 0), m(i, 1), m(i, 2), m(i, 3)});
  nlohmann::json j = {
      {"schema", "stereoplanes.registration"},
      {"version", 1},
      {"dof", r.dof},
      {"b_from_a",
       {{"rotation_wxyz", {q.w(), q.x(), q.y(), q.z()}},
        {"translation_m",
         {r.b_from_a.translation.x(), r.b_from_a.translation.y(), r.b_from_a.translation.z()}},
        {"matrix", rows}}},
      {"rotation_deg", r.b_from_a.RotationAngleDeg()},
      {"candidates", r.candidates},
      {"hypotheses", r.hypotheses},
      {"votes", r.votes},
      {"pairs", pairs},
      {"weakest_direction_in_a",
       {r.weakest_direction.x(), r.weakest_direction.y(), r.weakest_direction.z()}},
      {"weakest_share", r.weakest_share},
      {"weakest_sigma_m", r.weakest_sigma_m},
      {"error_points", r.error_points},
      {"refine_points", r.refine_points},
      {"photometric", r.photometric},
      {"photometric_points", r.photometric_points},
      {"photometric_sigma_m", r.photometric_sigma_m},
      {"photometric_change_deg", r.photometric_change_deg},
      {"photometric_change_m", r.photometric_change_m},
      {"photometric_gain", r.photometric_gain},
      {"photometric_offset", r.photometric_offset}};
  j["registration_error_m"] = std::isfinite(r.registration_error_m)
                                  ? nlohmann::json(r.registration_error_m)
                                  : nlohmann::json(nullptr);
  return j;
}

int Run(RegisterFlags& f) {
  f.options.Check();
  registration::View a = LoadView(f.a, f.image_a), b = LoadView(f.b, f.image_b);
  a.depth_m = LoadDepth(f.depth_a, f.a, "a", a.scene.plane_labels.size());
  b.depth_m = LoadDepth(f.depth_b, f.b, "b", b.scene.plane_labels.size());
  if (const auto g = f.ground.Get()) {
    // A robot's camera rides at a fixed height and attitude: the same ground in both views.
    a.ground_in_cam = b.ground_in_cam = *g;
  }
  std::optional<Pose> predicted;
  if (!f.predicted.empty()) predicted = ReadPredicted(f.predicted);
  const registration::RegisterResult r = registration::RegisterViews(a, b, f.options, predicted);
  if (!r.success) ThrowRuntime("views " + f.a + " and " + f.b + ": " + r.failure);
  io::WriteJson(f.out, ToJson(r));
  const Eigen::Vector3d& t = r.b_from_a.translation;
  std::printf(
      "b_from_a (%d DOF): translation (%.4f, %.4f, %.4f) m, rotation %.3f deg; %d agreeing "
      "planes of %d candidate pairs\n",
      r.dof, t.x(), t.y(), t.z(), r.b_from_a.RotationAngleDeg(), r.votes, r.candidates);
  if (std::isfinite(r.registration_error_m)) {
    std::printf("registration error %.2f mm over %ld points\n", 1000 * r.registration_error_m,
                r.error_points);
  }
  if (r.photometric) {
    std::printf(
        "photometric alignment over %ld pixels: moved the planes' motion by %.3f deg and %.1f "
        "mm\n",
        r.photometric_points, r.photometric_change_deg, 1000 * r.photometric_change_m);
  }
  std::printf("wrote %s\n", f.out.c_str());
  return kExitOk;
}

}  // namespace

void AddRegisterCommand(CLI::App& app, std::function<int()>* run) {
  auto f = std::make_shared<RegisterFlags>();
  CLI::App* c = app.add_subcommand(
      "register", "the motion between two views from their planar patches (seed 001)");
  registration::RegisterOptions& o = f->options;
  c->add_option("--a", f->a, "output folder of `planes` or `patches` for view a")->required();
  c->add_option("--b", f->b, "output folder of `planes` or `patches` for view b")->required();
  c->add_option("--image-a", f->image_a, "view a's image (colour candidates; else geometry only)");
  c->add_option("--image-b", f->image_b, "view b's image");
  c->add_option("--depth-b", f->depth_b,
                "view b's measured depth for the registration error (16-bit PNG in mm or PFM "
                "in m; default: the folder's depth_filled.png, which `patches` writes)");
  c->add_option("--depth-a", f->depth_a,
                "view a's measured depth for the point-to-plane refinement (as --depth-b)");
  c->add_option("--out", f->out, "the motion, JSON (stereoplanes.registration)")->required();
  c->add_option("--predicted", f->predicted,
                "a pose.json whose b_from_a is the motion expected (the previous pair's, for "
                "constant velocity, or odometry's): one more start of the photometric alignment, "
                "not a measurement");
  f->ground.Add(*c);
  c->add_option("--colour-distance", o.max_colour_distance,
                "largest Hellinger distance of candidate colour distributions")
      ->capture_default_str();
  c->add_option("--min-plane", o.min_plane_px, "smallest plane used, px")->capture_default_str();
  c->add_option("--max-rotation", o.max_rotation_deg, "largest rotation between the views, deg")
      ->capture_default_str();
  c->add_option("--max-translation", o.max_translation_m,
                "largest translation between the views, m")
      ->capture_default_str();
  c->add_option("--agree-angle", o.agree_angle_deg, "agreeing planes: normals within, deg")
      ->capture_default_str();
  c->add_option("--agree-offset", o.agree_offset_m,
                "agreeing planes: apart (each centroid to the other plane) within this + 2 % of "
                "the range, m")
      ->capture_default_str();
  c->add_option("--min-agreeing", o.min_agreeing, "agreeing planes a motion needs")
      ->capture_default_str();
  c->add_option("--point-refine", o.point_refine_iterations,
                "point-to-plane refinement steps with both views' depth (0 = off)")
      ->capture_default_str();
  AddPhotometricFlags(*c, o);
  c->add_option("--min-constraint", o.min_constraint,
                "weakest constraint share under which the motion is not determined")
      ->capture_default_str();
  c->add_option("--max-free-sigma", o.max_free_sigma_m,
                "planes from stereo: translation sigma along the least known direction above "
                "which the motion is not determined, m")
      ->capture_default_str();
  c->add_option("--disparity-sigma", o.stereo_disparity_sigma_px,
                "planes from stereo: disparity error of a plane at its centroid, px")
      ->capture_default_str();
  c->add_option("--refine-scale", o.pair_refine_scale_m,
                "robust scale of the plane-pair refinement when a view has depth or its planes "
                "came from range (planes.json measured_from), m")
      ->capture_default_str();
  c->add_option("--refine-scale-no-range", o.pair_refine_scale_no_range_m,
                "... when neither has (planes from stereo), m")
      ->capture_default_str();
  c->callback([f, run] { *run = [f] { return RunGuarded("register", [&] { Run(*f); }); }; });
}

}  // namespace stereoplanes::cli
