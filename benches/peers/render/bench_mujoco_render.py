#!/usr/bin/env python3
# Adapted from /work/shared/peers/bench_mujoco_render.py (the shared peer benchmarks; shared/ is
# read-only in CI). Changes: the box house is read from $BOX_HOUSE, results go to
# $PEER_RESULTS_DIR (default ./results), and one more case is timed per offsamples setting: the gvln
# `groundingvln` rig, 3 x 320x256, HFOV 60 deg, yaw +60/0/-60 (left | front | right), stitched into
# 960x256 with np.concatenate ("stitched_gvln" in the JSON; lowlevel path: update_scene + mjr_render +
# one mjr_readPixels(rgb, depth) + a seg render() per panel). A free mjvCamera cannot roll, so a
# nonzero $PITCH_DOWN_DEG is applied per camera as elevation (not gvln's rigid-head pitch); the
# comparison case is pitch 0 (the default), where both conventions coincide.
"""MuJoCo offscreen rendering (MUJOCO_GL=osmesa by default) on box_house.json.

Scene: every box is a static world <geom type="box"> with the JSON half-extents
and rgb (contype=conaffinity=0: rendering only).  Camera: mjvCamera FREE with
lookat = eye + forward, distance 1, azimuth = yaw_deg, elevation 0; fovy set from
HFOV 90 deg and the aspect; near 0.05 m, far 20 m (vis.map.znear/zfar * stat.extent=1).
mj_forward is called once (static scene); update_scene is INSIDE the timing.

Modes (each timed unit = 1 observation; a run = FRAMES (default 300) units, 5 runs):
  rgb / depth / seg : update_scene + one mujoco.Renderer.render() in that mode
                      (render() = mjr_render + mjr_readPixels + flipud + new numpy
                      array; depth is converted to metres, seg to (objid, objtype)).
  rgb+depth+seg     : update_scene once + 3 render() calls (the Python Renderer
                      API needs one full render pass per output).
  lowlevel rgb+d+seg: update_scene + mjr_render + one mjr_readPixels(rgb, depth)
                      (raw non-linear depth, no flip) + a seg pass via render().
Runs with the model default vis.quality.offsamples=4 (MSAA) and with 0.
Env: MUJOCO_GL (default osmesa), LP_NUM_THREADS is reported (llvmpipe threads).
"""
import os
os.environ.setdefault("MUJOCO_GL", "osmesa")
import json, math, platform, statistics, sys, time
import numpy as np
import mujoco

HERE = os.path.dirname(os.path.abspath(__file__))
BOX_HOUSE = os.environ.get("BOX_HOUSE", os.path.join(HERE, "../../../scenes/data/box_house.json"))
OUT_DIR = os.environ.get("PEER_RESULTS_DIR", os.path.join(HERE, "results"))
PITCH_DOWN_DEG = float(os.environ.get("PITCH_DOWN_DEG", 0.0))
RUNS, FRAMES, WARMUP = int(os.environ.get("RUNS", 5)), int(os.environ.get("FRAMES", 300)), 10
RES = [(128, 128), (256, 256), (320, 240)]


def mjcf(scene, offsamples):
    cam = scene["camera"]
    geoms = "\n".join(
        f'    <geom name="b{b["id"]}" type="box" pos="{" ".join(map(str, b["center"]))}" '
        f'size="{" ".join(map(str, b["half_extents"]))}" rgba="{" ".join(map(str, b["rgb"]))} 1" '
        f'contype="0" conaffinity="0"/>' for b in scene["boxes"])
    return f"""<mujoco model="box_house_render">
  <statistic extent="1" center="6 5 1.3"/>
  <visual>
    <global offwidth="640" offheight="480"/>
    <quality offsamples="{offsamples}"/>
    <map znear="{cam['near']}" zfar="{cam['far']}"/>
  </visual>
  <worldbody>
{geoms}
  </worldbody>
</mujoco>"""


def make_cams(scene):
    cams = []
    for ps in scene["camera_poses"]:
        c = mujoco.MjvCamera()
        c.type = mujoco.mjtCamera.mjCAMERA_FREE
        yaw = math.radians(ps["yaw_deg"])
        c.lookat[:] = [ps["x"] + math.cos(yaw), ps["y"] + math.sin(yaw), ps["z"]]
        c.distance, c.azimuth, c.elevation = 1.0, ps["yaw_deg"], 0.0
        cams.append(c)
    return cams


def make_gvln_cams(scene, yaw_offsets, pitch_down_deg):
    """Per pose, one free camera per panel (left | front | right order)."""
    out = []
    for ps in scene["camera_poses"]:
        per = []
        for off in yaw_offsets:
            c = mujoco.MjvCamera()
            c.type = mujoco.mjtCamera.mjCAMERA_FREE
            yaw, el = math.radians(ps["yaw_deg"] + off), math.radians(-pitch_down_deg)
            c.lookat[:] = [ps["x"] + math.cos(yaw) * math.cos(el), ps["y"] + math.sin(yaw) * math.cos(el),
                           ps["z"] + math.sin(el)]
            c.distance, c.azimuth, c.elevation = 1.0, ps["yaw_deg"] + off, -pitch_down_deg
            per.append(c)
        out.append(per)
    return out


