"""atheris harness: ROS 2 bags (``Ros2BagReader`` and ``read_laser_log`` on the bag folder).
The input is split in two (:func:`_common.split`): ``metadata.yaml``, then the ``.db3``."""

from __future__ import annotations

import _common

with _common.instrumented(__name__):
    from seeknav.io.laserlog import read_laser_log
    from seeknav.io.ros2bag import Ros2BagReader

DB = "bag_0.db3"


PARSER = 'ROS 2 bag (`Ros2BagReader`, `read_laser_log`)'
"""What this harness fuzzes (for the results table)."""

def TestOneInput(data: bytes) -> None:
    meta, db = _common.split(data)
    _common.put(f"bag/{DB}", db)
    bag = _common.put("bag/metadata.yaml", meta).parent
    _common.expect(lambda: sum(1 for _ in Ros2BagReader(bag).messages(tf=True, poses=True)), source=bag)
    _common.expect(lambda: sum(1 for _ in read_laser_log(bag)), source=bag)


def seeds() -> dict[str, bytes]:
    import tempfile
    from pathlib import Path

    import numpy as np

    from seeknav.geometry import Pose2
    from seeknav.io.ros2bag import Ros2BagWriter
    from seeknav.robot import Odometry
    from seeknav.sensors.laser import HOKUYO_URG04LX

    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "bag"
        with Ros2BagWriter(bag) as w:
            w.write_tf_static(0.0, "base_link", "laser", Pose2(0.1, 0, 0))
            for k in range(2):
                w.write_scan("/scan", HOKUYO_URG04LX.scan(np.full(682, 1.0 + k), stamp=1.0 + k))
                w.write_odometry("/odom", Odometry(stamp=1.0 + k, odom_T_base=Pose2(0.1 * k, 0, 0), v=0.1, w=0))
            w.write_pose("/goal", 2.5, Pose2(2.0, 1.0, 0.5))
        (db,) = bag.glob("*.db3")
        meta = (bag / "metadata.yaml").read_text().replace(db.name, DB).encode()
        return {"writer": _common.join(meta, db.read_bytes()), "no-db": _common.join(meta, b""),
                "empty": b""}


if __name__ == "__main__":
    _common.main(TestOneInput)
