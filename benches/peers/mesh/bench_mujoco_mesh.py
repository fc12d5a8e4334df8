#!/usr/bin/env python3
"""MuJoCo offscreen rendering (MUJOCO_GL=osmesa by default) of the tessellated mesh room.

Usage: bench_mujoco_mesh.py ROOM.xml [SECONDS]
ROOM.xml is gvln's own `to_mjcf` export of the room the Rust benchmark renders
(`GVLN_MESH_BENCH_MJCF=ROOM.xml cargo test --release -p gvln-sim --test mesh_scene -- --ignored
--nocapture`), so both render the same triangles. The geoms are switched to contype=conaffinity=0
(rendering only). Camera: the Rust bench's 36 poses (1.5 m circle round (4, 4), 1.25 m up, level,
heading = the circle angle), mjvCamera FREE with lookat = eye + forward, distance 1; fovy from HFOV 90
at 320x240; near 0.05 m, far 20 m; offsamples 0 (no MSAA, like ours). Timed per observation:
update_scene + render() of RGB only, and RGB + depth + segmentation (3 render() passes; ours is one
pass). Reports frames per wall second and per CPU second of the process (llvmpipe threads included).
"""
import os
os.environ.setdefault("MUJOCO_GL", "osmesa")
import math, re, sys, time
import mujoco

W, H, HFOV = 320, 240, math.radians(90)


def main():
    path = sys.argv[1]
    secs = float(sys.argv[2]) if len(sys.argv) > 2 else 3.0
    xml = open(path).read()
    xml = xml.replace('contype="1" conaffinity="1"', 'contype="0" conaffinity="0"')
    vis = (f'  <statistic extent="1"/>\n  <visual>\n    <global offwidth="{W}" offheight="{H}"/>\n'
           f'    <quality offsamples="0"/>\n    <map znear="0.05" zfar="20"/>\n  </visual>\n')
    xml = re.sub(r'(<mujoco[^>]*>\n)', lambda m: m.group(1) + vis, xml, count=1)
    t0 = time.perf_counter()
    model = mujoco.MjModel.from_xml_string(xml)
    build = time.perf_counter() - t0
    model.vis.global_.fovy = math.degrees(2 * math.atan(math.tan(HFOV / 2) * H / W))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    faces = int(model.mesh_facenum.sum())
    cams = []
    for k in range(36):
        yaw = math.radians(10 * k)
        eye = (4 + 1.5 * math.cos(yaw), 4 + 1.5 * math.sin(yaw), 1.25)
        c = mujoco.MjvCamera()
        c.type = mujoco.mjtCamera.mjCAMERA_FREE
        c.lookat[:] = [eye[0] + math.cos(yaw), eye[1] + math.sin(yaw), eye[2]]
        c.distance, c.azimuth, c.elevation = 1.0, 10.0 * k, 0.0
        cams.append(c)
    r = mujoco.Renderer(model, H, W)

    def rgb(i):
        r.update_scene(data, camera=cams[i % 36])
        r.render()

    def full(i):
        r.update_scene(data, camera=cams[i % 36])
        r.render()
        r.enable_depth_rendering(); r.render(); r.disable_depth_rendering()
        r.enable_segmentation_rendering(); r.render(); r.disable_segmentation_rendering()

    print(f"mujoco {mujoco.__version__}, MUJOCO_GL={os.environ['MUJOCO_GL']}, "
          f"LP_NUM_THREADS={os.environ.get('LP_NUM_THREADS', 'unset')}: {faces} triangles, compile {build:.2f} s")
    for name, fn in [("rgb", rgb), ("rgb+depth+seg", full)]:
        for i in range(5):
            fn(i)
        n, t, c = 0, time.perf_counter(), time.process_time()
        while time.perf_counter() - t < secs:
            fn(n)
            n += 1
        wall, cpu = time.perf_counter() - t, time.process_time() - c
        print(f"  {name}: {n / wall:.1f} frames/s wall, {n / cpu:.1f} per CPU second ({n} frames)")


if __name__ == "__main__":
    main()
