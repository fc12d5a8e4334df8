#!/usr/bin/env python3
# Adapted from /work/shared/peers/bench_pybullet_render.py (the shared peer benchmarks; shared/ is
# read-only in CI). Changes: the box house is read from $BOX_HOUSE, results go to
# $PEER_RESULTS_DIR (default ./results), and one more case is timed: the gvln `groundingvln` rig,
# 3 x 320x256, HFOV 60 deg, yaw +60/0/-60 (left | front | right), pitch $PITCH_DOWN_DEG (default 0),
# stitched into 960x256 with np.concatenate ("stitched_gvln" in the JSON; pose 0 of it is saved to
# pybullet_stitched_gvln_pose0.npz with rgb, depth_m (z-distance, metres) and seg).
"""pybullet DIRECT + ER_TINY_RENDERER RGB+depth+segmentation throughput on box_house.json.

Timed unit ("frame") = one p.getCameraImage(w, h, view, proj, shadow=0,
renderer=ER_TINY_RENDERER) call with segmentation on (default flags).  pybullet
is built with numpy, so the call already returns numpy arrays (rgba uint8 HxWx4,
depth float32 HxW non-linear [0,1], seg int32 HxW); that copy is inside the timing.
Variant "+post": also converts depth to metres and copies rgb[..., :3].
View/projection matrices are precomputed outside the timing.
"Stitched" = 3 calls at 320x240 (yaw -90, 0, +90 around a pose) + np.concatenate
of rgb/depth/seg along width into 960x240.
Poses cycle through the 50 scene camera_poses; each timed run = FRAMES (default 100) frames
(or stitched observations); median/min/max over RUNS runs after WARMUP frames.
"""
import json, math, os, platform, statistics, sys, time
import numpy as np
import pybullet as p

HERE = os.path.dirname(os.path.abspath(__file__))
BOX_HOUSE = os.environ.get("BOX_HOUSE", os.path.join(HERE, "../../../scenes/data/box_house.json"))
OUT_DIR = os.environ.get("PEER_RESULTS_DIR", os.path.join(HERE, "results"))
PITCH_DOWN_DEG = float(os.environ.get("PITCH_DOWN_DEG", 0.0))
RUNS, FRAMES, WARMUP = int(os.environ.get("RUNS", 5)), int(os.environ.get("FRAMES", 100)), 10
RES = [(128, 128), (256, 256), (320, 240)]


def load_scene(path):
    scene = json.load(open(path))
    for b in scene["boxes"]:
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=b["half_extents"])
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=b["half_extents"],
                                  rgbaColor=b["rgb"] + [1.0])
        p.createMultiBody(0, col, vis, basePosition=b["center"])
    return scene


def matrices(scene, w, h, yaw_offsets=(0.0,)):
    cam = scene["camera"]
    hfov = math.radians(cam["hfov_deg"])
    vfov = math.degrees(2 * math.atan(math.tan(hfov / 2) * h / w))
    proj = p.computeProjectionMatrixFOV(vfov, w / h, cam["near"], cam["far"])
    views = []
    for ps in scene["camera_poses"]:
        per = []
        for off in yaw_offsets:
            yaw = math.radians(ps["yaw_deg"] + off)
            eye = [ps["x"], ps["y"], ps["z"]]
            tgt = [eye[0] + math.cos(yaw), eye[1] + math.sin(yaw), eye[2]]
            per.append(p.computeViewMatrix(eye, tgt, [0, 0, 1]))
        views.append(per)
    return proj, views


def gvln_matrices(scene, w, h, hfov_deg, yaw_offsets, pitch_down_deg):
    """View matrices of a rigid camera head: panels yawed about the head's up axis, the head
    pitched down about the base's left axis (gvln CameraMount convention; pitch 0 = level)."""
    cam = scene["camera"]
    hfov = math.radians(hfov_deg)
    vfov = math.degrees(2 * math.atan(math.tan(hfov / 2) * h / w))
    proj = p.computeProjectionMatrixFOV(vfov, w / h, cam["near"], cam["far"])
    pt = math.radians(pitch_down_deg)
    views = []
    for ps in scene["camera_poses"]:
        per = []
        yaw0 = math.radians(ps["yaw_deg"])
        eye = [ps["x"], ps["y"], ps["z"]]
        for off in yaw_offsets:
            o = math.radians(off)
            # forward and up in the base frame (x forward, y left, z up), then rotated by the heading
            fb = (math.cos(o) * math.cos(pt), math.sin(o), -math.cos(o) * math.sin(pt))
            ub = (math.sin(pt), 0.0, math.cos(pt))
            rot = lambda v: (v[0] * math.cos(yaw0) - v[1] * math.sin(yaw0),
                             v[0] * math.sin(yaw0) + v[1] * math.cos(yaw0), v[2])
            f, u = rot(fb), rot(ub)
            per.append(p.computeViewMatrix(eye, [eye[i] + f[i] for i in range(3)], list(u)))
        views.append(per)
    return proj, views


def render(w, h, view, proj):
    return p.getCameraImage(w, h, view, proj, shadow=0, renderer=p.ER_TINY_RENDERER)


