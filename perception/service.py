"""The perception service: a Frame in, the Observation out (and the last one on request), logged to
the service's recording; and the client the runtime uses to ask it. A service process splits the work:
`decode_frame` checks the request, a worker runs `work`, and `keep` stores and logs the reply
(runtime/services/routes.py)."""
from __future__ import annotations

import threading

import numpy as np
import rerun as rr

from hw.types import Frame
from perception.clouds import PerceptionError, part_clouds
from perception.colours import part_colour
from perception.config import PerceptionServiceConfig
from perception.messages import decode_frame, decode_observation, encode_frame, encode_observation
from perception.observation import Observation
from transport.codec import RequestError
from transport.keys import Keys
from transport.rpc import Client


class PerceptionService:
    def __init__(self, config: PerceptionServiceConfig, recording: rr.RecordingStream | None) -> None:
        self._config = config
        self._recording = recording
        self._latest: bytes | None = None
        self._lock = threading.Lock()

    def work(self, payload: bytes) -> bytes:
        """The reply to an observe request, neither kept nor logged: what a worker computes."""
        return encode_observation(self._observation(decode_frame(payload)))

    def keep(self, frame: Frame, reply: bytes) -> None:
        """Store `reply` (the Observation made from `frame`) as the latest and log it."""
        with self._lock:
            self._latest = reply
        if self._recording is not None:
            _log(self._recording, frame, decode_observation(reply))

    def latest(self, payload: bytes) -> bytes:
        """The last Observation made; the request carries no payload."""
        if payload:
            raise RequestError("payload", "perception/latest takes no payload")
        with self._lock:
            if self._latest is None:
                raise RequestError("", "no observation yet: send a frame to perception/observe first")
            return self._latest

    def _observation(self, frame: Frame) -> Observation:
        try:
            return part_clouds(frame, self._config)
        except PerceptionError as error:
            raise RequestError("frame", str(error)) from None


def _log(rec: rr.RecordingStream, frame: Frame, observation: Observation) -> None:
    rec.set_time("sim_time", duration=frame.time)
    for index, (name, part) in enumerate(observation.parts.items()):
        rec.log(f"perception/{frame.camera}/parts/{name}",
                rr.Points3D(part.points, colors=[part_colour(index)], radii=0.002))
        rec.log(f"perception/{frame.camera}/normals/{name}",
                rr.Arrows3D(origins=part.points[::16], vectors=0.01 * part.normals[::16],
                            colors=[part_colour(index)]))
    rec.log(f"perception/{frame.camera}/scene", rr.Points3D(observation.scene, radii=0.001))


class PerceptionClient:
    """Asks the perception service; raises rpc.ServiceError/ServiceTimeoutError/ServiceUnavailableError."""

    def __init__(self, client: Client, keys: Keys, timeout_s: float) -> None:
        self._client, self._keys, self._timeout = client, keys, timeout_s

    def observe(self, frame: Frame, imaginary: dict[str, np.ndarray] | None = None) -> Observation:
        """The Observation of `frame`, with the imaginary shape (known to the runtime, not the camera)
        attached."""
        observation = decode_observation(self._client.call(self._keys.observe, encode_frame(frame), self._timeout))
        if not imaginary:
            return observation
        return Observation(parts=observation.parts, scene=observation.scene, time=observation.time,
                           imaginary=dict(imaginary))

    def latest(self) -> Observation:
        return decode_observation(self._client.call(self._keys.latest_observation, b"", self._timeout))