def bench_gvln_stitched(model, data, scene, offsamples, out):
    w, h = 320, 256
    model.vis.global_.fovy = math.degrees(2 * math.atan(math.tan(math.radians(30.0)) * h / w))
    r = mujoco.Renderer(model, height=h, width=w)
    cams = make_gvln_cams(scene, (60.0, 0.0, -60.0), PITCH_DOWN_DEG)
    rgb_bufs = [np.empty((h, w, 3), np.uint8) for _ in range(3)]
    dep_bufs = [np.empty((h, w), np.float32) for _ in range(3)]

    def stitched(i):
        segs = []
        for k, c in enumerate(cams[i % 50]):
            r.update_scene(data, camera=c)
            r._gl_context.make_current()
            mujoco.mjr_render(r._rect, r._scene, r._mjr_context)
            mujoco.mjr_readPixels(rgb_bufs[k], dep_bufs[k], r._rect, r._mjr_context)
            r.enable_segmentation_rendering(); segs.append(r.render()); r.disable_segmentation_rendering()
        return (np.concatenate(rgb_bufs, axis=1), np.concatenate(dep_bufs, axis=1),
                np.concatenate(segs, axis=1))
    for i in range(WARMUP):
        stitched(i)
    assert stitched(0)[0].shape == (256, 960, 3)
    fps = [timed(stitched, FRAMES) for _ in range(RUNS)]
    res = {"work": f"stitched_gvln: 3 cams yaw +60/0/-60 HFOV 60, lowlevel rgb+depth(1 pass)+seg, concat, "
                   f"offsamples={offsamples}", "res": "3x320x256", "case": "stitched_gvln",
           "offsamples": offsamples, "hfov_deg": 60.0, "yaw_offsets_deg": [60.0, 0.0, -60.0],
           "pitch_down_deg": PITCH_DOWN_DEG, "unit": "obs/s", **stats(fps)}
    out["results"].append(res)
    print(json.dumps({k: res[k] for k in ("work", "res", "min", "median", "max")}), flush=True)
    r.close()


def stats(xs):
    return {"min": min(xs), "median": statistics.median(xs), "max": max(xs), "runs": xs}


def timed(fn, n):
    t0 = time.perf_counter()
    for i in range(n):
        fn(i)
    return n / (time.perf_counter() - t0)


def gl_renderer_string():
    try:
        from OpenGL import GL
        return GL.glGetString(GL.GL_RENDERER).decode(), GL.glGetString(GL.GL_VERSION).decode()
    except Exception as e:  # noqa
        return repr(e), ""


def bench(scene, offsamples, out, sample=False):
    model = mujoco.MjModel.from_xml_string(mjcf(scene, offsamples))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    cams = make_cams(scene)
    hfov = math.radians(scene["camera"]["hfov_deg"])
    for w, h in RES:
        model.vis.global_.fovy = math.degrees(2 * math.atan(math.tan(hfov / 2) * h / w))
        r = mujoco.Renderer(model, height=h, width=w)
        if "gl" not in out:
            r._gl_context.make_current()
            out["gl"] = gl_renderer_string()
        rgb_buf = np.empty((h, w, 3), np.uint8)
        dep_buf = np.empty((h, w), np.float32)

        def one(i, mode):
            r.update_scene(data, camera=cams[i % 50])
            if mode == "depth":
                r.enable_depth_rendering()
            elif mode == "seg":
                r.enable_segmentation_rendering()
            x = r.render()
            r.disable_depth_rendering(); r.disable_segmentation_rendering()
            return x

        def full(i):
            r.update_scene(data, camera=cams[i % 50])
            rgb = r.render()
            r.enable_depth_rendering(); d = r.render(); r.disable_depth_rendering()
            r.enable_segmentation_rendering(); s = r.render(); r.disable_segmentation_rendering()
            return rgb, d, s

        def lowlevel(i):
            r.update_scene(data, camera=cams[i % 50])
            r._gl_context.make_current()
            mujoco.mjr_render(r._rect, r._scene, r._mjr_context)
            mujoco.mjr_readPixels(rgb_buf, dep_buf, r._rect, r._mjr_context)
            r.enable_segmentation_rendering(); s = r.render(); r.disable_segmentation_rendering()
            return rgb_buf, dep_buf, s

        works = [("rgb+depth+seg (3 render() passes)", full), ("lowlevel rgb+depth(1 pass)+seg", lowlevel)]
        if offsamples == 4:
            works = [("rgb only", lambda i: one(i, "rgb")), ("depth only", lambda i: one(i, "depth")),
                     ("seg only", lambda i: one(i, "seg"))] + works
        for name, fn in works:
            for i in range(WARMUP):
                fn(i)
            fps = [timed(fn, FRAMES) for _ in range(RUNS)]
            res = {"work": f"{name}, offsamples={offsamples}", "res": f"{w}x{h}", "unit": "frames/s", **stats(fps)}
            out["results"].append(res)
            print(json.dumps({k: res[k] for k in ("work", "res", "min", "median", "max")}), flush=True)
        if sample and (w, h) == (320, 240):
            rgb, d, s = full(0)
            np.savez_compressed(os.path.join(OUT_DIR, f"mujoco_pose0_320x240_os{offsamples}.npz"),
                                rgb=rgb, depth_m=d, seg=s)
        r.close()
    bench_gvln_stitched(model, data, scene, offsamples, out)


def main():
    scene = json.load(open(BOX_HOUSE))
    os.makedirs(OUT_DIR, exist_ok=True)
    out = {"tool": "mujoco", "version": mujoco.__version__, "MUJOCO_GL": os.environ["MUJOCO_GL"],
           "LP_NUM_THREADS": os.environ.get("LP_NUM_THREADS", "(unset: llvmpipe default = ncpu)"),
           "python": platform.python_version(), "results": []}
    for offsamples in (4, 0):
        bench(scene, offsamples, out, sample=True)
    print("GL:", out["gl"])
    tag = os.environ.get("BENCH_TAG", "")
    out["runs_per_case"], out["frames_per_run"], out["warmup_frames"] = RUNS, FRAMES, WARMUP
    json.dump(out, open(os.path.join(OUT_DIR, f"mujoco_render{tag}.json"), "w"), indent=1)


if __name__ == "__main__":
    main()
