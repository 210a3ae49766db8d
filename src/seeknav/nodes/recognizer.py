"""The recognizer node (trained object recognition as a service) and :class:`RemoteLook`, the
mission's ``look`` over it.

The node trains one recognizer per landmark from the scenario's training images (the posters'
textures), keeps the last camera frames from ``/camera/image_raw``, and answers
``/recognizer/recognize``: "which of these landmarks are in the frame of stamp t". What it
found also goes out on ``/detections`` (``vision_msgs/Detection2DArray``) for ROS tools.
The homography fits draw from one seeded generator in request order, so a run repeats.
"""

from __future__ import annotations

import collections
import threading
import time
from typing import Any, Sequence

import numpy as np

from seeknav.io.ros_msgs import detections_msg, header_msg, image_from_msg, stamp_to_ns, typestore
from seeknav.nodes import protocol as P
from seeknav.nodes.robot import LOCKSTEP_QOS
from seeknav.nodes.transport import Node, NodeUnavailable
from seeknav.nodes.validate import WireGuard
from seeknav.robot import CameraFrame
from seeknav.vision.matching import Matches
from seeknav.vision.recognition import Detection

__all__ = ["RecognizerService", "serve_recognizer", "RemoteLook"]


class RecognizerService:
    """Recognizers by name and the recent frames by stamp (pure: no transport inside)."""

    def __init__(self, recognizers: dict[str, Any], extractor: Any, *, rng: np.random.Generator,
                 frames: int = 8) -> None:
        self.recognizers = recognizers
        self.extractor = extractor
        self.rng = rng
        self._frames: collections.OrderedDict[int, np.ndarray] = collections.OrderedDict()
        self._keep = frames
        self._cond = threading.Condition()

    def add_frame(self, stamp_ns: int, image: np.ndarray) -> None:
        with self._cond:
            self._frames[stamp_ns] = image
            while len(self._frames) > self._keep:
                self._frames.popitem(last=False)
            self._cond.notify_all()

    def frame(self, stamp_ns: int, timeout: float) -> np.ndarray | None:
        with self._cond:
            self._cond.wait_for(lambda: stamp_ns in self._frames, timeout=timeout)
            return self._frames.get(stamp_ns)

    def recognize(self, image: np.ndarray, names: Sequence[str]) -> list[tuple[str, Detection, Any]]:
        features = self.extractor.detect_and_describe(image)
        out = []
        for name in names:
            rec = self.recognizers.get(name)
            if rec is None:
                raise KeyError(f"no recognizer trained for {name!r}")
            det = rec.detect_features(features, rng=self.rng)
            out.append((name, det, features))
        return out


def serve_recognizer(node: Node, service: RecognizerService, *, log=print, stop=lambda: False,
                     frame_timeout: float = 2.0) -> None:
    """Run the recognizer service on ``node`` until ``stop()``."""
    T = typestore().types
    det_pub = node.publisher(P.DETECTIONS, "vision_msgs/msg/Detection2DArray")

    guard = WireGuard(log)

    def on_image(item: Any) -> None:
        msg = item.msg
        if not guard.accept(P.IMAGE, "sensor_msgs/msg/Image", msg):
            return
        ns = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
        service.add_frame(ns, image_from_msg(msg))

    node.subscription(P.IMAGE, "sensor_msgs/msg/Image", LOCKSTEP_QOS, callback=on_image)

    def handle(req: Any) -> Any:
        guard.require(P.RECOGNIZE_SERVICE, "seeknav_msgs/msg/RecognizeRequest", req)
        ns = int(req.header.stamp.sec) * 1_000_000_000 + int(req.header.stamp.nanosec)
        image = service.frame(ns, frame_timeout)
        results = []
        if image is not None:
            found = []
            for name, det, features in service.recognize(image, list(req.names)):
                model_pts, scene_pts = det.matches.points(service.recognizers[name].model.features, features) \
                    if len(det.matches) else (None, None)
                results.append(T["seeknav_msgs/msg/Recognition"](
                    name=name, found=bool(det.found), score=int(det.score), inliers=int(det.inliers),
                    outline=P.flat_points(det.outline), model_points=P.flat_points(model_pts),
                    scene_points=P.flat_points(scene_pts)))
                if det.found and det.outline is not None:
                    found.append(_Labelled(name, det.outline, det.score))
            det_pub.publish(detections_msg(ns / 1e9, found, frame_id="camera_optical"))
        return T["seeknav_msgs/msg/RecognizeReply"](header=req.header, sequence=req.sequence,
                                                    frame_found=image is not None, results=results)

    node.service(P.RECOGNIZE_SERVICE, P.RECOGNIZE_SRV, handle)
    log(f"recognizer: serving {', '.join(service.recognizers)}")
    while not stop():
        time.sleep(0.05)


class _Labelled:
    __slots__ = ("name", "outline", "score")

    def __init__(self, name: str, outline: Any, score: int) -> None:
        self.name, self.outline, self.score = name, outline, score


class RemoteLook:
    """The landmark mission's ``look(frame, names)``, answered by a recognizer node.

    The detections it returns carry found, score, inliers and outline; their matches are
    empty (the matched points are kept in :attr:`points` by landmark, for pictures).
    """

    def __init__(self, node: Node, *, timeout: float = 10.0) -> None:
        self._client = node.client(P.RECOGNIZE_SERVICE, P.RECOGNIZE_SRV)
        self._T = typestore().types
        self.timeout = timeout
        self._seq = 0
        self.points: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self._guard = WireGuard()

    def __call__(self, frame: CameraFrame, names: Sequence[str]) -> tuple[None, list[tuple[str, Detection]]]:
        self._seq += 1
        req = self._T["seeknav_msgs/msg/RecognizeRequest"](
            header=header_msg(stamp_to_ns(frame.stamp, what="frame"), frame.frame_id), sequence=self._seq,
            names=list(names))
        reply = self._client.call(req, timeout=self.timeout)
        if not self._guard.accept(P.RECOGNIZE_SERVICE, "seeknav_msgs/msg/RecognizeReply", reply):
            raise NodeUnavailable("recognizer: a reply out of range (dropped)")
        if not reply.frame_found:
            raise NodeUnavailable(f"recognizer: it never got the frame of {frame.stamp:.3f} s")
        out = []
        for r in reply.results:
            outline = P.unflat_points(r.outline)
            det = Detection(bool(r.found), int(r.score), int(r.inliers), outline, None, Matches.empty())
            model_pts, scene_pts = P.unflat_points(r.model_points), P.unflat_points(r.scene_points)
            if det.found and model_pts is not None:
                self.points[str(r.name)] = (model_pts, scene_pts)
            out.append((str(r.name), det))
        return None, out