def post(img, near, far):
    _, _, rgba, zbuf, seg = img
    rgb = np.ascontiguousarray(rgba[..., :3])
    depth = far * near / (far - (far - near) * zbuf)
    return rgb, depth, seg


def timed(fn, n):
    t0 = time.perf_counter()
    for i in range(n):
        fn(i)
    return n / (time.perf_counter() - t0)


def stats(xs):
    return {"min": min(xs), "median": statistics.median(xs), "max": max(xs), "runs": xs}


def main():
    p.connect(p.DIRECT)
    scene = load_scene(BOX_HOUSE)
    near, far = scene["camera"]["near"], scene["camera"]["far"]
    out = {"tool": "pybullet", "version": p.getAPIVersion(), "numpy": p.isNumpyEnabled(),
           "python": platform.python_version(), "results": []}
    try:
        import importlib.metadata as md
        out["version"] = md.version("pybullet")
    except Exception:
        pass
    for w, h in RES:
        proj, views = matrices(scene, w, h)
        img = render(w, h, views[0][0], proj)
        assert isinstance(img[2], np.ndarray) and img[2].shape == (h, w, 4), type(img[2])
        assert img[4].shape == (h, w)
        for i in range(WARMUP):
            render(w, h, views[i % 50][0], proj)
        for variant in ("call", "call+post"):
            if variant == "call":
                fn = lambda i: render(w, h, views[i % 50][0], proj)
            else:
                fn = lambda i: post(render(w, h, views[i % 50][0], proj), near, far)
            fps = [timed(fn, FRAMES) for _ in range(RUNS)]
            r = {"work": f"RGB+depth+seg ({variant})", "res": f"{w}x{h}", "unit": "frames/s", **stats(fps)}
            out["results"].append(r)
            print(json.dumps({k: r[k] for k in ("work", "res", "min", "median", "max")}), flush=True)
    # stitched 3-camera observation at 320x240
    w, h = 320, 240
    proj, views = matrices(scene, w, h, yaw_offsets=(-90.0, 0.0, 90.0))

    def stitched(i):
        imgs = [render(w, h, v, proj) for v in views[i % 50]]
        return (np.concatenate([im[2] for im in imgs], axis=1),
                np.concatenate([im[3] for im in imgs], axis=1),
                np.concatenate([im[4] for im in imgs], axis=1))
    for i in range(WARMUP):
        stitched(i)
    assert stitched(0)[0].shape == (240, 960, 4)
    fps = [timed(stitched, FRAMES) for _ in range(RUNS)]
    r = {"work": "stitched 3 cams yaw -90/0/+90, RGB+depth+seg, concat", "res": "3x320x240",
         "unit": "obs/s", **stats(fps)}
    out["results"].append(r)
    print(json.dumps({k: r[k] for k in ("work", "res", "min", "median", "max")}), flush=True)
    # the gvln groundingvln rig: 3 x 320x256, HFOV 60, yaw +60/0/-60 -> left | front | right
    w, h = 320, 256
    proj, views = gvln_matrices(scene, w, h, 60.0, (60.0, 0.0, -60.0), PITCH_DOWN_DEG)

    def stitched_gvln(i):
        imgs = [render(w, h, v, proj) for v in views[i % 50]]
        return (np.concatenate([im[2] for im in imgs], axis=1),
                np.concatenate([im[3] for im in imgs], axis=1),
                np.concatenate([im[4] for im in imgs], axis=1))
    for i in range(WARMUP):
        stitched_gvln(i)
    assert stitched_gvln(0)[0].shape == (256, 960, 4)
    fps = [timed(stitched_gvln, FRAMES) for _ in range(RUNS)]
    r = {"work": "stitched_gvln: 3 cams yaw +60/0/-60 HFOV 60, RGB+depth+seg, concat", "res": "3x320x256",
         "case": "stitched_gvln", "hfov_deg": 60.0, "yaw_offsets_deg": [60.0, 0.0, -60.0],
         "pitch_down_deg": PITCH_DOWN_DEG, "unit": "obs/s", **stats(fps)}
    out["results"].append(r)
    print(json.dumps({k: r[k] for k in ("work", "res", "min", "median", "max")}), flush=True)
    os.makedirs(OUT_DIR, exist_ok=True)
    rgba0, zbuf0, seg0 = stitched_gvln(0)
    np.savez_compressed(os.path.join(OUT_DIR, "pybullet_stitched_gvln_pose0.npz"), rgb=rgba0[..., :3],
                        depth_m=near * far / (far - (far - near) * zbuf0), seg=seg0)
    # save one sample frame for visual checking
    _, _, rgba, zbuf, seg = render(320, 240, matrices(scene, 320, 240)[1][0][0],
                                   matrices(scene, 320, 240)[0])
    os.makedirs(OUT_DIR, exist_ok=True)
    np.savez_compressed(os.path.join(OUT_DIR, "pybullet_pose0_320x240.npz"),
                        rgb=rgba[..., :3], depth_m=far * near / (far - (far - near) * zbuf), seg=seg)
    out["runs_per_case"], out["frames_per_run"], out["warmup_frames"] = RUNS, FRAMES, WARMUP
    json.dump(out, open(os.path.join(OUT_DIR, "pybullet_render.json"), "w"), indent=1)
    p.disconnect()


if __name__ == "__main__":
    main()
