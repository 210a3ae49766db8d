"""Drive the humanoid through its scene and compare odometry with the truth.

    python examples/simulate.py
"""

from seeknav.sim import Simulation, load_scenario

sim = Simulation(load_scenario("nao-three-landmarks"), seed=7)
robot = sim.robot  # the Robot interface: all a mission may use
robot.command_velocity(0.12, -0.1)  # a humanoid turns a velocity into walk steps
scans = frames = 0
for _ in range(100):  # 10 s
    robot.step(0.1)  # time passes only here
    scans += robot.latest_scan() is not None
    frames += robot.latest_image() is not None

start = sim.scenario.robot.start
believed = start @ robot.odometry().odom_T_base
true = sim.truth.pose()  # ground truth: for evaluation code only
print(f"{scans} scans, {frames} frames")
print(f"odometry says {believed}, truth is {true}: {believed.distance_to(true) * 100:.1f} cm apart")
