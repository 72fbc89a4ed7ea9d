// stereoplanes synth: renders a synthetic planar scene (or a sequence) with its ground truth.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "cli_common.h"
#include "commands.h"
#include "stereoplanes/io/calib_io.h"
#include "stereoplanes/io/disparity_io.h"
#include "stereoplanes/io/image_io.h"
#include "stereoplanes/io/json_io.h"
#include "stereoplanes/io/trajectory_io.h"
#include "stereoplanes/synth/synth.h"

namespace stereoplanes::cli {
namespace {

struct SynthFlags {
  std::string out;
  std::string family = "room";
  std::string texture = "mixed";
  synth::SynthOptions options;
};

void WriteFrame(const std::string& dir, const synth::RenderedFrame& f) {
  EnsureDirectory(dir);
  io::WriteImage(Join(dir, "left.png"), f.left);
  io::WriteImage(Join(dir, "right.png"), f.right);
  io::WritePfm(Join(dir, "disp_left.pfm"), f.disparity_left);
  io::WritePfm(Join(dir, "disp_right.pfm"), f.disparity_right);
  io::WriteDepthPngMm(Join(dir, "depth.png"), f.depth_m);
  io::WriteLabelImage(Join(dir, "plane_id.png"), f.scene.plane_labels);
  io::WriteJson(Join(dir, "planes.json"), io::SceneToJson(f.scene));
}

int Run(const SynthFlags& flags) {
  synth::SynthOptions o = flags.options;
  o.family = synth::SceneFamilyFromString(flags.family);
  o.texture = synth::TextureModeFromString(flags.texture);
  o.Check();
  synth::SynthScene scene = synth::MakeScene(o);
  bool ndisp_set = false;
  EnsureDirectory(flags.out);
  io::Trajectory traj;
  for (int k = 0; k < o.frames; ++k) {
    synth::RenderedFrame f = synth::RenderFrame(scene, k);
    if (!ndisp_set) {
      // The search range a matcher needs: the first frame's largest disparity plus a quarter,
      // in steps of 16 (as Middlebury's ndisp), written to calib.txt.
      double max_d = 0;
      for (float d : f.disparity_left) {
        if (IsValidDisparity(d)) max_d = std::max(max_d, static_cast<double>(d));
      }
      scene.calibration.ndisp = 16 * static_cast<int>(std::ceil(1.25 * max_d / 16.0));
      ndisp_set = true;
    }
    f.scene.calibration.ndisp = scene.calibration.ndisp;
    char name[32];
    std::snprintf(name, sizeof name, "frame_%06d", k);
    WriteFrame(o.frames == 1 ? flags.out : Join(flags.out, name), f);
    traj.timestamps_s.push_back(0.1 * k);
    traj.world_from_cam.push_back(f.world_from_cam);
    if (k == 0 || k + 1 == o.frames) {
      std::printf("frame %d: %zu visible planes, %zu relations\n", k, f.scene.planes.size(),
                  f.scene.relations.size());
      if (k == 0) {
        std::printf("  %-4s %-18s %-8s %8s %8s %9s\n", "id", "name", "class", "dist_m", "area_m2",
                    "area_px");
        for (const ScenePlane& p : f.scene.planes) {
          std::printf("  %-4d %-18s %-8s %8.3f %8.3f %9d\n", p.id, p.name.c_str(),
                      ToString(p.plane_class), p.distance_m, p.area_m2, p.area_px);
        }
      }
    }
  }
  io::WriteMiddleburyCalib(Join(flags.out, "calib.txt"), scene.calibration);
  io::WriteOpenCvStereo(Join(flags.out, "calib.yml"), scene.calibration);
  io::WriteTumTrajectory(Join(flags.out, "poses.txt"), traj);
  io::WriteKittiTrajectory(Join(flags.out, "poses_kitti.txt"), traj);
  std::printf("wrote %d frame(s) of '%s' (%s texture, %dx%d, baseline %.3f m) to %s\n", o.frames,
              flags.family.c_str(), flags.texture.c_str(), o.width, o.height,
              scene.calibration.baseline_m, flags.out.c_str());
  return kExitOk;
}

}  // namespace

void AddSynthCommand(CLI::App& app, std::function<int()>* run) {
  auto flags = std::make_shared<SynthFlags>();
  CLI::App* c = app.add_subcommand(
      "synth", "render a synthetic planar scene with exact ground truth (docs/FORMATS.md)");
  synth::SynthOptions& o = flags->options;
  c->add_option("--out", flags->out, "output folder")->required();
  c->add_option("--scene", flags->family, "room, corridor, wall or arm")->capture_default_str();
  c->add_option("--texture", flags->texture, "none, weak, strong or mixed")->capture_default_str();
  c->add_option("--width", o.width, "image width, pixels")->capture_default_str();
  c->add_option("--height", o.height, "image height, pixels")->capture_default_str();
  c->add_option("--fx", o.fx, "focal length, pixels")->capture_default_str();
  c->add_option("--baseline", o.baseline_m, "baseline, metres (0 = 0.12, arm 0.065)")
      ->capture_default_str();
  c->add_option("--frames", o.frames, "frames along the trajectory")->capture_default_str();
  c->add_option("--step", o.step_m, "camera advance per frame, metres")->capture_default_str();
  c->add_option("--yaw-step", o.yaw_step_deg, "yaw change per frame, degrees")
      ->capture_default_str();
  c->add_option("--camera-height", o.camera_height_m,
                "camera height above its support, metres (0 = family default)")
      ->capture_default_str();
  c->add_option("--pitch", o.pitch_deg, "camera pitch, degrees, + looks down")
      ->capture_default_str();
  c->add_option("--noise", o.noise_sigma, "image noise sigma, grey levels")->capture_default_str();
  c->add_option("--gain", o.right_gain, "right camera gain")->capture_default_str();
  c->add_option("--bias", o.right_bias, "right camera offset, grey levels")->capture_default_str();
  c->add_option("--supersample", o.supersample, "samples per pixel along each axis")
      ->capture_default_str();
  c->add_option("--seed", o.seed, "random seed")->capture_default_str();
  c->add_option("--object-distance", o.object_distance_m,
                "arm scene: ranging layout with object1's front face this far away, metres "
                "(0 = objects on a table seen from above)")
      ->capture_default_str();
  c->callback(
      [flags, run] { *run = [flags] { return RunGuarded("synth", [&] { Run(*flags); }); }; });
}

}  // namespace stereoplanes::cli
