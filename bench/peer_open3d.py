#!/usr/bin/python3
"""Frame-to-frame registration against Open3D's point-to-plane ICP (issue 4's peer figure).

    /usr/bin/python3 bench/peer_open3d.py [--cli build/apps/stereoplanes] [--frames 30]
        [--work out/peer_open3d]

Needs Debian's python3-open3d, python3-opencv and python3-numpy (scripts/install-deps.sh --peers).
For each synthetic RGB-D sequence of `stereoplanes synth` (640x480, fx 500, robot-height camera,
5 cm forward and 0.5 deg of yaw a frame; a textured room and a textureless corridor) both methods
register each frame to the previous one from the exact rendered depth:
- stereoplanes: `stereoplanes map --rgbd` (per frame: planar patches from the image's
  segmentation or, `--planes-from range`, from the depth alone; plane-based registration), with
  the ground the robot knows and without it (then `patches` estimates each frame's ground from its
  range; the row says the degrees of freedom the registrations had: 3 with a ground in both
  frames, else 6);
- Open3D 0.16: the depth back-projected, a 2 cm voxel grid, normals (radius 10 cm, 30 neighbours),
  point-to-plane ICP (5 cm correspondence distance, 50 iterations, from the identity), one thread.
Per sequence: the mean and largest translation (mm) and rotation (deg) error of the frame-to-frame
motions against the true ones, the chained trajectory's final drift as a share of its length, and
the time a frame takes (stereoplanes: the whole `map` run over the frames, image and depth reading
and plane extraction included; Open3D: back-projection, voxel grid, normals and ICP, reading not
included). Both run in this process's machine, one thread, in the same run: compare the ratio.
"""
import argparse
import json
import os
import subprocess
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

try:
    import cv2  # noqa: E402
    import open3d as o3d  # noqa: E402
except ImportError as e:  # pragma: no cover
    sys.exit(f"peer_open3d: {e}: install python3-open3d and python3-opencv "
             "(scripts/install-deps.sh --peers)")


def quat_to_matrix(qx, qy, qz, qw):
    n = np.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    x, y, z, w = qx / n, qy / n, qz / n, qw / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def read_tum(path):
    poses = []
    with open(path) as f:
        for line in f:
            line = line.split("#")[0].split()
            if len(line) != 8:
                continue
            v = [float(t) for t in line]
            T = np.eye(4)
            T[:3, :3] = quat_to_matrix(*v[4:8])
            T[:3, 3] = v[1:4]
            poses.append(T)
    return poses


def read_intrinsics(calib_txt):
    with open(calib_txt) as f:
        for line in f:
            if line.startswith("cam0="):
                m = line.split("=", 1)[1].replace("[", "").replace("]", "").replace(";", " ")
                k = [float(t) for t in m.split()]
                return k[0], k[4], k[2], k[5]
    raise SystemExit(f"{calib_txt}: no cam0")


def motion_errors(gt, est):
    """Per consecutive pair: translation error (m) and rotation error (deg) of the motion."""
    errs = []
    for k in range(len(gt) - 1):
        rel_gt = np.linalg.inv(gt[k]) @ gt[k + 1]
        rel_est = np.linalg.inv(est[k]) @ est[k + 1]
        d = np.linalg.inv(rel_gt) @ rel_est
        angle = np.degrees(np.arccos(np.clip((np.trace(d[:3, :3]) - 1) / 2, -1, 1)))
        errs.append((np.linalg.norm(d[:3, 3]), angle))
    return errs


def drift(gt, est):
    g = [np.linalg.inv(gt[0]) @ T for T in gt]
    e = [np.linalg.inv(est[0]) @ T for T in est]
    length = sum(np.linalg.norm(g[k + 1][:3, 3] - g[k][:3, 3]) for k in range(len(g) - 1))
    return np.linalg.norm(e[-1][:3, 3] - g[-1][:3, 3]) / length if length > 0 else float("nan")


