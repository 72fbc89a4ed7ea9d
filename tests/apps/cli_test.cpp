// End-to-end tests of the command-line program: outputs, determinism, exit codes and messages
// for bad input, and no partial output files.
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include <set>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include "stereoplanes/io/ply_io.h"

#include "test_util.h"

namespace {

using stereoplanes::testing::TempDir;

struct Result {
  int code = -1;
  std::string out, err;
};

std::string Slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

Result RunCli(const TempDir& dir, const std::string& args) {
  const std::string out = dir / "stdout.txt", err = dir / "stderr.txt";
  const std::string cmd = std::string(SP_CLI_PATH) + " " + args + " > " + out + " 2> " + err;
  const int status = std::system(cmd.c_str());
  Result r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = Slurp(out);
  r.err = Slurp(err);
  std::filesystem::remove(out);
  std::filesystem::remove(err);
  return r;
}

int Lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

// A command that must fail: its exit code, one line on stderr containing `needle`, and no
// output left behind (`json` nor the folder dir/x).
struct Case {
  std::string name, args, needle;
  int code;
};

void ExpectCleanFailures(const TempDir& dir, const std::vector<Case>& cases,
                         const std::string& json) {
  for (const Case& c : cases) {
    const Result r = RunCli(dir, c.args);
    EXPECT_EQ(r.code, c.code) << c.name << ": " << r.err;
    EXPECT_EQ(Lines(r.err), 1) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(c.needle), std::string::npos) << c.name << ": " << r.err;
    EXPECT_FALSE(std::filesystem::exists(json)) << c.name << " left a partial output";
    EXPECT_FALSE(std::filesystem::exists(dir / "x")) << c.name << " left an output folder";
  }
}

const char* kSmall = "--width 160 --height 120 --fx 130 --supersample 1";

