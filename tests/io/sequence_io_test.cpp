#include "stereoplanes/io/sequence_io.h"

#include <filesystem>
#include <fstream>
#include <functional>

#include <gtest/gtest.h>

#include "stereoplanes/core/error.h"
#include "test_util.h"

namespace stereoplanes::io {
namespace {

using stereoplanes::testing::TempDir;
namespace fs = std::filesystem;

void Touch(const std::string& path, const std::string& content = "") {
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream(path) << content;
}

// The error names the input and says what is wrong.
void ExpectBadInput(const std::function<void()>& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no error, expected one with '" << needle << "'";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(SequenceIo, KittiOdometryPrefersTheColourPairAndReadsTimes) {
  TempDir dir;
  for (const char* cam : {"image_0", "image_1", "image_2", "image_3"}) {
    for (const char* n : {"000001.png", "000000.png", "000002.png"})
      Touch(dir / (std::string(cam) + "/" + n));
  }
  Touch(dir / "calib.txt", "P0: 1 0 0 0 0 1 0 0 0 0 1 0\n");
  Touch(dir / "times.txt", "0.000000e+00\n1.036840e-01\n2.073690e-01\n");
  const Sequence s = ListStereoSequence(dir.str());
  EXPECT_EQ(s.layout, SequenceLayout::kKittiOdometry);
  ASSERT_EQ(s.frames.size(), 3u);
  EXPECT_EQ(s.frames[0].image, dir / "image_2/000000.png");
  EXPECT_EQ(s.frames[2].right, dir / "image_3/000002.png");
  EXPECT_EQ(s.kitti_left_camera, 2);
  EXPECT_EQ(s.calibration_file, dir / "calib.txt");
  ASSERT_TRUE(s.frames[1].timestamp_s);
  EXPECT_DOUBLE_EQ(*s.frames[1].timestamp_s, 0.103684);
  // Grey only: cameras 0 and 1; a right image missing is an error naming it.
  fs::remove_all(dir / "image_2");
  fs::remove_all(dir / "image_3");
  EXPECT_EQ(ListStereoSequence(dir.str()).kitti_left_camera, 0);
  fs::remove(dir / "image_1/000001.png");
  ExpectBadInput([&] { ListStereoSequence(dir.str()); }, "image_1/000001.png");
}

TEST(SequenceIo, LeftRightFoldersAndListFiles) {
  TempDir dir;
  for (const char* n : {"b.png", "a.png", "notes.txt"}) {
    Touch(dir / (std::string("left/") + n));
    Touch(dir / (std::string("right/") + n));
  }
  Sequence s = ListStereoSequence(dir.str());
  EXPECT_EQ(s.layout, SequenceLayout::kLeftRightFolders);
  ASSERT_EQ(s.frames.size(), 2u) << "images only";
  EXPECT_EQ(s.frames[0].image, dir / "left/a.png");
  EXPECT_EQ(s.frames[0].right, dir / "right/a.png");
  EXPECT_TRUE(s.calibration_file.empty());
  EXPECT_FALSE(s.frames[0].timestamp_s);

  Touch(dir / "calib.txt");
  Touch(dir / "list.txt", "# pairs\n10.5 left/b.png right/b.png\n\n11.0 left/a.png " +
                              (dir / "right/a.png") + "  # absolute\n");
  s = ListStereoSequence(dir / "list.txt");
  EXPECT_EQ(s.layout, SequenceLayout::kListFile);
  ASSERT_EQ(s.frames.size(), 2u);
  EXPECT_EQ(s.frames[0].image, dir / "left/b.png") << "in the list's order, relative to it";
  EXPECT_EQ(s.frames[1].right, dir / "right/a.png");
  EXPECT_DOUBLE_EQ(*s.frames[1].timestamp_s, 11.0);
  EXPECT_EQ(s.calibration_file, dir / "calib.txt");

  Touch(dir / "bad.txt", "left/a.png right/a.png\nleft/a.png\n");
  ExpectBadInput([&] { ListStereoSequence(dir / "bad.txt"); }, "bad.txt:2");
  Touch(dir / "gone.txt", "left/a.png right/zzz.png\n");
  ExpectBadInput([&] { ListStereoSequence(dir / "gone.txt"); }, "right/zzz.png");
  ExpectBadInput([&] { ListStereoSequence(dir / "nowhere"); }, "nowhere");
  ExpectBadInput([&] { ListStereoSequence(dir / "left"); }, "no stereo sequence");
}

TEST(SequenceIo, SynthFramesWithTheirTimestamps) {
  TempDir dir;
  for (const char* f : {"frame_000000", "frame_000001"}) {
    Touch(dir / (std::string(f) + "/left.png"));
    Touch(dir / (std::string(f) + "/right.png"));
    Touch(dir / (std::string(f) + "/depth.png"));
  }
  Touch(dir / "calib.txt");
  Touch(dir / "poses.txt", "0.0 0 0 0 0 0 0 1\n0.1 0 0 0.05 0 0 0 1\n");
  const Sequence st = ListStereoSequence(dir.str());
  EXPECT_EQ(st.layout, SequenceLayout::kSynth);
  ASSERT_EQ(st.frames.size(), 2u);
  EXPECT_EQ(st.frames[1].right, dir / "frame_000001/right.png");
  EXPECT_DOUBLE_EQ(*st.frames[1].timestamp_s, 0.1);
  const Sequence rg = ListRgbdSequence(dir.str());
  EXPECT_EQ(rg.frames[1].depth, dir / "frame_000001/depth.png");
  EXPECT_EQ(rg.depth_units_per_m, 1000);
}

TEST(SequenceIo, SevenScenesFramesAndIntrinsics) {
  TempDir dir;
  for (const char* f : {"frame-000001", "frame-000000"}) {
    Touch(dir / (std::string(f) + ".color.png"));
    Touch(dir / (std::string(f) + ".depth.png"));
    Touch(dir / (std::string(f) + ".pose.txt"));
  }
  Touch(dir / "camera-intrinsics.txt", "5.85e+02 0 3.2e+02\n0 5.85e+02 2.4e+02\n0 0 1\n");
  const Sequence s = ListRgbdSequence(dir.str());
  EXPECT_EQ(s.layout, SequenceLayout::kSevenScenes);
  ASSERT_EQ(s.frames.size(), 2u);
  EXPECT_EQ(s.frames[0].depth, dir / "frame-000000.depth.png");
  const CameraMatrix k = ReadCameraMatrix(s.intrinsics_file);
  EXPECT_DOUBLE_EQ(k.fx, 585);
  EXPECT_DOUBLE_EQ(k.cy, 240);
  Touch(dir / "skewed.txt", "585 1 320\n0 585 240\n0 0 1\n");
  ExpectBadInput([&] { ReadCameraMatrix(dir / "skewed.txt"); }, "skewed.txt");
  fs::remove(dir / "frame-000001.depth.png");
  ExpectBadInput([&] { ListRgbdSequence(dir.str()); }, "frame-000001.color.png");
}

// TUM's associate.py: pairs within 0.02 s, the closest first, each depth image used once; colour
// images without depth left out; depth in 1/5000 m.
TEST(SequenceIo, TumRgbdAssociatesColourAndDepthByTime) {
  TempDir dir;
  Touch(dir / "rgb.txt",
        "# color images\n# file: 'x.bag'\n# timestamp filename\n"
        "1305031102.175304 rgb/1305031102.175304.png\n"
        "1305031102.211214 rgb/1305031102.211214.png\n"
        "1305031102.243211 rgb/1305031102.243211.png\n"
        "1305031102.275326 rgb/1305031102.275326.png\n");
  Touch(dir / "depth.txt",
        "# depth maps\n"
        "1305031102.160407 depth/1305031102.160407.png\n"    // 0.0149 s from the first colour
        "1305031102.228000 depth/1305031102.228000.png\n"    // 0.0168 / 0.0152 from 2nd / 3rd
        "1305031102.316000 depth/1305031102.316000.png\n");  // 0.041 s from the last: none
  for (const char* n :
       {"rgb/1305031102.175304.png", "rgb/1305031102.211214.png", "rgb/1305031102.243211.png",
        "rgb/1305031102.275326.png", "depth/1305031102.160407.png", "depth/1305031102.228000.png",
        "depth/1305031102.316000.png"}) {
    Touch(dir / n);
  }
  const Sequence s = ListRgbdSequence(dir.str());
  EXPECT_EQ(s.layout, SequenceLayout::kTum);
  EXPECT_EQ(s.depth_units_per_m, 5000);
  ASSERT_EQ(s.frames.size(), 2u);
  EXPECT_EQ(s.frames[0].image, dir / "rgb/1305031102.175304.png");
  EXPECT_EQ(s.frames[0].depth, dir / "depth/1305031102.160407.png");
  EXPECT_EQ(s.frames[1].image, dir / "rgb/1305031102.243211.png") << "the closer of two colours";
  EXPECT_EQ(s.frames[1].depth, dir / "depth/1305031102.228000.png");
  EXPECT_DOUBLE_EQ(*s.frames[1].timestamp_s, 1305031102.243211);
  EXPECT_TRUE(s.intrinsics_file.empty());
  Touch(dir / "depth.txt", "1305031102.160407\n");
  ExpectBadInput([&] { ListRgbdSequence(dir.str()); }, "depth.txt:1");
}

}  // namespace
}  // namespace stereoplanes::io
