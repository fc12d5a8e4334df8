#!/usr/bin/env python3
# Copied from /work/shared/peers/bench_mujoco_physics.py (the shared peer benchmarks); changed only:
# the box house is read from $BOX_HOUSE and results go to $PEER_RESULTS_DIR (see run_peers.sh).
"""MuJoCo physics: cylinder robot (r 0.18, h 1.2, 20 kg) driving in box_house.json.

All 56 boxes are world-body box geoms (they do not collide with each other).
Robot body: slide x, slide y, hinge z joints (planar), one cylinder geom,
lifted 0.02 m above the floor.  Actuators: <velocity> on each joint,
kv 2000 / 2000 / 50, forcerange +-500 N / +-500 N / +-50 N m.
All geoms friction 0.1 (sliding; MuJoCo takes the max of the pair).
<option timestep=1/60 integrator="implicitfast">, other options default.
Each step:  yaw = qpos[2];  ctrl = [v cos yaw, v sin yaw, w];  mj_step.
v = 0.5 m/s; w switches every 2 s through scene robot.yaw_rates.  No rendering.
Timed: the whole loop (controller + mj_step).  RUNS runs of STEPS steps, each
from mj_resetData + start pose.  An untimed validation run counts steps with
contacts (data.ncon > 0) and max penetration (-contact.dist).
"""
import json, math, os, platform, statistics, time
import mujoco

HERE = os.path.dirname(os.path.abspath(__file__))
RUNS, STEPS = int(os.environ.get("RUNS", 5)), int(os.environ.get("STEPS", 36000))


def mjcf(scene):
    rb = scene["robot"]
    geoms = "\n".join(
        f'    <geom type="box" pos="{" ".join(map(str, b["center"]))}" '
        f'size="{" ".join(map(str, b["half_extents"]))}"/>' for b in scene["boxes"])
    z = rb["height"] / 2 + rb["z_clearance"]
    return f"""<mujoco model="box_house_physics">
  <option timestep="{rb['dt']!r}" integrator="implicitfast"/>
  <default><geom friction="{rb['contact_friction']} 0.005 0.0001"/></default>
  <worldbody>
{geoms}
    <body name="robot" pos="0 0 {z}">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <joint name="yaw" type="hinge" axis="0 0 1"/>
      <geom type="cylinder" size="{rb['radius']} {rb['height'] / 2}" mass="{rb['mass']}"/>
    </body>
  </worldbody>
  <actuator>
    <velocity joint="x" kv="2000" forcelimited="true" forcerange="-{rb['max_force_N']} {rb['max_force_N']}"/>
    <velocity joint="y" kv="2000" forcelimited="true" forcerange="-{rb['max_force_N']} {rb['max_force_N']}"/>
    <velocity joint="yaw" kv="50" forcelimited="true" forcerange="-{rb['max_yaw_torque_Nm']} {rb['max_yaw_torque_Nm']}"/>
  </actuator>
</mujoco>"""


def run(m, d, rb, steps, validate=False):
    dt, v, period, rates = rb["dt"], rb["v"], rb["yaw_rate_period_s"], rb["yaw_rates"]
    n_rates = len(rates)
    mujoco.mj_resetData(m, d)
    st = rb["start"]
    d.qpos[:] = [st["x"], st["y"], st["yaw"]]
    contact_steps, max_pen, touched, dist = 0, 0.0, set(), 0.0
    prev = None
    qpos, ctrl = d.qpos, d.ctrl
    t0 = time.perf_counter()
    for k in range(steps):
        yaw = qpos[2]
        ctrl[0] = v * math.cos(yaw)
        ctrl[1] = v * math.sin(yaw)
        ctrl[2] = rates[int(k * dt / period) % n_rates]
        mujoco.mj_step(m, d)
        if validate:
            if d.ncon:
                contact_steps += 1
                for i in range(d.ncon):
                    c = d.contact[i]
                    touched.add(int(c.geom1) if c.geom2 == m.ngeom - 1 else int(c.geom2))
                    max_pen = max(max_pen, -float(c.dist))
            xy = (float(qpos[0]), float(qpos[1]))
            if prev:
                dist += math.hypot(xy[0] - prev[0], xy[1] - prev[1])
            prev = xy
    el = time.perf_counter() - t0
    if validate:
        return {"contact_steps": contact_steps, "steps": steps, "bodies_touched": len(touched),
                "max_penetration_m": max_pen, "path_length_m": dist,
                "final_xy_yaw": [float(x) for x in qpos]}
    return steps / el


def main():
    scene = json.load(open(os.environ.get("BOX_HOUSE", os.path.join(HERE, "../../../scenes/data/box_house.json"))))
    rb = scene["robot"]
    m = mujoco.MjModel.from_xml_string(mjcf(scene))
    d = mujoco.MjData(m)
    val = run(m, d, rb, STEPS, validate=True)
    print("validation:", json.dumps(val))
    run(m, d, rb, 600)  # warm-up
    sps = [run(m, d, rb, STEPS) for _ in range(RUNS)]
    res = {"tool": "mujoco", "version": mujoco.__version__, "python": platform.python_version(),
           "work": "cylinder slide-x/slide-y/hinge-z robot, velocity actuators, 56 static boxes, dt=1/60",
           "unit": "steps/s", "steps_per_run": STEPS, "min": min(sps),
           "median": statistics.median(sps), "max": max(sps), "runs": sps, "validation": val}
    print(json.dumps({k: res[k] for k in ("min", "median", "max")}))
    out = os.environ.get("PEER_RESULTS_DIR", os.path.join(HERE, "results"))
    os.makedirs(out, exist_ok=True)
    json.dump(res, open(os.path.join(out, "mujoco_physics.json"), "w"), indent=1)


if __name__ == "__main__":
    main()
