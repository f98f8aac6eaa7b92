"""Where the Franka backend's camera frames come from: the sim twin renders them on request (a Zenoh
query), a RealSense is read in the runtime's process (hw/franka/realsense.py)."""
from __future__ import annotations

from abc import ABC, abstractmethod

from hw.franka.keys import BridgeKeys
from hw.franka.messages import decode_frame
from hw.types import Frame
from transport.rpc import Client


class CameraSource(ABC):
    @abstractmethod
    def frame(self) -> Frame: ...

    def close(self) -> None:
        """Release the device (nothing to release by default)."""


class TwinCamera(CameraSource):
    def __init__(self, client: Client, keys: BridgeKeys, name: str, timeout_s: float) -> None:
        self._client, self._key, self._timeout_s = client, keys.frame(name), timeout_s

    def frame(self) -> Frame:
        return decode_frame(self._client.call(self._key, b"", self._timeout_s))
