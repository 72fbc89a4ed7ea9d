// stereoplanes planes: the planar stereo pipeline on a rectified (or rectifiable) pair.
#include <cmath>
#include <cstdio>
#include <memory>

#include "cli_common.h"
#include "commands.h"
#include "stereoplanes/core/error.h"
#include "stereoplanes/io/calib_io.h"
#include "stereoplanes/io/disparity_io.h"
#include "stereoplanes/io/image_io.h"
#include "stereoplanes/planes/planes.h"

namespace stereoplanes::cli {
namespace {

struct PlanesFlags {
  std::string left, right, out, segment = "graph";
  GroundFlags ground;
  int min_disparity = 0, max_disparity = -1;
  CalibFlags calib;
  planes::PlanesOptions options;
};

int Run(PlanesFlags& f) {
  StereoPair pair = LoadPair(f.left, f.right, f.calib, true);
  planes::PlanesInput in;
  in.left = pair.left;
  in.right = pair.right;
  in.calibration = *pair.calibration;
  in.ground_in_cam = f.ground.Get();
  match::MatchOptions& mo = f.options.match;
  mo.min_disparity_px = f.min_disparity;
  if (f.max_disparity >= 0) {
    mo.max_disparity_px = f.max_disparity;
  } else if (in.calibration.ndisp > 0) {
    mo.max_disparity_px = f.min_disparity + in.calibration.ndisp - 1;
  } else {
    ThrowInvalidArgument("no disparity range: give --max-disparity (the calibration has no ndisp)");
  }
  f.options.segment.method = f.segment == "meanshift" ? segment::SegmentMethod::kMeanShift
                                                      : segment::SegmentMethod::kGraph;
  f.options.Check();

  planes::PlanesResult r;
  try {
    r = planes::EstimatePlanes(in, f.options);
  } catch (const Error& e) {
    // Name the file behind a problem with the left image, or both.
    if (e.kind() == ErrorKind::kBadInput &&
        std::string(e.what()).find("left image") != std::string::npos) {
      ThrowBadInput(f.left + ": " + e.what());
    }
    if (e.kind() == ErrorKind::kBadInput &&
        std::string(e.what()).find("images are identical") != std::string::npos) {
      ThrowBadInput(f.left + " and " + f.right + ": " + e.what());
    }
    throw;
  }

  EnsureDirectory(f.out);
  io::WritePfm(Join(f.out, "disparity.pfm"), r.disparity_px);
  io::WriteDepthPngMm(Join(f.out, "depth.png"), r.depth_m);
  io::WriteImage(Join(f.out, "filled.png"), r.filled);
  WritePlanarOutputs(f.out, in.left, r.segmentation, r.scene, r.depth_m, in.calibration);

  std::printf("%zu regions, %zu interest points (%d reliable matches), %zu planes, %zu relations\n",
              r.segmentation.regions.size(), r.boundaries.points.size(), r.reliable_matches,
              r.scene.planes.size(), r.scene.relations.size());
  std::printf(
      "dense maps: %.1f %% of the pixels on a plane, %.1f %% moved off it by the detail, "
      "%.1f %% filled (filled.png)\n",
      100.0 * cv::countNonZero(r.scene.plane_labels >= 0) / r.filled.total(),
      100.0 * cv::countNonZero(r.detail_moved) / r.filled.total(),
      100.0 * cv::countNonZero(r.filled) / r.filled.total());
  if (r.ground_estimated && r.ground_in_cam) {
    const Plane& g = *r.ground_in_cam;
    std::printf(
        "ground estimated (none given) on %zu regions: normal (%.3f, %.3f, %.3f) +- %.2f deg, "
        "camera %.3f m above it\n",
        r.ground_estimate_regions.size(), g.normal.x(), g.normal.y(), g.normal.z(),
        r.ground_normal_sigma_deg, g.offset_m);
  }
  if (r.gain_bias.pixels > 0) {
    const match::GainBias& g = r.gain_bias;
    std::printf(
        "right camera response (B G R) = gain x + bias: gain %.3f %.3f %.3f, bias %.1f "
        "%.1f %.1f (from %ld %s)\n",
        g.gain[0], g.gain[1], g.gain[2], g.bias[0], g.bias[1], g.bias[2], g.pixels,
        r.gain_bias_from_planes ? "pixels under the regions' first planes" : "ground pixels");
  }
  PrintPlaneTable(r.scene, static_cast<long>(in.left.total()));
  PrintTimings(r.timings, f.out);
  return kExitOk;
}

}  // namespace

void AddPlanesCommand(CLI::App& app, std::function<int()>* run) {
  auto f = std::make_shared<PlanesFlags>();
  CLI::App* c = app.add_subcommand("planes",
                                   "planar surfaces, their relations and dense depth "
                                   "from a stereo pair (seed 000)");
  planes::PlanesOptions& o = f->options;
  c->add_option("--left", f->left, "left (reference) image")->required();
  c->add_option("--right", f->right, "right image")->required();
  c->add_option("--out", f->out, "output folder")->required();
  f->calib.Add(*c);
  f->ground.Add(*c);
  c->add_option("--min-disparity", f->min_disparity, "search range start, px")
      ->capture_default_str();
  c->add_option("--max-disparity", f->max_disparity,
                "search range end, px (default: min + the calibration's ndisp - 1)");
  c->add_option("--segment", f->segment, "graph (fast default) or meanshift (the paper's)")
      ->check(CLI::IsMember({"graph", "meanshift"}))
      ->capture_default_str();
  c->add_option("--graph-k", o.segment.graph_k, "graph segmentation scale")->capture_default_str();
  c->add_option("--min-region", o.segment.min_region_px, "smallest region, px")
      ->capture_default_str();
  c->add_option("--segment-angle", o.boundary.min_segment_angle_deg,
                "boundary segments steeper than this get points along them, degrees")
      ->capture_default_str();
  c->add_option("--min-hole-perimeter", o.boundary.min_hole_perimeter_px,
                "the outline of a hole in a region (an object standing on a table) gets points "
                "when at least this long, px")
      ->capture_default_str();
  c->add_option("--max-confidence", o.match.max_confidence_ratio,
                "largest SAD1/SAD2 of a reliable match")
      ->capture_default_str();
  c->add_option("--estimate-ground", o.ground_estimate.enabled,
                "without a ground plane given, estimate it: the largest surface within "
                "--ground-tilt of the camera's up, from the regions' first planes")
      ->capture_default_str();
  c->add_option("--ground-tilt", o.ground_estimate.max_tilt_deg,
                "largest angle of an estimated ground to the camera's up (image -y), degrees")
      ->capture_default_str();
  c->add_option("--ground-sad", o.match.ground_max_mean_sad,
                "largest mean SAD of a ground region, grey levels")
      ->capture_default_str();
  c->add_option("--ground-check", o.ground_check.enabled,
                "with a ground plane, a ground region whose own edges stand in front of it is not "
                "ground (a uniform face passes --ground-sad under any plane)")
      ->capture_default_str();
  c->add_option("--ground-check-explained", o.ground_check.fit_with_explained,
                "the check also fits a region's points in front with those its neighbours' "
                "planes explain, when some are unexplained (a box front meeting its sides)")
      ->capture_default_str();
  c->add_option("--ground-check-agreeing", o.ground_check.fit_with_agreeing,
                "... and, when that plane does not stand, with those that agree with the ground "
                "too (a face's contact line lies on it)")
      ->capture_default_str();
  c->add_option("--ground-check-texture", o.ground_check.max_texture,
                "only ground regions with at most this horizontal texture are checked, grey "
                "levels summed over channels")
      ->capture_default_str();
  c->add_option("--ground-check-texture-off-colour", o.ground_check.max_texture_off_colour,
                "... and those not of the largest ground region's colour (--ground-check-colour-"
                "gap from it) up to this texture")
      ->capture_default_str();
  c->add_option("--ground-check-colour", o.ground_check.explainer_max_chroma,
                "... or when a neighbour's plane explains its points in front and it has that "
                "neighbour's colour (chromaticity within this, L1; 0 = off), not the ground's "
                "(--ground-check-colour-gap from it)")
      ->capture_default_str();
  c->add_option("--ground-check-colour-gap", o.ground_check.ground_min_chroma,
                "the least chromaticity difference (L1) from the largest ground region")
      ->capture_default_str();
  c->add_option("--inlier-px", o.fit.inlier_threshold_px, "RANSAC inlier threshold, px")
      ->capture_default_str();
  c->add_option("--ransac-iterations", o.fit.iterations, "RANSAC samples per region, at most")
      ->capture_default_str();
  c->add_option("--ransac-confidence", o.fit.adaptive_confidence,
                "RANSAC stops once a sample of the best plane's inliers alone was drawn with this "
                "probability, after --ransac-min-iterations (0 = every sample)")
      ->capture_default_str();
  c->add_option("--ransac-min-iterations", o.fit.min_iterations, "... samples")
      ->capture_default_str();
  c->add_option("--seed", o.fit.seed, "RANSAC seed")->capture_default_str();
  c->add_option("--compensate-gain", o.match.compensate_gain,
                "map the right image into the left camera's response (estimated on the "
                "ground before matching, or without one under the regions' first planes before "
                "the re-match)")
      ->capture_default_str();
  c->add_option("--cost-cache-mib", o.match.cost_cache_mib,
                "memory per thread for the local match's SAD cost rows, MiB (less = slower, "
                "same result)")
      ->capture_default_str();
  c->add_option("--behind-penalty", o.fit.behind_penalty,
                "RANSAC vote lost per point behind a plane, in tickets (0 = the paper's vote)")
      ->capture_default_str();
  c->add_option("--contact-front-penalty", o.fit.contact_front_penalty,
                "... and per ground contact in front of it (the plane would pass under the "
                "floor), times the contact's tickets")
      ->capture_default_str();
  c->add_option("--fit-range-margin", o.fit_range_margin_px,
                "planes stay within the search range widened by this, px")
      ->capture_default_str();
  c->add_option("--sigma-min-match", o.normal_sigma_min_match_px,
                "the reported normal uncertainty takes the matches' noise as at least this, px")
      ->capture_default_str();
  c->add_option("--sigma-min-contact", o.normal_sigma_min_contact_px,
                "... and the ground contacts' as at least this, px")
      ->capture_default_str();
  c->add_option("--max-extrapolation", o.max_extrapolation_depth_ratio,
                "a pixel takes its plane's depth only up to this times the plane's farthest "
                "supporting point (0 = no limit)")
      ->capture_default_str();
  c->add_option("--max-strip", o.segment.max_strip_thickness_px,
                "regions thinner than this are edge strips, dissolved (0 = off), px")
      ->capture_default_str();
  c->add_option("--region-cost", o.merge.max_region_cost,
                "largest mean SAD of a region under a plane that explains it (its own, or a "
                "neighbour's it adopts), grey levels")
      ->capture_default_str();
  c->add_option(
       "--own-region-cost", o.merge.max_own_region_cost,
       "largest mean SAD of a region under its own plane when no neighbour's plane "
       "explains it within --region-cost, grey levels (at most --region-cost: no fallback)")
      ->capture_default_str();
  c->add_option("--own-cost-rise", o.merge.own_plane_min_cost_rise,
                "... when shifting that plane by --own-shift either way raises the cost by this "
                "factor at least")
      ->capture_default_str();
  c->add_option("--own-shift", o.merge.own_plane_shift_px, "the disparity shift of that test, px")
      ->capture_default_str();
  c->add_option("--own-depth-ratio", o.merge.own_plane_exempt_depth_ratio,
                "... or, without that test, when the plane's depth over the region's box varies "
                "by at most this factor (1: the test for every fallback)")
      ->capture_default_str();
  c->add_option("--merge-disparity", o.merge.max_disparity_difference_px,
                "largest disparity difference of merged planes, px")
      ->capture_default_str();
  c->add_option("--fragment-chroma", o.merge.fragment_max_chroma,
                "adjacent regions of one colour under shading (mean chromaticities within this, "
                "L1) merge when the plane of the one with twice the points explains the other's "
                "points: a shaded surface cut into bands (0 = off)")
      ->capture_default_str();
  c->add_option("--fragment-edge-factor", o.merge.fragment_edge_factor,
                "... and they meet without an edge: the colour step across their boundary at "
                "most this times the larger step between neighbouring pixels inside either ...")
      ->capture_default_str();
  c->add_option("--fragment-edge-slack", o.merge.fragment_edge_slack,
                "... plus this, grey levels summed over channels")
      ->capture_default_str();
  c->add_option("--merge-angle", o.merge.max_angle_deg, "largest normal angle of merged planes")
      ->capture_default_str();
  c->add_option("--split", o.split.enabled,
                "a region holding a second surface (its points off the region's plane agree on "
                "another, backed by its pixels) is split in two and both parts fitted again")
      ->capture_default_str();
  c->add_option("--split-min-points", o.split.min_points,
                "... when at least this many of its points lie on the second surface's plane")
      ->capture_default_str();
  c->add_option("--split-min-part", o.split.min_part_px, "... and either part has this many px")
      ->capture_default_str();
  c->add_option("--split-decided-share", o.split.min_decided_share,
                "... when at least this share of the second part's pixels is decided by their "
                "matching costs (0-1)")
      ->capture_default_str();
  c->add_option("--split-cut-step", o.split.min_cut_step_px,
                "... and, where the parts meet, their planes differ by this (an occlusion step, "
                "px) or meet at an angle (a crease)")
      ->capture_default_str();
  c->add_option("--split-crease", o.split.min_crease_deg, "... of at least this, degrees")
      ->capture_default_str();
  c->add_option("--split-other-pair", o.split.other_pair,
                "points in front of their region's plane may be two surfaces standing on it (two "
                "faces of a box on a table): the pair of planes of random point triples that "
                "covers the most points is tried")
      ->capture_default_str();
  c->add_option("--split-other-pair-samples", o.split.other_pair_samples,
                "... drawing this many triples")
      ->capture_default_str();
  c->add_option("--split-other-pair-parallel", o.split.other_pair_parallel_deg,
                "... a tie goes to that pair when it meets at more than --split-other-pair-crease "
                "degrees and the pair with the region's plane is parallel within this (their "
                "disparity gradients' directions, degrees)")
      ->capture_default_str();
  c->add_option("--split-other-pair-crease", o.split.other_pair_crease_deg, "... (see above)")
      ->capture_default_str();
  c->add_option("--split-crease-cut", o.split.crease_cut,
                "... and such a pair's pixels the costs leave undecided are cut along the line "
                "where the two planes meet")
      ->capture_default_str();
  c->add_option("--split-hull-isolation", o.split.hull_isolation_px,
                "... leaving out of the first surface's hull a seed with no other within this "
                "many pixels (0 = none)")
      ->capture_default_str();
  c->add_option("--level-split", o.split.level_split,
                "with a ground plane, a region whose points off its upright plane lie along a "
                "level line is split without the pixels' backing, the rest level through that "
                "line (a table's underside and a leg of its colour)")
      ->capture_default_str();
  c->add_option("--level-split-tilt", o.split.level_split_max_tilt_deg,
                "... when the region's plane is within this of upright, degrees")
      ->capture_default_str();
  c->add_option("--level-split-seeds", o.split.level_split_min_seed_share,
                "... and the level part holds at least this share of the line's points (0-1)")
      ->capture_default_str();
  c->add_option("--level-split-points", o.split.level_split_min_points,
                "... a level line found among the region's points when it has at least this many "
                "(the second look, when the region's plane finds no second surface)")
      ->capture_default_str();
  c->add_option("--level-split-margin", o.split.level_split_front_margin_px,
                "... points in front of the region's plane farther than this from its inliers' "
                "box (px) not counting as an occluder's edge")
      ->capture_default_str();
  c->add_option("--level-unreliable", o.split.level_from_unreliable,
                "with a ground plane, the level plane most of a region's matches off its upright "
                "plane agree on, reliable or not, is split off where the pixels decide it (a "
                "textured table underside seen at a grazing angle)")
      ->capture_default_str();
  c->add_option("--level-unreliable-points", o.split.level_unreliable_min_points,
                "... when at least this many matches agree on it")
      ->capture_default_str();
  c->add_option("--level-unreliable-radius", o.split.level_unreliable_neighbour_radius_px,
                "... unless most of them lie within this of a neighbour whose plane is that level "
                "plane there (the crease it shares with the region), px")
      ->capture_default_str();
  c->add_option("--level-unreliable-cost-ratio", o.split.level_unreliable_max_cost_ratio,
                "... and when the part's mean colour SAD under the level plane is at most this "
                "times the rest's under the region's plane")
      ->capture_default_str();
  c->add_option("--line-prior", o.line_prior.enabled,
                "planes seen along one image line only take the orientation of a parallel (or "
                "perpendicular) well-constrained plane, or of gravity, that contains the line")
      ->capture_default_str();
  c->add_option("--line-spread", o.line_prior.max_spread_px,
                "a plane is seen along a line when its points spread less than this across it, px")
      ->capture_default_str();
  c->add_option("--line-point-chi2", o.line_prior.max_point_chi2,
                "... and a point adds at most this to the chi-square of an orientation's fit to "
                "the line's points (outliers)")
      ->capture_default_str();
  c->add_option("--line-contact-rms", o.line_prior.max_contact_rms_px,
                "... and its ground contacts (left out of its fit) rule out the orientations "
                "that leave them off by more than this RMS disparity, px, or twice the best's")
      ->capture_default_str();
  c->add_option("--line-contact-fit-points", o.line_prior.contact_fit_min_points,
                "... and at least this many of them turn it about its line themselves (the "
                "`contact` orientation) ...")
      ->capture_default_str();
  c->add_option("--line-contact-fit-rms", o.line_prior.contact_fit_min_rms_px,
                "... when the chosen orientation leaves them more than this RMS off, px ...")
      ->capture_default_str();
  c->add_option("--line-contact-fit-factor", o.line_prior.contact_fit_factor,
                "... and more than this many times the RMS of the plane through the line that "
                "fits them")
      ->capture_default_str();
  c->add_option("--contact-weight", o.ground_contact_weight,
                "with a ground plane, a region's bottom edge above the ground joins its fit at "
                "the ground's disparity with these tickets a point (0 = off)")
      ->capture_default_str();
  c->add_option("--contact-step", o.ground_contact_step_px, "... a point every this many columns")
      ->capture_default_str();
  c->add_option("--contact-front", o.ground_contact_max_front_px,
                "... except where one of the region's own matches within --contact-radius lies "
                "this far in front of the ground, px (0 = keep every contact)")
      ->capture_default_str();
  c->add_option("--contact-radius", o.ground_contact_radius_px, "... px")->capture_default_str();
  c->add_option("--contact-edge-contrast", o.ground_contact_edge_contrast,
                "... placed at the sub-pixel colour edge where both sides are uniform and differ "
                "by this (grey levels; 0 = at the pixel edge)")
      ->capture_default_str();
  c->add_option("--contact-edge-shift", o.ground_contact_max_edge_shift_px,
                "... when that edge is within this many px of the region's pixel edge")
      ->capture_default_str();
  c->add_option("--contact-edge-peak", o.ground_contact_peak_agreement_px,
                "... or at the peak of the column's colour steps (a textured ground) when the "
                "colour edge is not within this many px of it (0 = the colour edge alone)")
      ->capture_default_str();
  c->add_option("--ownership-radius", o.ownership.radius_px,
                "a region's boundary point that a neighbour within this many px explains is "
                "left out of its second fit when that neighbour lies in front of the region's "
                "plane fitted without such points (0 = off)")
      ->capture_default_str();
  c->add_option("--ownership-margin", o.ownership.front_margin_px,
                "... in front by more than this, px")
      ->capture_default_str();
  c->add_option("--ownership-behind", o.ownership.behind_margin_px,
                "... or where every neighbour explaining it lies more than this behind that "
                "plane, px: a surface seen past the region, whose texture its window caught "
                "(0 = off)")
      ->capture_default_str();
  c->add_option("--ownership-credit", o.ownership.occluded_credit,
                "... the region's first plane judges instead when it accounts for more points: "
                "on it, or a suspect whose neighbour is in front of it, counted this share "
                "(0 = the plane without the suspects always judges)")
      ->capture_default_str();
  c->add_option("--ownership-leave-one-out", o.ownership.leave_one_out,
                "... and when the points besides the suspects give no plane (an occluder's edge "
                "and creases all round), each neighbour explaining enough points is judged by the "
                "plane of the others, one occluder at most")
      ->capture_default_str();
  c->add_option("--silhouette", o.silhouette.enabled,
                "a region's points along its right silhouette that lie behind the plane of its "
                "other points, with its neighbour there farther still (a side face's far edge seen "
                "by the right camera), are left out and its plane refitted on the others")
      ->capture_default_str();
  c->add_option("--silhouette-behind", o.silhouette.behind_px,
                "... behind that plane by more than this, px, the neighbour by more than "
                "--silhouette-farther")
      ->capture_default_str();
  c->add_option("--silhouette-farther", o.silhouette.farther_px, "... px")->capture_default_str();
  c->add_option("--silhouette-sigma", o.silhouette.max_normal_sigma_deg,
                "... when that plane's normal is known within this, degrees")
      ->capture_default_str();
  c->add_option("--silhouette-gain", o.silhouette.min_gain_share,
                "... and it explains at least this share of the other points' tickets that the "
                "region's plane does not, and the pixels better")
      ->capture_default_str();
  c->add_option("--silhouette-behind-share", o.silhouette.max_behind_share,
                "... and puts at most this share of the other matches' tickets behind it beyond "
                "those behind the region's plane")
      ->capture_default_str();
  c->add_option("--silhouette-radius", o.silhouette.radius_px,
                "... a point is on the right silhouette when the other regions' pixels within "
                "this many px lie to its right")
      ->capture_default_str();
  c->add_option("--silhouette-points", o.silhouette.min_points,
                "... at least this many of them, and half, past it")
      ->capture_default_str();
  c->add_option("--silhouette-others", o.silhouette.min_others,
                "... at least this many other points, spread at least --silhouette-spread px "
                "across their main direction")
      ->capture_default_str();
  c->add_option("--silhouette-spread", o.silhouette.min_others_spread_px, "... px")
      ->capture_default_str();
  c->add_option("--right-view-tolerance", o.right_view_tolerance_px,
                "a boundary point that a nearer neighbour hides from the right camera by this "
                "many px is left out of its region's second fit (0 = off)")
      ->capture_default_str();
  c->add_option("--boundary-refine", o.segment.boundary_refine_passes,
                "passes giving a region's boundary pixel to the neighbour whose pixels around it "
                "it resembles (0 = off; 1 helps an arm over a table, docs/BENCHMARKS.md)")
      ->capture_default_str();
  c->add_option("--rematch-equiangular", o.match.rematch_equiangular,
                "the re-match's sub-pixel offset from the equiangular line (else the parabola)")
      ->capture_default_str();
  c->add_option("--occluder-radius", o.line_prior.occluder_radius_px,
                "a plane drawn through its own edge and a neighbour's edge within this many px "
                "tries the planes along its own edge with the neighbour in front or behind "
                "(0 = off)")
      ->capture_default_str();
  c->add_option("--occluder-cost", o.line_prior.occluder_cost_factor,
                "... and takes one when its mean SAD is at most this times the fit's")
      ->capture_default_str();
  c->add_option("--occluder-t-junction", o.line_prior.occluder_t_junction,
                "... or about as low, where the neighbour's contour runs on past the end of the "
                "shared edge (a T-junction: the neighbour in front)")
      ->capture_default_str();
  c->add_option("--gravity-snap", o.line_prior.gravity_snap_deg,
                "with a ground plane, a plane within this many degrees of vertical or level takes "
                "exactly that orientation when its points allow it (0 = off)")
      ->capture_default_str();
  c->add_option("--gravity-snap-chi2", o.line_prior.gravity_snap_max_chi2,
                "... allowing its points' chi-square to rise by at most this")
      ->capture_default_str();
  c->add_option("--gravity-snap-chi2-per-point", o.line_prior.gravity_snap_chi2_per_point,
                "... or by this many times its number of points, whichever is larger")
      ->capture_default_str();
  c->add_option("--support-share", o.line_prior.support_min_share,
                "without a ground plane, the largest plane, when it covers at least this share of "
                "the image, stands in for gravity in the snap: parallel or perpendicular to it "
                "(0 = off)")
      ->capture_default_str();
  c->add_option(
       "--manhattan-snap", o.line_prior.manhattan_snap_deg,
       "... and a vertical one within this many degrees of parallel or perpendicular to "
       "the largest vertical plane takes that azimuth too (0 = off; a single frame's planes "
       "gain, registration across frames loses)")
      ->capture_default_str();
  c->add_option("--refine-iterations", o.refine.iterations,
                "photometric plane refinement steps (0 = off)")
      ->capture_default_str();
  c->add_option("--min-plane", o.min_plane_px, "smallest plane kept, px")->capture_default_str();
  c->add_option("--join-small", o.join_small_planes,
                "a smaller plane's regions take the adjacent kept plane that explains their pixels "
                "best within --region-cost (else they keep no depth)")
      ->capture_default_str();
  c->add_option(
       "--plane-choice", o.plane_choice.enabled,
       "pixels of a plane of confidence below --plane-choice-confidence may take an "
       "adjacent plane whose window cost is lower by --plane-choice-gain (dense maps only)")
      ->capture_default_str();
  c->add_option("--plane-choice-confidence", o.plane_choice.max_confidence,
                "planes below this confidence let their pixels choose, (0, 1]")
      ->capture_default_str();
  c->add_option("--plane-choice-gain", o.plane_choice.min_improvement,
                "least fall of a pixel's window cost to take an adjacent plane")
      ->capture_default_str();
  c->add_option("--fill-holes", o.fill_holes,
                "pixels of no plane take the farther of the nearest plane pixels along their row "
                "(marked in filled.png; the detail then searches around it)")
      ->capture_default_str();
  c->add_option("--detail", o.detail.enabled,
                "per-pixel detail along the planes for disparity.pfm and depth.png: each pixel "
                "searches --detail-radius px either side of its plane (the planes do not change)")
      ->capture_default_str();
  c->add_option("--detail-radius", o.detail.radius_px,
                "offsets searched either side of a pixel's plane, px, [1, 7]")
      ->capture_default_str();
  c->add_option("--detail-window", o.detail.window_px,
                "side of the window over which a pixel's costs are averaged (within its plane), "
                "odd, px")
      ->capture_default_str();
  c->add_option("--detail-p1", o.detail.p1, "semi-global penalty for a one-pixel change")
      ->capture_default_str();
  c->add_option("--detail-p2", o.detail.p2, "semi-global penalty for a larger change")
      ->capture_default_str();
  c->add_option("--detail-prior", o.detail.offset_penalty,
                "cost added per pixel of offset from the plane")
      ->capture_default_str();
  c->add_option("--detail-min-gain", o.detail.min_improvement,
                "a pixel moves only where its window's cost falls by at least this")
      ->capture_default_str();
  c->add_option("--detail-min-texture", o.detail.min_texture,
                "pixels whose window's mean |horizontal gradient| is below this take no part "
                "(0 = all)")
      ->capture_default_str();
  c->add_option("--detail-max-relative", o.detail_max_relative_offset,
                "a move is kept within this fraction of the plane's disparity from infinity")
      ->capture_default_str();
  c->add_option("--min-plane-disparity", o.min_plane_disparity_px,
                "smallest disparity from infinity of a plane kept (at its pixels' centroid), px")
      ->capture_default_str();
  c->callback([f, run] { *run = [f] { return RunGuarded("planes", [&] { Run(*f); }); }; });
}

}  // namespace stereoplanes::cli
