// Image sequences on disk: which files make each frame, in order, with their timestamps and the
// calibration that goes with them. Only listing and parsing: the images are read by the caller.
//
// Stereo sequences (ListStereoSequence), a folder or a list file:
// - synth: frame_NNNNNN/ folders holding left.png and right.png (what `stereoplanes synth
//   --frames N` writes), calib.txt and poses.txt (timestamps) beside them;
// - KITTI odometry: image_2/ and image_3/ (colour, cameras 2 and 3) or image_0/ and image_1/
//   (grey), NNNNNN.png in both, calib.txt (P0..P3) and times.txt (seconds, one a frame);
// - left/ and right/ folders holding the same file names, calib.txt beside them if any;
// - a list file: per line "left right" or "timestamp left right" (paths relative to the list's
//   folder, '#' comments), calib.txt beside it if any.
// Image + depth sequences (ListRgbdSequence), a folder:
// - synth: frame_NNNNNN/ holding left.png and depth.png (16-bit mm);
// - 7-Scenes: frame-NNNNNN.color.png, frame-NNNNNN.depth.png (16-bit mm) and
//   camera-intrinsics.txt (the 3x3 camera matrix);
// - TUM RGB-D: rgb.txt and depth.txt ("timestamp path" lines, '#' comments); each colour image
//   is paired with the depth image nearest in time, within 0.02 s (TUM's associate.py); depth
//   PNGs hold 5000 units a metre. TUM gives no intrinsics in the folder: a camera-intrinsics.txt
//   there is used if present, otherwise the caller's calibration.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace stereoplanes::io {

enum class SequenceLayout {
  kSynth,
  kKittiOdometry,
  kLeftRightFolders,
  kListFile,
  kSevenScenes,
  kTum
};
const char* ToString(SequenceLayout layout);

struct SequenceFrame {
  std::string image;  ///< the left / colour image
  std::string right;  ///< stereo: the right image
  std::string depth;  ///< RGB-D: the depth image
  std::optional<double> timestamp_s;
};

struct Sequence {
  SequenceLayout layout = SequenceLayout::kSynth;
  std::vector<SequenceFrame> frames;
  /// A stereo calibration file that came with the sequence (calib.txt), or "".
  std::string calibration_file;
  /// For KITTI's calib.txt: the left camera of the pair (0 or 2), else -1.
  int kitti_left_camera = -1;
  /// A 3x3 camera matrix file (7-Scenes' camera-intrinsics.txt), or "".
  std::string intrinsics_file;
  /// Depth PNG units per metre: 1000 (mm), 5000 for TUM.
  double depth_units_per_m = 1000;
};

/// Error(kBadInput) naming the path when it is no sequence of these layouts, a list line is
/// malformed, or a frame's file is missing.
Sequence ListStereoSequence(const std::string& path);
Sequence ListRgbdSequence(const std::string& path);

/// The 3x3 camera matrix of a camera-intrinsics.txt (9 numbers, row-major): fx, fy, cx, cy.
/// Error(kBadInput) when it does not hold one.
struct CameraMatrix {
  double fx = 0, fy = 0, cx = 0, cy = 0;
};
CameraMatrix ReadCameraMatrix(const std::string& path);

}  // namespace stereoplanes::io