TEST(Cli, SynthWritesEverythingAndEvalScoresItPerfect) {
  TempDir dir;
  Result r = RunCli(dir, std::string("synth --out ") + (dir / "s") + " " + kSmall);
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* f :
       {"left.png", "right.png", "disp_left.pfm", "disp_right.pfm", "depth.png", "plane_id.png",
        "planes.json", "calib.txt", "calib.yml", "poses.txt", "poses_kitti.txt"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / ("s/" + std::string(f)))) << f;
  }
  const std::string s = dir / "s";
  r = RunCli(dir, "eval disparity --gt " + s + "/disp_left.pfm --gt-right " + s +
                      "/disp_right.pfm --est " + s + "/disp_left.pfm --json " + (dir / "d.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("nonocc"), std::string::npos);
  EXPECT_NE(r.out.find("0.00     0.00     0.00  100.00"), std::string::npos) << r.out;
  EXPECT_NE(Slurp(dir / "d.json").find("stereoplanes.eval.disparity"), std::string::npos);
  r = RunCli(dir, "eval planes --gt-planes " + s + "/planes.json --gt-labels " + s +
                      "/plane_id.png --est-planes " + s + "/planes.json --est-labels " + s +
                      "/plane_id.png");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("normal error mean 0.000 max 0.000"), std::string::npos) << r.out;
  // The ground-truth planes on the ground-truth disparity and calibration (Middlebury 2014's
  // files): every plane within, the report written.
  r = RunCli(dir, "eval planes-metric --est-planes " + s + "/planes.json --est-labels " + s +
                      "/plane_id.png --gt " + s + "/disp_left.pfm --calib " + s +
                      "/calib.txt --json " + (dir / "m.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("normal error median 0.000 mean 0.000 max 0.000"), std::string::npos)
      << r.out;
  const nlohmann::json m = nlohmann::json::parse(Slurp(dir / "m.json"));
  EXPECT_GT(m["summary"]["summarised"].get<int>(), 3);
  EXPECT_EQ(m["summary"]["within"], m["summary"]["summarised"]);
  // A ground truth of another size: one line, exit 3, no report.
  cv::imwrite(dir / "small.png", cv::Mat1b(12, 16, 10));
  ExpectCleanFailures(dir,
                      {{"metric size",
                        "eval planes-metric --est-planes " + s + "/planes.json --est-labels " + s +
                            "/plane_id.png --gt " + (dir / "small.png") + " --calib " + s +
                            "/calib.txt --json " + (dir / "m2.json"),
                        "plane labels are 160x120, the ground-truth disparity 16x12", 3}},
                      dir / "m2.json");
  r = RunCli(dir,
             "eval trajectory --gt " + s + "/poses.txt --est " + s + "/poses_kitti.txt --max-dt 1");
  EXPECT_EQ(r.code, 3) << "a single pose cannot be evaluated: " << r.out << r.err;
  r = RunCli(dir, "calib --calib " + s + "/calib.yml");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("fx 130.000000"), std::string::npos) << r.out;
}

TEST(Cli, SameInputGivesByteIdenticalOutput) {
  TempDir dir;
  const std::string args = std::string(kSmall) + " --scene corridor --frames 2";
  ASSERT_EQ(RunCli(dir, "synth --out " + (dir / "a") + " " + args).code, 0);
  ASSERT_EQ(RunCli(dir, "synth --out " + (dir / "b") + " " + args).code, 0);
  for (const char* f : {"frame_000001/left.png", "frame_000001/right.png",
                        "frame_000001/disp_left.pfm", "frame_000001/planes.json", "poses.txt"}) {
    EXPECT_EQ(Slurp(dir / (std::string("a/") + f)), Slurp(dir / (std::string("b/") + f))) << f;
  }
  const Result r = RunCli(
      dir, "eval trajectory --gt " + (dir / "a/poses.txt") + " --est " + (dir / "b/poses.txt"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("ATE   rmse 0.0000 m"), std::string::npos) << r.out;
}

TEST(Cli, PlanesWritesItsOutputsAndRefusesAnAllBlackImage) {
  TempDir dir;
  ASSERT_EQ(RunCli(dir, "synth --out " + (dir / "s") +
                            " --width 320 --height 240 --fx 250 "
                            "--supersample 1")
                .code,
            0);
  const std::string s = dir / "s";
  Result r = RunCli(dir, "planes --left " + s + "/left.png --right " + s + "/right.png --calib " +
                             s + "/calib.txt --ground-height 0.25 --out " + (dir / "p"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("floor"), std::string::npos) << r.out;
  for (const char* f : {"planes.json", "plane_id.png", "disparity.pfm", "depth.png",
                        "depth_color.png", "cloud.ply", "overlay.png", "filled.png"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / ("p/" + std::string(f)))) << f;
  }
  EXPECT_NE(r.out.find("filled (filled.png)"), std::string::npos) << r.out;
  // Same input and options: byte-identical outputs, whatever the number of threads.
  ASSERT_EQ(RunCli(dir, "planes --left " + s + "/left.png --right " + s + "/right.png --calib " +
                            s + "/calib.txt --ground-height 0.25 --threads 1 --out " + (dir / "p2"))
                .code,
            0);
  for (const char* f :
       {"planes.json", "plane_id.png", "disparity.pfm", "cloud.ply", "depth.png", "filled.png"}) {
    EXPECT_EQ(Slurp(dir / ("p/" + std::string(f))), Slurp(dir / ("p2/" + std::string(f)))) << f;
  }
  // The estimate is scored by eval against the synthetic ground truth.
  r = RunCli(dir, "eval planes --gt-planes " + s + "/planes.json --gt-labels " + s +
                      "/plane_id.png --est-planes " + (dir / "p/planes.json") + " --est-labels " +
                      (dir / "p/plane_id.png"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("floor              floor"), std::string::npos) << r.out;
  // planes.json says the ground was given; without one it is estimated, and said so.
  EXPECT_EQ(nlohmann::json::parse(Slurp(dir / "p/planes.json"))["ground"]["source"], "given");
  r = RunCli(dir, "planes --left " + s + "/left.png --right " + s + "/right.png --calib " + s +
                      "/calib.txt --out " + (dir / "e"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("ground estimated (none given)"), std::string::npos) << r.out;
  const nlohmann::json e = nlohmann::json::parse(Slurp(dir / "e/planes.json"));
  EXPECT_EQ(e["ground"]["source"], "estimated");
  EXPECT_NEAR(e["ground"]["offset_m"].get<double>(), 0.25, 0.005);
  r = RunCli(dir, "planes --left " + s + "/left.png --right " + s + "/right.png --calib " + s +
                      "/calib.txt --estimate-ground 0 --out " + (dir / "n"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(nlohmann::json::parse(Slurp(dir / "n/planes.json")).contains("ground"));
  // An all-black left image: one clear line, exit 3, no output folder.
  cv::imwrite(dir / "black.png", cv::Mat3b(240, 320, cv::Vec3b(0, 0, 0)));
  r = RunCli(dir, "planes --left " + (dir / "black.png") + " --right " + s + "/right.png --calib " +
                      s + "/calib.txt --out " + (dir / "q"));
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("black.png: planes: the left image is uniform"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "q"));
  // The same image twice: exit 3 naming both, no output folder.
  r = RunCli(dir, "planes --left " + s + "/left.png --right " + s + "/left.png --calib " + s +
                      "/calib.txt --out " + (dir / "q"));
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("left.png and " + s +
                       "/left.png: planes: the left and right images are "
                       "identical"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "q"));
  // A bad ground height is a usage error, and says what the value must be.
  r = RunCli(dir, "planes --left " + s + "/left.png --right " + s + "/right.png --calib " + s +
                      "/calib.txt --ground-height -1 --out " + (dir / "q"));
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("--ground-height: must be a finite number > 0, not -1"), std::string::npos)
      << r.err;
  // So is a ground plane with an undefined offset.
  r = RunCli(dir, "planes --left " + s + "/left.png --right " + s + "/right.png --calib " + s +
                      "/calib.txt --ground-plane 0,1,0,nan --out " + (dir / "q"));
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("--ground-plane: needs a finite, non-zero normal"), std::string::npos)
      << r.err;
  // So is a segment angle out of range: the option's name and rule, no output folder.
  r = RunCli(dir, "planes --left " + s + "/left.png --right " + s + "/right.png --calib " + s +
                      "/calib.txt --segment-angle 95 --out " + (dir / "q"));
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("BoundaryOptions.min_segment_angle_deg = 95"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "q"));
  // The region split (on by default) runs from the command line, and checks its option.
  r = RunCli(dir, "planes --left " + s + "/left.png --right " + s + "/right.png --calib " + s +
                      "/calib.txt --ground-height 0.25 --split 1 --out " + (dir / "sp"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("floor"), std::string::npos) << r.out;
  r = RunCli(dir, "planes --left " + s + "/left.png --right " + s + "/right.png --calib " + s +
                      "/calib.txt --split 1 --split-decided-share 2 --out " + (dir / "q"));
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("SplitOptions.min_decided_share = 2"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "q"));
  // So do the ground check and the contacts check.
  r = RunCli(dir, "planes --left " + s + "/left.png --right " + s + "/right.png --calib " + s +
                      "/calib.txt --ground-height 0.25 --ground-check-texture -1 --out " +
                      (dir / "q"));
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("GroundCheckOptions.max_texture = -1"), std::string::npos) << r.err;
  r = RunCli(dir, "planes --left " + s + "/left.png --right " + s + "/right.png --calib " + s +
                      "/calib.txt --ground-height 0.25 --ground-check-colour -0.5 --out " +
                      (dir / "q"));
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("GroundCheckOptions.explainer_max_chroma = -0.5"), std::string::npos)
      << r.err;
  r = RunCli(dir, "planes --left " + s + "/left.png --right " + s + "/right.png --calib " + s +
                      "/calib.txt --ground-height 0.25 --contact-edge-peak -0.5 --out " +
                      (dir / "q"));
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("PlanesOptions.ground_contact_peak_agreement_px = -0.5"), std::string::npos)
      << r.err;
  r = RunCli(dir, "planes --left " + s + "/left.png --right " + s + "/right.png --calib " + s +
                      "/calib.txt --ground-height 0.25 --contact-front -1 --out " + (dir / "q"));
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("PlanesOptions.ground_contact_max_front_px = -1"), std::string::npos)
      << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "q"));
  // And the segmentation's boundary refinement (off by default).
  r = RunCli(dir, "planes --left " + s + "/left.png --right " + s + "/right.png --calib " + s +
                      "/calib.txt --boundary-refine 6 --out " + (dir / "q"));
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("SegmentOptions.boundary_refine_passes = 6"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "q"));
  // And the line prior's test of ground contacts.
  r = RunCli(dir, "planes --left " + s + "/left.png --right " + s + "/right.png --calib " + s +
                      "/calib.txt --line-contact-rms 0 --out " + (dir / "q"));
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("LinePriorOptions.max_contact_rms_px = 0"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "q"));
  // And the split's search of other pairs.
  r = RunCli(dir, "planes --left " + s + "/left.png --right " + s + "/right.png --calib " + s +
                      "/calib.txt --split-other-pair-samples 0 --out " + (dir / "q"));
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("SplitOptions.other_pair_samples = 0"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "q"));
}

