"""One laser scan: valid end points in the laser and map frames, bad readings masked.

    python examples/scan_to_points.py
"""

import numpy as np

from seeknav.sensors import HOKUYO_URG04LX
from seeknav.sim import Simulation, load_scenario

sim = Simulation(load_scenario("lab-five-goals"))
scan = sim.robot.latest_scan()
ranges = scan.ranges.copy()
ranges[:5] = [np.nan, np.inf, 0.0, -1.0, 99.0]  # what real scanners also send
scan = HOKUYO_URG04LX.scan(ranges, stamp=scan.stamp)
laser_points = scan.points()  # (M, 2), the bad readings are gone
map_T_laser = sim.truth.pose() @ sim.robot.base_T_laser
map_points = map_T_laser.transform_points(laser_points)
print(f"{len(scan)} beams, {scan.valid_mask().sum()} valid, {scan.no_return_mask().sum()} without return")
print("nearest obstacle in the map frame:", map_points[np.argmin(np.linalg.norm(laser_points, axis=1))].round(3))
