#include "stereoplanes/io/calib_io.h"

#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include "stereoplanes/core/error.h"
#include "test_util.h"

namespace stereoplanes::io {
namespace {

using stereoplanes::testing::TempDir;

void Write(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
}

void ExpectSame(const StereoCalibration& a, const StereoCalibration& b, double tol) {
  EXPECT_NEAR(a.fx, b.fx, tol);
  EXPECT_NEAR(a.fy, b.fy, tol);
  EXPECT_NEAR(a.cx, b.cx, tol);
  EXPECT_NEAR(a.cy, b.cy, tol);
  EXPECT_NEAR(a.baseline_m, b.baseline_m, tol);
  EXPECT_NEAR(a.doffs_px, b.doffs_px, tol);
}

TEST(CalibIo, ReadsMiddlebury2014) {
  TempDir dir;
  // The calib.txt of Middlebury 2014 "Adirondack".
  Write(dir / "calib.txt",
        "cam0=[4161.221 0 1445.577; 0 4161.221 984.686; 0 0 1]\n"
        "cam1=[4161.221 0 1654.636; 0 4161.221 984.686; 0 0 1]\n"
        "doffs=209.059\nbaseline=176.252\nwidth=2880\nheight=1988\nndisp=280\nisint=0\n"
        "vmin=27\nvmax=260\ndyavg=0.000\ndymax=0.000\n");
  const CalibrationFile f = ReadCalibrationFile(dir / "calib.txt");
  EXPECT_EQ(f.format, "middlebury");
  ASSERT_TRUE(f.rectified);
  EXPECT_DOUBLE_EQ(f.rectified->fx, 4161.221);
  EXPECT_DOUBLE_EQ(f.rectified->baseline_m, 0.176252);
  EXPECT_DOUBLE_EQ(f.rectified->doffs_px, 209.059);
  EXPECT_EQ(f.rectified->ndisp, 280);
  // Round trip through the writer.
  WriteMiddleburyCalib(dir / "out.txt", *f.rectified);
  ExpectSame(ReadMiddleburyCalib(dir / "out.txt"), *f.rectified, 1e-9);
}

TEST(CalibIo, ReadsKittiOdometryAndRawAndRoundTrips) {
  TempDir dir;
  // KITTI odometry sequence 00 calib.txt (P0..P3).
  Write(dir / "calib.txt",
        "P0: 7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 0.000000000000e+00 "
        "0.000000000000e+00 7.188560000000e+02 1.852157000000e+02 0.000000000000e+00 "
        "0.000000000000e+00 0.000000000000e+00 1.000000000000e+00 0.000000000000e+00\n"
        "P1: 7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 -3.861448000000e+02 "
        "0.000000000000e+00 7.188560000000e+02 1.852157000000e+02 0.000000000000e+00 "
        "0.000000000000e+00 0.000000000000e+00 1.000000000000e+00 0.000000000000e+00\n"
        "P2: 7.188560000000e+02 0 6.071928000000e+02 4.538225000000e+01 0 7.188560000000e+02 "
        "1.852157000000e+02 -1.130887000000e-01 0 0 1 3.779761000000e-03\n"
        "P3: 7.188560000000e+02 0 6.071928000000e+02 -3.372877000000e+02 0 7.188560000000e+02 "
        "1.852157000000e+02 2.369057000000e+00 0 0 1 4.915215000000e-03\n");
  const StereoCalibration grey = ReadKittiCalib(dir / "calib.txt");
  EXPECT_NEAR(grey.baseline_m, 386.1448 / 718.856, 1e-12);
  const StereoCalibration colour = ReadKittiCalib(dir / "calib.txt", 2);
  EXPECT_NEAR(colour.baseline_m, 0.5327, 0.002);
  // KITTI raw calib_cam_to_cam.txt (2011_09_26), colour pair by default.
  Write(dir / "calib_cam_to_cam.txt",
        "calib_time: 09-Jan-2012 13:57:47\ncorner_dist: 9.950000e-02\n"
        "S_rect_02: 1.242000e+03 3.750000e+02\n"
        "P_rect_02: 7.215377e+02 0.000000e+00 6.095593e+02 4.485728e+01 0.000000e+00 "
        "7.215377e+02 1.728540e+02 2.163791e-01 0.000000e+00 0.000000e+00 1.000000e+00 "
        "2.745884e-03\n"
        "P_rect_03: 7.215377e+02 0.000000e+00 6.095593e+02 -3.395242e+02 0.000000e+00 "
        "7.215377e+02 1.728540e+02 2.199936e+00 0.000000e+00 0.000000e+00 1.000000e+00 "
        "2.729905e-03\n");
  const CalibrationFile raw = ReadCalibrationFile(dir / "calib_cam_to_cam.txt");
  EXPECT_EQ(raw.format, "kitti_raw");
  ASSERT_TRUE(raw.rectified);
  EXPECT_NEAR(raw.rectified->baseline_m, 0.532, 0.002);
  EXPECT_EQ(raw.rectified->width, 1242);
  WriteKittiCalib(dir / "out.txt", grey);
  ExpectSame(ReadKittiCalib(dir / "out.txt"), grey, 1e-9);
}

TEST(CalibIo, OpenCvRectifiedRoundTripAndRigRectification) {
  TempDir dir;
  StereoCalibration c;
  c.fx = c.fy = 700;
  c.cx = 320;
  c.cy = 240;
  c.baseline_m = 0.12;
  c.width = 640;
  c.height = 480;
  WriteOpenCvStereo(dir / "stereo.yml", c);
  const CalibrationFile f = ReadCalibrationFile(dir / "stereo.yml");
  ASSERT_TRUE(f.rectified);
  ExpectSame(*f.rectified, c, 1e-9);

  // An unrectified rig: the right camera is rotated by 2 degrees and has another focal length.
  cv::FileStorage fs(dir / "rig.xml", cv::FileStorage::WRITE);
  const cv::Matx33d k1(700, 0, 320, 0, 700, 240, 0, 0, 1), k2(690, 0, 325, 0, 690, 238, 0, 0, 1);
  cv::Matx33d r;
  cv::Rodrigues(cv::Vec3d(0.01, 0.035, -0.005), r);
  fs << "image_width" << 640 << "image_height" << 480 << "K1" << cv::Mat(k1) << "D1"
     << cv::Mat::zeros(1, 5, CV_64F) << "K2" << cv::Mat(k2) << "D2" << cv::Mat::zeros(1, 5, CV_64F)
     << "R" << cv::Mat(r) << "T" << cv::Mat(cv::Vec3d(-120, 1, 2));  // millimetres
  fs.release();
  CalibReadOptions mm;
  mm.opencv_translation_unit_m = 0.001;
  const CalibrationFile rig = ReadCalibrationFile(dir / "rig.xml", mm);
  ASSERT_TRUE(rig.rig);
  ASSERT_FALSE(rig.rectified);
  const Rectification rect = RectifyRig(*rig.rig, cv::Size(640, 480));
  EXPECT_NEAR(rect.calibration.baseline_m, cv::norm(cv::Vec3d(-0.12, 0.001, 0.002)), 1e-9);
  // A 3D point seen by both original cameras lands on the same rectified row, and the remap
  // tables send its rectified pixels back to where the original cameras saw it.
  for (const cv::Vec3d& x : {cv::Vec3d(0.3, -0.2, 2.0), cv::Vec3d(-0.5, 0.4, 3.5)}) {
    const cv::Vec3d xl = rect.R1 * x;
    const cv::Vec3d pl = rect.P1 * cv::Vec4d(xl[0], xl[1], xl[2], 1);
    const cv::Vec3d pr = rect.P2 * cv::Vec4d(xl[0], xl[1], xl[2], 1);
    const cv::Point2d ul(pl[0] / pl[2], pl[1] / pl[2]), ur(pr[0] / pr[2], pr[1] / pr[2]);
    EXPECT_NEAR(ul.y, ur.y, 1e-9);
    const cv::Vec3d ol = k1 * x;
    const cv::Vec3d xr = r * x + cv::Vec3d(-0.12, 0.001, 0.002);
    const cv::Vec3d orr = k2 * xr;
    const auto map_at = [](const cv::Mat& mx, const cv::Mat& my, cv::Point2d p) {
      const int u = static_cast<int>(std::lround(p.x)), v = static_cast<int>(std::lround(p.y));
      return cv::Point2d(mx.at<float>(v, u), my.at<float>(v, u));
    };
    const cv::Point2d back_l = map_at(rect.map_left_x, rect.map_left_y, ul);
    const cv::Point2d back_r = map_at(rect.map_right_x, rect.map_right_y, ur);
    EXPECT_LT(cv::norm(back_l - cv::Point2d(ol[0] / ol[2], ol[1] / ol[2])), 1.0);
    EXPECT_LT(cv::norm(back_r - cv::Point2d(orr[0] / orr[2], orr[1] / orr[2])), 1.0);
  }
}

TEST(CalibIo, BadFilesNameTheProblem) {
  TempDir dir;
  Write(dir / "zero.txt",
        "cam0=[0 0 10; 0 0 10; 0 0 1]\ncam1=[0 0 10; 0 0 10; 0 0 1]\n"
        "baseline=100\n");
  try {
    ReadCalibrationFile(dir / "zero.txt");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    EXPECT_NE(std::string(e.what()).find("focal length"), std::string::npos) << e.what();
  }
  Write(dir / "neg.txt",
        "cam0=[500 0 10; 0 500 10; 0 0 1]\ncam1=[500 0 10; 0 500 10; 0 0 1]\n"
        "baseline=-100\n");
  EXPECT_THROW(ReadCalibrationFile(dir / "neg.txt"), Error);
  Write(dir / "nan.txt",
        "cam0=[nan 0 10; 0 500 10; 0 0 1]\ncam1=[500 0 10; 0 500 10; 0 0 1]\n"
        "baseline=100\n");
  EXPECT_THROW(ReadCalibrationFile(dir / "nan.txt"), Error);
  Write(dir / "short.txt", "cam0=[500 0 10; 0 500 10]\ncam1=[500 0 10; 0 500 10; 0 0 1]\n");
  EXPECT_THROW(ReadCalibrationFile(dir / "short.txt"), Error);
  Write(dir / "what.txt", "hello\n");
  EXPECT_THROW(ReadCalibrationFile(dir / "what.txt"), Error);
  EXPECT_THROW(ReadCalibrationFile(dir / "missing.txt"), Error);
}

}  // namespace
}  // namespace stereoplanes::io