def open3d_sequence(seq, frames, intr):
    w, h = 640, 480
    fx, fy, cx, cy = intr
    cam = o3d.camera.PinholeCameraIntrinsic(w, h, fx, fy, cx, cy)
    clouds, times = [], []
    est = [np.eye(4)]
    for k in range(frames):
        depth = cv2.imread(os.path.join(seq, f"frame_{k:06d}", "depth.png"), cv2.IMREAD_UNCHANGED)
        t0 = time.perf_counter()
        pcd = o3d.geometry.PointCloud.create_from_depth_image(
            o3d.geometry.Image(depth), cam, depth_scale=1000.0, depth_trunc=20.0)
        pcd = pcd.voxel_down_sample(0.02)
        pcd.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=0.1, max_nn=30))
        if clouds:
            reg = o3d.pipelines.registration.registration_icp(
                pcd, clouds[-1], 0.05, np.eye(4),
                o3d.pipelines.registration.TransformationEstimationPointToPlane(),
                o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=50))
            est.append(est[-1] @ reg.transformation)  # prev_from_cur
        times.append(time.perf_counter() - t0)
        clouds = [pcd]
    return est, float(np.median(times[1:]))


def ours_sequence(cli, seq, frames, out, ground, source):
    cmd = [cli, "--threads", "1", "map", "--rgbd", seq, "--frames", str(frames), "--no-progress",
           "--planes-from", source, "--out", out]
    if ground:
        cmd += ["--ground-height", "0.25"]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    elapsed = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)}: {r.stderr.strip()}")
    # The degrees of freedom the registrations had: without a given ground, `patches` estimates
    # it from the range, and a frame pair with both grounds registers in 3 DOF.
    with open(os.path.join(out, "map.json")) as f:
        dofs = sorted({fr["dof"] for fr in json.load(f)["frames"] if fr["frame"] > 0})
    return read_tum(os.path.join(out, "trajectory.txt")), elapsed / frames, "/".join(map(str, dofs))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cli", default="build/apps/stereoplanes")
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--work", default="out/peer_open3d")
    a = ap.parse_args()
    if not os.access(a.cli, os.X_OK):
        sys.exit(f"peer_open3d: {a.cli}: not an executable (make build first)")
    os.makedirs(a.work, exist_ok=True)
    print(f"{a.frames} frames a sequence, 640x480, exact depth; frame-to-frame motion errors")
    print(f"{'sequence':<15} {'method':<42} {'mean mm':>8} {'max mm':>8} {'mean deg':>9} "
          f"{'max deg':>8} {'drift %':>8} {'ms/frame':>9}")
    for scene, texture in (("room", "mixed"), ("corridor", "none")):
        seq = os.path.join(a.work, f"{scene}_{texture}")
        if not os.path.exists(os.path.join(seq, "poses.txt")):
            subprocess.run([a.cli, "synth", "--scene", scene, "--texture", texture, "--frames",
                            str(a.frames), "--out", seq], check=True, capture_output=True)
        gt = read_tum(os.path.join(seq, "poses.txt"))[: a.frames]
        intr = read_intrinsics(os.path.join(seq, "calib.txt"))
        rows = []
        for source in ("image", "range"):
            for ground in (True, False):
                est, ms, dof = ours_sequence(
                    a.cli, seq, a.frames,
                    os.path.join(a.work, f"map_{scene}_{source}_{int(ground)}"), ground, source)
                given = "ground given" if ground else "no ground"
                rows.append((f"stereoplanes {source}, {given} ({dof} DOF)", est, ms))
        est, sec = open3d_sequence(seq, a.frames, intr)
        rows.append(("Open3D point-to-plane ICP", est, sec))
        for name, est, sec in rows:
            e = np.array(motion_errors(gt, est))
            print(f"{scene + '/' + texture:<15} {name:<42} {1000 * e[:, 0].mean():8.2f} "
                  f"{1000 * e[:, 0].max():8.2f} {e[:, 1].mean():9.3f} {e[:, 1].max():8.3f} "
                  f"{100 * drift(gt, est):8.2f} {1000 * sec:9.1f}")


if __name__ == "__main__":
    main()