// Each bad input: one line on stderr that names the input, the documented exit code, and no
// output file.
TEST(Cli, BadInputGivesOneClearLineAndExitCode) {
  TempDir dir;
  ASSERT_EQ(RunCli(dir, std::string("synth --out ") + (dir / "s") + " " + kSmall).code, 0);
  const std::string s = dir / "s";
  const std::string json = dir / "r.json";
  {
    std::ofstream(dir / "trunc.pfm", std::ios::binary) << "Pf\n160 120\n-1\n"
                                                       << std::string(99, 'x');
    std::ofstream(dir / "zero_f.txt")
        << "cam0=[0 0 80; 0 0 60; 0 0 1]\ncam1=[0 0 80; 0 0 60; 0 0 1]\n"
           "baseline=120\n";
    std::ofstream(dir / "nan.txt") << "cam0=[nan 0 80; 0 100 60; 0 0 1]\n"
                                      "cam1=[100 0 80; 0 100 60; 0 0 1]\nbaseline=120\n";
    std::ofstream(dir / "huge.pgm", std::ios::binary) << "P5\n60000 60000\n255\n"
                                                      << std::string(64, '\0');
    std::ofstream(dir / "small.pfm", std::ios::binary) << "Pf\n2 2\n-1\n" << std::string(16, '\0');
    // The left image cut short, as an interrupted copy leaves it.
    std::ifstream in(s + "/left.png", std::ios::binary);
    const std::string png((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(dir / "cut.png", std::ios::binary) << png.substr(0, png.size() / 2);
  }
  const std::vector<Case> cases = {
      {"missing file",
       "eval disparity --gt " + (dir / "nope.pfm") + " --est " + s + "/disp_left.pfm --json " +
           json,
       "nope.pfm: no such file", 3},
      {"truncated PFM",
       "eval disparity --gt " + s + "/disp_left.pfm --est " + (dir / "trunc.pfm") + " --json " +
           json,
       "trunc.pfm: truncated PFM", 3},
      {"different sizes",
       "eval disparity --gt " + s + "/disp_left.pfm --est " + (dir / "small.pfm") + " --json " +
           json,
       "small.pfm: estimate is 2x2", 3},
      {"zero focal length", "calib --calib " + (dir / "zero_f.txt") + " --out " + json,
       "zero_f.txt: focal length fx", 3},
      {"NaN in calibration", "calib --calib " + (dir / "nan.txt") + " --out " + json,
       "nan.txt: cam0 has a non-finite value", 3},
      {"negative baseline", "calib --fx 500 --cx 10 --cy 10 --baseline -0.1 --out " + json,
       "baseline = -0.1", 3},
      {"image too large",
       "calib --fx 500 --baseline 0.1 --left " + (dir / "huge.pgm") + " --right " +
           (dir / "huge.pgm") + " --out " + json,
       "huge.pgm: image is 60000x60000", 3},
      {"image sizes differ",
       "calib --fx 500 --baseline 0.1 --left " + s + "/left.png --right " + (dir / "huge.pgm") +
           " --out " + json,
       "huge.pgm", 3},
      {"image cut short",
       "calib --fx 500 --baseline 0.1 --left " + (dir / "cut.png") + " --right " + s +
           "/right.png --out " + json,
       "cut.png: truncated PNG", 3},
      {"bad option value", "synth --out " + (dir / "x") + " --width 3", "SynthOptions.width = 3",
       2},
      {"unknown flag", "synth --out " + (dir / "x") + " --colour red", "--colour", 2},
      {"no calibration", "calib --out " + json, "no calibration", 2},
  };
  ExpectCleanFailures(dir, cases, json);
}

}  // namespace

namespace {

void WriteText(const std::string& path, const std::string& text) {
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  std::ofstream(path) << text;
}

// `range collect` -> `range calibrate` -> `range measure` on synthetic ranging views.
TEST(Cli, RangeCollectCalibrateMeasure) {
  TempDir dir;
  std::string list = "left,right,distance_m\n";
  for (const char* z : {"0.20", "0.30", "0.45", "0.70", "1.00"}) {
    const std::string out = dir / (std::string("v") + z);
    ASSERT_EQ(RunCli(dir, "synth --scene arm --object-distance " + std::string(z) +
                              " --supersample 1 --out " + out)
                  .code,
              0);
    list += std::string("v") + z + "/left.png,v" + z + "/right.png," + z + "\n";
  }
  WriteText(dir / "pairs.csv", list);
  Result r = RunCli(
      dir, "range collect --pairs " + (dir / "pairs.csv") + " --out " + (dir / "samples.csv"));
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string samples = Slurp(dir / "samples.csv");
  EXPECT_EQ(Lines(samples), 6) << samples;
  r = RunCli(
      dir, "range calibrate --samples " + (dir / "samples.csv") + " --out " + (dir / "curve.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("maximum % error"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("model: inverse"), std::string::npos) << r.out;
  r = RunCli(dir, "range calibrate --model auto --samples " + (dir / "samples.csv") + " --out " +
                      (dir / "auto.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("loo_cm"), std::string::npos) << r.out;

  const std::string v = dir / "v0.45";
  r = RunCli(dir, "range measure --left " + v + "/left.png --right " + v + "/right.png --curve " +
                      (dir / "curve.json") + " --calib " + v + "/calib.txt --out " + (dir / "m"));
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(Slurp(dir / "m/objects.json"));
  EXPECT_EQ(j["schema"], "stereoplanes.objects");
  ASSERT_GE(j["objects"].size(), 3u);
  bool target = false;
  for (const auto& o : j["objects"]) {
    if (std::abs(o["range_geometry_m"].get<double>() - 0.45) < 0.0045) {
      target = true;
      EXPECT_NEAR(o["range_curve_m"].get<double>(), 0.45, 0.0045);
    }
  }
  EXPECT_TRUE(target) << j.dump(1);
  EXPECT_FALSE(cv::imread(dir / "m/overlay.png").empty());
  // Same input, same options: byte-identical outputs.
  r = RunCli(dir, "range measure --left " + v + "/left.png --right " + v + "/right.png --curve " +
                      (dir / "curve.json") + " --calib " + v + "/calib.txt --out " + (dir / "m2"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(Slurp(dir / "m/objects.json"), Slurp(dir / "m2/objects.json"));
  EXPECT_EQ(Slurp(dir / "m/overlay.png"), Slurp(dir / "m2/overlay.png"));
}

TEST(Cli, RangeBadInput) {
  TempDir dir;
  WriteText(dir / "two.csv", "disparity_px,distance_m\n100,0.3\n50,0.6\n");
  WriteText(dir / "wavy.csv", "disparity_px,distance_m\n100,0.3\n80,0.5\n60,0.45\n40,0.8\n");
  WriteText(dir / "pairs.csv", "left,right,distance_m\nnone.png,none.png,0.5\n");
  const std::string json = dir / "c.json";
  const std::vector<Case> cases = {
      {"too few samples", "range calibrate --samples " + (dir / "two.csv") + " --out " + json,
       "2 samples are fewer than the 3 parameters of the inverse model", 3},
      {"non-monotonic", "range calibrate --samples " + (dir / "wavy.csv") + " --out " + json,
       "not monotonic", 3},
      {"missing samples", "range calibrate --samples " + (dir / "none.csv") + " --out " + json,
       "none.csv", 3},
      {"no way to range", "range measure --left a.png --right b.png --out " + (dir / "x"),
       "no way to range", 2},
      {"missing pair image", "range collect --pairs " + (dir / "pairs.csv") + " --out " + json,
       "none.png", 3},
  };
  ExpectCleanFailures(dir, cases, json);
}

}  // namespace

namespace {

TEST(Cli, PatchesFromImageAndDepth) {
  TempDir dir;
  const std::string s = dir / "s";
  ASSERT_EQ(RunCli(dir, "synth --scene corridor --texture none --out " + s + " " + kSmall).code, 0);
  Result r = RunCli(dir, "patches --image " + s + "/left.png --range " + s + "/depth.png --calib " +
                             s + "/calib.txt --out " + (dir / "p"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("ground estimated"), std::string::npos) << r.out;
  for (const char* f : {"planes.json", "plane_id.png", "depth_filled.png", "filled_mask.png",
                        "depth_color.png", "cloud.ply", "overlay.png"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / (std::string("p/") + f))) << f;
  }
  const nlohmann::json j = nlohmann::json::parse(Slurp(dir / "p/planes.json"));
  EXPECT_GE(j["planes"].size(), 4u);
  // Same input, same output.
  r = RunCli(dir, "patches --image " + s + "/left.png --range " + s + "/depth.png --calib " + s +
                      "/calib.txt --out " + (dir / "q"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(Slurp(dir / "p/planes.json"), Slurp(dir / "q/planes.json"));
  EXPECT_EQ(Slurp(dir / "p/depth_filled.png"), Slurp(dir / "q/depth_filled.png"));
  // A PFM disparity map as the range gives the same planes as the depth PNG.
  r = RunCli(dir, "patches --image " + s + "/left.png --range " + s +
                      "/disp_left.pfm --range-kind disparity --calib " + s + "/calib.txt --out " +
                      (dir / "d"));
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json jd = nlohmann::json::parse(Slurp(dir / "d/planes.json"));
  EXPECT_EQ(jd["planes"].size(), j["planes"].size());

  const std::string json = dir / "none.json";
  ASSERT_EQ(RunCli(dir, "synth --out " + (dir / "big") + " --supersample 1").code, 0);
  const cv::Size size = cv::imread(s + "/left.png").size();
  cv::imwrite(dir / "zero.png", cv::Mat1w(size, std::uint16_t{0}));
  ExpectCleanFailures(
      dir,
      {{"no valid range pixel",
        "patches --image " + s + "/left.png --range " + (dir / "zero.png") + " --calib " + s +
            "/calib.txt --out " + (dir / "x"),
        "zero.png: no valid range pixel", 3},
       {"range of another size",
        "patches --image " + s + "/left.png --range " + (dir / "big") + "/depth.png --calib " + s +
            "/calib.txt --out " + (dir / "x"),
        "differs from the image", 3},
       {"missing range",
        "patches --image " + s + "/left.png --range " + (dir / "nope.png") + " --calib " + s +
            "/calib.txt --out " + (dir / "x"),
        "nope.png", 3},
       {"bad option",
        "patches --image " + s + "/left.png --range " + s + "/depth.png --calib " + s +
            "/calib.txt --min-inliers 2 --out " + (dir / "x"),
        "min_inlier_fraction", 2},
       {"no image to segment",
        "patches --range " + s + "/depth.png --calib " + s + "/calib.txt --out " + (dir / "x"),
        "--image", 3},
       {"bad range-planes option",
        "patches --planes-from range --range " + s + "/depth.png --calib " + s +
            "/calib.txt --cell 2 --out " + (dir / "x"),
        "cell_px", 2}},
      json);
}

TEST(Cli, PatchesFromTheRangeAlone) {
  TempDir dir;
  const std::string s = dir / "s";
  ASSERT_EQ(RunCli(dir, "synth --scene corridor --texture none --out " + s + " " + kSmall).code, 0);
  // No image: the outputs are drawn on the colourised range.
  Result r = RunCli(dir, "patches --planes-from range --range " + s + "/depth.png --calib " + s +
                             "/calib.txt --cell 10 --out " + (dir / "p"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("from the range alone; ground estimated"), std::string::npos) << r.out;
  for (const char* f : {"planes.json", "plane_id.png", "depth_filled.png", "filled_mask.png",
                        "cloud.ply", "overlay.png"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / (std::string("p/") + f))) << f;
  }
  // The corridor's floor, ceiling and plain wall against the ground truth (the other wall's door
  // is 3 cm proud of it, within the default noise model's band at that depth, and tilts it).
  const nlohmann::json gt = nlohmann::json::parse(Slurp(s + "/planes.json"));
  const nlohmann::json est = nlohmann::json::parse(Slurp(dir / "p/planes.json"));
  int matched = 0;
  for (const auto& g : gt["planes"]) {
    if (g["area_px"].get<int>() < 1000) continue;
    for (const auto& e : est["planes"]) {
      double dot = 0;
      for (int k = 0; k < 3; ++k) {
        dot += g["normal_in_cam"][k].get<double>() * e["normal_in_cam"][k].get<double>();
      }
      if (dot > std::cos(0.5 * 3.14159265 / 180) &&
          std::abs(g["offset_m"].get<double>() - e["offset_m"].get<double>()) < 0.01) {
        ++matched;
        break;
      }
    }
  }
  EXPECT_GE(matched, 3);
  // With the image the same planes, and the same output twice.
  r = RunCli(dir, "patches --planes-from range --image " + s + "/left.png --range " + s +
                      "/depth.png --calib " + s + "/calib.txt --cell 10 --out " + (dir / "q"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(Slurp(dir / "p/planes.json"), Slurp(dir / "q/planes.json"));
  EXPECT_EQ(Slurp(dir / "p/depth_filled.png"), Slurp(dir / "q/depth_filled.png"));
}

}  // namespace

namespace {

// Two frames of a room (5 cm forward, 0.5 deg of yaw), patches from their depth, registered:
// the motion within 1 cm and 0.2 deg of the synthetic trajectory, the same bytes twice.
TEST(Cli, RegisterTwoViewsOfARoom) {
  TempDir dir;
  const std::string s = dir / "s";
  ASSERT_EQ(RunCli(dir, "synth --scene room --frames 2 --out " + s + " " + kSmall).code, 0);
  for (const char* k : {"0", "1"}) {
    const std::string f = s + "/frame_00000" + k;
    const Result r = RunCli(dir, "patches --image " + f + "/left.png --range " + f +
                                     "/depth.png --calib " + s + "/calib.txt --ground-height " +
                                     "0.25 --out " + (dir / (std::string("p") + k)));
    ASSERT_EQ(r.code, 0) << r.err;
  }
  const std::string args = "register --a " + (dir / "p0") + " --b " + (dir / "p1") + " --image-a " +
                           s + "/frame_000000/left.png --image-b " + s +
                           "/frame_000001/left.png --ground-height 0.25 --out ";
  Result r = RunCli(dir, args + (dir / "pose.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(Slurp(dir / "pose.json"));
  EXPECT_EQ(j["schema"], "stereoplanes.registration");
  EXPECT_EQ(j["dof"], 3);
  // The camera moved 5 cm forward (-z in the frame of the second view) and turned 0.5 deg.
  const auto t = j["b_from_a"]["translation_m"];
  EXPECT_NEAR(t[0].get<double>(), 0.0, 0.01);
  EXPECT_NEAR(t[1].get<double>(), 0.0, 0.01);
  EXPECT_NEAR(t[2].get<double>(), -0.05, 0.01);
  EXPECT_NEAR(j["rotation_deg"].get<double>(), 0.5, 0.2);
  EXPECT_LT(j["registration_error_m"].get<double>(), 0.01);
  r = RunCli(dir, args + (dir / "again.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(Slurp(dir / "pose.json"), Slurp(dir / "again.json"));
  // Without the flag, the ground the folders' planes.json carry (given to `patches` here): the
  // same 3-DOF motion.
  r = RunCli(dir, "register --a " + (dir / "p0") + " --b " + (dir / "p1") + " --image-a " + s +
                      "/frame_000000/left.png --image-b " + s + "/frame_000001/left.png --out " +
                      (dir / "folder_ground.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json jf = nlohmann::json::parse(Slurp(dir / "folder_ground.json"));
  EXPECT_EQ(jf["dof"], 3);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(jf["b_from_a"]["translation_m"][i].get<double>(), t[i].get<double>(), 1e-6);
  }
  // The photometric alignment is reported, and off with --photometric 0.
  ASSERT_TRUE(j.contains("photometric"));
  r = RunCli(dir, args + (dir / "planes_only.json") + " --photometric 0");
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json j0 = nlohmann::json::parse(Slurp(dir / "planes_only.json"));
  EXPECT_FALSE(j0["photometric"].get<bool>());
  // Without --photometric-affine the brightness transfer is the identity.
  EXPECT_EQ(j["photometric_gain"], 1.0);
  EXPECT_EQ(j["photometric_offset"], 0.0);
  // With it, on frames of one exposure, the same motion and a transfer near the identity (on
  // these small frames rendered without supersampling a gain of about 0.94: the aliased edges
  // the alignment uses lose contrast between the views, and the gain takes that up).
  r = RunCli(dir, args + (dir / "affine.json") + " --photometric-affine");
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json ja = nlohmann::json::parse(Slurp(dir / "affine.json"));
  EXPECT_NEAR(ja["photometric_gain"].get<double>(), 1.0, 0.1);
  EXPECT_NEAR(ja["photometric_offset"].get<double>(), 0.0, 12.0);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(ja["b_from_a"]["translation_m"][i].get<double>(), t[i].get<double>(), 0.002);
  }
  EXPECT_EQ(j0["photometric_points"], 0);
  // The motion just found as the predicted motion (as for the next pair of a steady robot):
  // the same motion to well under a millimetre; a file that is no pose.json is refused.
  r = RunCli(dir, args + (dir / "predicted.json") + " --predicted " + (dir / "pose.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  const auto tp = nlohmann::json::parse(Slurp(dir / "predicted.json"))["b_from_a"]["translation_m"];
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(tp[i].get<double>(), t[i].get<double>(), 5e-4);
  const std::string json = dir / "none.json";
  const std::string numeric = dir / "numeric_schema.json";
  std::ofstream(numeric) << R"({"schema": 5})";
  ExpectCleanFailures(
      dir,
      {{"predicted motion not a pose", args + json + " --predicted " + (dir / "p0/planes.json"),
        "not a registration", 3},
       {"predicted motion with a numeric schema", args + json + " --predicted " + numeric,
        "numeric_schema.json: not a registration", 3},
       {"missing view",
        "register --a " + (dir / "p0") + " --b " + (dir / "nowhere") + " --out " + json,
        "nowhere/planes.json", 3},
       {"image of another size",
        "register --a " + (dir / "p0") + " --b " + (dir / "p1") + " --image-a " + (dir / "p0") +
            "/depth_color.png --image-b " + s + "/frame_000001/right.png --min-plane 0 --out " +
            json,
        "min_plane_px", 2}},
      json);
}

}  // namespace

namespace {

// A four-frame synthetic sequence as image + depth frames: every frame registered, a trajectory
// per frame in both formats, a map whose planes are fewer than the frames' planes put together.
TEST(Cli, MapOfAnRgbdSequence) {
  TempDir dir;
  const std::string s = dir / "s";
  ASSERT_EQ(RunCli(dir, "synth --scene room --frames 4 --out " + s +
                            " --width 320 --height 240 --fx 250 --supersample 2")
                .code,
            0);
  Result r = RunCli(dir, "map --rgbd " + s + " --ground-height 0.25 --out " + (dir / "m"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("4 frames (synth layout), 4 registered"), std::string::npos) << r.out;
  const nlohmann::json j = nlohmann::json::parse(Slurp(dir / "m/map.json"));
  EXPECT_EQ(j["schema"], "stereoplanes.map");
  ASSERT_EQ(j["frames"].size(), 4u);
  // The ground given: every registration in 3 DOF (frame 0 is not registered: 0).
  for (std::size_t k = 0; k < 4; ++k) EXPECT_EQ(j["frames"][k]["dof"], k == 0 ? 0 : 3) << k;
  std::size_t seen_in_all = 0;
  for (const auto& p : j["planes"]) {
    std::set<int> frames;
    for (const auto& o : p["observations"]) frames.insert(o["frame"].get<int>());
    seen_in_all += frames.size() == 4;
    EXPECT_EQ(p["frames_seen"].get<std::size_t>(), frames.size());
    // The default share: seen in at least a quarter of the frames that had it in view.
    EXPECT_GE(4 * p["frames_seen"].get<int>(), p["frames_in_view"].get<int>()) << p["id"];
  }
  EXPECT_GE(seen_in_all, 3u) << "floor, far wall, ceiling at least";
  // Only the planes every frame saw.
  r = RunCli(dir, "map --rgbd " + s + " --ground-height 0.25 --min-frames 4 --out " + (dir / "m4"));
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json j4 = nlohmann::json::parse(Slurp(dir / "m4/map.json"));
  EXPECT_EQ(j4["planes"].size(), seen_in_all);
  for (const auto& p : j4["planes"]) EXPECT_EQ(p["frames_seen"], 4);
  EXPECT_EQ(Lines(Slurp(dir / "m/trajectory_kitti.txt")), 4);
  // The trajectory is the synthetic one (after aligning the first frames).
  r = RunCli(dir, "eval trajectory --gt " + s + "/poses.txt --est " + (dir / "m/trajectory.txt") +
                      " --align");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("poses 4"), std::string::npos) << r.out;
  const stereoplanes::io::PointCloud mesh = stereoplanes::io::ReadPly(dir / "m/map.ply");
  EXPECT_EQ(mesh.faces.size(), j["planes"].size()) << "one polygon per map plane";
  // Same input, same bytes.
  r = RunCli(dir, "map --rgbd " + s + " --ground-height 0.25 --out " + (dir / "m2"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(Slurp(dir / "m/map.json"), Slurp(dir / "m2/map.json"));
  EXPECT_EQ(Slurp(dir / "m/trajectory.txt"), Slurp(dir / "m2/trajectory.txt"));
  const std::string json = dir / "none.json";
  ExpectCleanFailures(
      dir,
      {{"no frames", "map --rgbd " + (dir / "m") + " --out " + (dir / "x"),
        "no image + depth sequence", 3},
       {"no layout", "map --out " + (dir / "x"), "--rgbd", 2},
       {"missing folder", "map --rgbd " + (dir / "nowhere") + " --out " + (dir / "x"),
        "no such folder", 3},
       {"min frames 0", "map --rgbd " + s + " --min-frames 0 --out " + (dir / "x"),
        "MapOptions.min_frames = 0", 2},
       {"seen share 2", "map --rgbd " + s + " --min-seen-share 2 --out " + (dir / "x"),
        "MapOptions.min_seen_share = 2", 2},
       {"distinct sigmas 0", "map --rgbd " + s + " --distinct-sigmas 0 --out " + (dir / "x"),
        "MapOptions.distinct_sigmas = 0", 2}},
      json);
}

}  // namespace

namespace {

// One synthetic sequence laid out as synth writes it, as a KITTI odometry sequence, as a list
// file and (image + depth) as a TUM RGB-D folder: the same frames give the same trajectory
// whatever the layout, with the layout's timestamps.
TEST(Cli, MapReadsKittiListAndTumLayouts) {
  namespace fs = std::filesystem;
  TempDir dir;
  const std::string s = dir / "s";
  ASSERT_EQ(RunCli(dir, "synth --scene room --frames 3 --out " + s +
                            " --width 320 --height 240 --fx 250 --supersample 2")
                .code,
            0);
  const std::string k = dir / "k", t = dir / "t";
  std::string list, rgb = "# colour\n", depth = "# depth\n", times;
  for (int i = 0; i < 3; ++i) {
    const std::string frame = s + "/frame_00000" + std::to_string(i);
    const std::string name = "00000" + std::to_string(i) + ".png";
    fs::create_directories(k + "/image_2");
    fs::create_directories(k + "/image_3");
    fs::copy_file(frame + "/left.png", k + "/image_2/" + name);
    fs::copy_file(frame + "/right.png", k + "/image_3/" + name);
    times += std::to_string(0.125 + 0.25 * i) + "\n";
    list += std::to_string(10 + i) + " frame_00000" + std::to_string(i) + "/left.png frame_00000" +
            std::to_string(i) + "/right.png\n";
    // TUM: depth in 1/5000 m, stamps a little apart as a real sensor's.
    fs::create_directories(t + "/rgb");
    fs::create_directories(t + "/depth");
    fs::copy_file(frame + "/left.png", t + "/rgb/" + name);
    cv::Mat d = cv::imread(frame + "/depth.png", cv::IMREAD_UNCHANGED);
    d.convertTo(d, CV_16U, 5.0);
    cv::imwrite(t + "/depth/" + name, d);
    rgb += std::to_string(100 + i) + ".000 rgb/" + name + "\n";
    depth += std::to_string(100 + i) + ".010 depth/" + name + "\n";
  }
  // Cameras 2 and 3 of a rectified pair, 12 cm apart: P3(0,3) = -fx b.
  WriteText(k + "/calib.txt",
            "P0: 250 0 159.5 0 0 250 119.5 0 0 0 1 0\nP1: 250 0 159.5 -30 0 250 119.5 0 0 0 1 0\n"
            "P2: 250 0 159.5 0 0 250 119.5 0 0 0 1 0\nP3: 250 0 159.5 -30 0 250 119.5 0 0 0 1 0\n");
  WriteText(k + "/times.txt", times);
  fs::create_directories(dir / "lr/left");
  fs::create_directories(dir / "lr/right");
  fs::copy_file(k + "/image_2/000000.png", dir / "lr/left/a.png");
  fs::copy_file(k + "/image_3/000000.png", dir / "lr/right/a.png");
  WriteText(s + "/list.txt", list);
  WriteText(t + "/rgb.txt", rgb);
  WriteText(t + "/depth.txt", depth);
  WriteText(t + "/camera-intrinsics.txt", "250 0 159.5\n0 250 119.5\n0 0 1\n");
  const std::string g = " --ground-height 0.25 --no-progress --out ";

  Result r = RunCli(dir, "map --stereo " + s + g + (dir / "ms"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("3 frames (synth layout)"), std::string::npos) << r.out;
  r = RunCli(dir, "map --stereo " + k + " --max-disparity 79" + g + (dir / "mk"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("3 frames (kitti-odometry layout)"), std::string::npos) << r.out;
  r = RunCli(dir, "map --stereo " + s + "/list.txt" + g + (dir / "ml"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("3 frames (list-file layout)"), std::string::npos) << r.out;
  // The stereo map's trajectory against the synthetic one: the frames' planes, then the images'
  // photometric alignment (no range data is passed: the planes' depth is not a measurement).
  r = RunCli(dir, "eval trajectory --gt " + s + "/poses.txt --est " + (dir / "ms/trajectory.txt") +
                      " --align");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::size_t rpe = r.out.find("RPE   translation rmse ");
  ASSERT_NE(rpe, std::string::npos) << r.out;
  EXPECT_LT(std::stod(r.out.substr(rpe + 23)), 0.001) << r.out;
  // 0.004 deg; 0.015 deg when the planes' depth was passed as range (the registration error,
  // planes against planes, then refused the photometric motion).
  const std::size_t rot = r.out.find("rotation rmse ", rpe);
  ASSERT_NE(rot, std::string::npos) << r.out;
  EXPECT_LT(std::stod(r.out.substr(rot + 14)), 0.01) << r.out;
  // Without the ground flag the frames' planes estimate it, and the registrations use it (3 DOF).
  r = RunCli(dir, "map --stereo " + s + " --no-progress --out " + (dir / "me"));
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json me = nlohmann::json::parse(Slurp(dir / "me/map.json"));
  ASSERT_EQ(me["frames"].size(), 3u);
  for (int i = 1; i < 3; ++i) EXPECT_EQ(me["frames"][i]["dof"], 3) << i;
  r = RunCli(dir, "eval trajectory --gt " + s + "/poses.txt --est " + (dir / "me/trajectory.txt") +
                      " --align");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::size_t rpe_e = r.out.find("RPE   translation rmse ");
  ASSERT_NE(rpe_e, std::string::npos) << r.out;
  EXPECT_LT(std::stod(r.out.substr(rpe_e + 23)), 0.001) << r.out;
  const std::string poses = Slurp(dir / "ms/trajectory_kitti.txt");
  EXPECT_EQ(Lines(poses), 3);
  EXPECT_EQ(Slurp(dir / "mk/trajectory_kitti.txt"), poses);
  EXPECT_EQ(Slurp(dir / "ml/trajectory_kitti.txt"), poses);
  // Timestamps from times.txt and from the list.
  EXPECT_NE(Slurp(dir / "mk/trajectory.txt").find("\n0.375 "), std::string::npos)
      << Slurp(dir / "mk/trajectory.txt");
  EXPECT_NE(Slurp(dir / "ml/trajectory.txt").find("\n12 "), std::string::npos)
      << Slurp(dir / "ml/trajectory.txt");

  r = RunCli(dir, "map --rgbd " + s + g + (dir / "rs"));
  ASSERT_EQ(r.code, 0) << r.err;
  r = RunCli(dir, "map --rgbd " + t + g + (dir / "rt"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("3 frames (tum-rgbd layout), 3 registered"), std::string::npos) << r.out;
  EXPECT_EQ(Slurp(dir / "rt/trajectory_kitti.txt"), Slurp(dir / "rs/trajectory_kitti.txt"));
  EXPECT_NE(Slurp(dir / "rt/trajectory.txt").find("\n101 "), std::string::npos)
      << Slurp(dir / "rt/trajectory.txt");

  const std::string json = dir / "none.json";
  ExpectCleanFailures(
      dir,
      {{"no range", "map --stereo " + k + g + (dir / "x"), "--max-disparity", 2},
       {"not a sequence", "map --stereo " + k + "/image_2" + g + (dir / "x"), "no stereo sequence",
        3},
       {"no calibration", "map --stereo " + (dir / "lr") + g + (dir / "x"), "no calibration", 3}},
      json);
}

}  // namespace
