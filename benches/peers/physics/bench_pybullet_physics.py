#!/usr/bin/env python3
# Copied from /work/shared/peers/bench_pybullet_physics.py (the shared peer benchmarks); changed only:
# the box house is read from $BOX_HOUSE and results go to $PEER_RESULTS_DIR (see run_peers.sh).
"""pybullet DIRECT physics: cylinder robot (r 0.18, h 1.2, 20 kg) driving in box_house.json.

All 56 boxes are static (mass 0) box collision shapes.  The robot is a fixed-base
multibody with a planar joint chain: prismatic x -> prismatic y -> revolute z
(two 0.1 kg massless-shape links, then the cylinder link), lifted 0.02 m so it
does not touch the floor.  Each step (dt = 1/60, setTimeStep, default 50 solver
iterations, no substeps):
  yaw = getJointState(robot, 2)[0]
  setJointMotorControlArray(VELOCITY_CONTROL, targets [v cos yaw, v sin yaw, w],
                            forces [500 N, 500 N, 50 N m])
  friction: boxes 1.0, robot 0.1 -> combined (product) 0.1
  stepSimulation()
v = 0.5 m/s; w switches every 2 s through scene robot.yaw_rates.  No rendering.
Timed: the whole loop above (controller + query + step).  RUNS runs of STEPS
steps, each starting from the reset start pose.  An untimed validation run
counts steps with robot contacts (getContactPoints) and max penetration.
"""
import json, math, os, platform, statistics, time
import pybullet as p

HERE = os.path.dirname(os.path.abspath(__file__))
RUNS, STEPS = int(os.environ.get("RUNS", 5)), int(os.environ.get("STEPS", 36000))


def build(scene):
    for b in scene["boxes"]:
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=b["half_extents"])
        bid = p.createMultiBody(0, col, -1, basePosition=b["center"])
        p.changeDynamics(bid, -1, lateralFriction=1.0)
    rb = scene["robot"]
    cyl = p.createCollisionShape(p.GEOM_CYLINDER, radius=rb["radius"], height=rb["height"])
    z = rb["height"] / 2 + rb["z_clearance"]
    robot = p.createMultiBody(
        baseMass=0, baseCollisionShapeIndex=-1, baseVisualShapeIndex=-1,
        basePosition=[0, 0, z],
        linkMasses=[0.1, 0.1, rb["mass"]],
        linkCollisionShapeIndices=[-1, -1, cyl], linkVisualShapeIndices=[-1, -1, -1],
        linkPositions=[[0, 0, 0]] * 3, linkOrientations=[[0, 0, 0, 1]] * 3,
        linkInertialFramePositions=[[0, 0, 0]] * 3,
        linkInertialFrameOrientations=[[0, 0, 0, 1]] * 3,
        linkParentIndices=[0, 1, 2],
        linkJointTypes=[p.JOINT_PRISMATIC, p.JOINT_PRISMATIC, p.JOINT_REVOLUTE],
        linkJointAxis=[[1, 0, 0], [0, 1, 0], [0, 0, 1]])
    for j in range(-1, 3):
        p.changeDynamics(robot, j, linearDamping=0, angularDamping=0, jointDamping=0)
    # pybullet multiplies the two friction coefficients: 1.0 * mu = mu
    p.changeDynamics(robot, 2, lateralFriction=rb["contact_friction"])
    return robot


def reset(robot, rb):
    st = rb["start"]
    for j, q in enumerate([st["x"], st["y"], st["yaw"]]):
        p.resetJointState(robot, j, q, 0.0)


def run(robot, rb, steps, validate=False):
    dt, v, period, rates = rb["dt"], rb["v"], rb["yaw_rate_period_s"], rb["yaw_rates"]
    n_rates = len(rates)
    forces = [rb["max_force_N"], rb["max_force_N"], rb["max_yaw_torque_Nm"]]
    reset(robot, rb)
    contact_steps, max_pen, touched, dist = 0, 0.0, set(), 0.0
    prev = None
    t0 = time.perf_counter()
    for k in range(steps):
        yaw = p.getJointState(robot, 2)[0]
        w = rates[int(k * dt / period) % n_rates]
        p.setJointMotorControlArray(robot, [0, 1, 2], p.VELOCITY_CONTROL,
                                    targetVelocities=[v * math.cos(yaw), v * math.sin(yaw), w],
                                    forces=forces)
        p.stepSimulation()
        if validate:
            cps = p.getContactPoints(bodyA=robot)
            if cps:
                contact_steps += 1
                for c in cps:
                    touched.add(c[2])
                    max_pen = max(max_pen, -c[8])
            xy = (p.getJointState(robot, 0)[0], p.getJointState(robot, 1)[0])
            if prev:
                dist += math.hypot(xy[0] - prev[0], xy[1] - prev[1])
            prev = xy
    el = time.perf_counter() - t0
    if validate:
        return {"contact_steps": contact_steps, "steps": steps, "bodies_touched": len(touched),
                "max_penetration_m": max_pen, "path_length_m": dist,
                "final_xy_yaw": [p.getJointState(robot, j)[0] for j in range(3)]}
    return steps / el


def main():
    scene = json.load(open(os.environ.get("BOX_HOUSE", os.path.join(HERE, "../../../scenes/data/box_house.json"))))
    rb = scene["robot"]
    p.connect(p.DIRECT)
    p.setGravity(0, 0, -9.81)
    p.setTimeStep(rb["dt"])
    robot = build(scene)
    val = run(robot, rb, STEPS, validate=True)
    print("validation:", json.dumps(val))
    run(robot, rb, 600)  # warm-up
    sps = [run(robot, rb, STEPS) for _ in range(RUNS)]
    import importlib.metadata as md
    res = {"tool": "pybullet", "version": md.version("pybullet"), "python": platform.python_version(),
           "work": "cylinder planar-joint robot, velocity motors, 56 static boxes, dt=1/60",
           "unit": "steps/s", "steps_per_run": STEPS, "min": min(sps),
           "median": statistics.median(sps), "max": max(sps), "runs": sps, "validation": val}
    print(json.dumps({k: res[k] for k in ("min", "median", "max")}))
    out = os.environ.get("PEER_RESULTS_DIR", os.path.join(HERE, "results"))
    os.makedirs(out, exist_ok=True)
    json.dump(res, open(os.path.join(out, "pybullet_physics.json"), "w"), indent=1)


if __name__ == "__main__":
    main()
