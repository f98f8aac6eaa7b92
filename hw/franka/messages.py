"""What the runtime and the bridges send each other, in the project's codecs: the set points and states
in a fixed binary layout (transport/packed.py), the rest in the JSON codec (transport/codec.py); both are
described in docs/messages.md.

Times are on the robot's clock (the bridge's driver; sim time on the twin): the runtime stamps each set
point with the robot time of the newest state it had, so the bridge measures a command's age on its own
clock alone, whatever the offset between the machines."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hw.types import CameraIntrinsics, Frame
from transport import fields
from transport.codec import CodecError, decode, encode
from transport.packed import Layout

SETPOINT, STATE, GRIPPER, FRAME, REPLY = "robot.setpoint", "robot.state", "robot.gripper", "robot.frame", "robot.reply"
# Sent every tick, both ways: a fixed binary layout (transport/packed.py) keeps them to microseconds.
_SETPOINT = Layout(SETPOINT, [("seq", "i8"), ("stamp", "f8"), ("ttl_s", "f8"), ("q", "f8[7]"), ("dq", "f8[7]"),
                              ("session", "str")])
_STATE = Layout(STATE, [
    ("tick", "i8"), ("time", "f8"), ("q", "f8[7]"), ("dq", "f8[7]"), ("tau_ext", "f8[7]"), ("gripper_width", "f8"),
    ("gripper_speed", "f8"), ("applied_seq", "i8"), ("command_age_s", "f8?"), ("stale", "bool"), ("arm", "str"),
    ("faults", "str[]"), ("fault_detail", "str"), ("mode", "str")])


@dataclass(frozen=True)
class Setpoint:
    """One joint set point. `session` names the runtime that sent it (its `seq` counts from 0), `stamp`
    is the robot time of the state it was computed from and `ttl_s` how long after `stamp` it may be used."""

    session: str
    seq: int
    q: np.ndarray
    dq: np.ndarray
    stamp: float
    ttl_s: float

    def encode(self) -> bytes:
        return _SETPOINT.encode({"session": self.session, "seq": self.seq, "q": self.q, "dq": self.dq,
                                 "stamp": self.stamp, "ttl_s": self.ttl_s})

    @classmethod
    def decode(cls, data: bytes) -> Setpoint:
        b = _SETPOINT.decode(data)
        if not b["session"]:
            raise CodecError("session", "must be a non-empty string")
        return cls(b["session"], b["seq"], b["q"], b["dq"], b["stamp"], b["ttl_s"])


@dataclass(frozen=True)
class GripperRequest:
    """Move the fingers towards `width` (m), squeezing at most `max_force` (N), at `speed` (m/s)."""

    seq: int
    width: float
    max_force: float
    speed: float

    def encode(self) -> bytes:
        return encode(GRIPPER, {"seq": self.seq, "width": self.width, "max_force": self.max_force,
                                "speed": self.speed})

    @classmethod
    def decode(cls, data: bytes) -> GripperRequest:
        body = decode(data, GRIPPER).body
        return cls(int(fields.number(body, "seq", "")), fields.number(body, "width", ""),
                   fields.number(body, "max_force", ""), fields.number(body, "speed", ""))


@dataclass(frozen=True)
class ArmReport:
    """What a bridge publishes every tick. `applied_seq`: the last set point the watchdog accepted (-1:
    none); `command_age_s`: robot time since that set point's stamp (None: none yet); `stale`: the arm
    holds its measured position (no fresh set point, or the runtime's liveliness gone); `faults`: what
    stopped the arm, by name, until an explicit recovery."""

    arm: str
    tick: int
    time: float
    q: np.ndarray
    dq: np.ndarray
    tau_ext: np.ndarray
    gripper_width: float
    gripper_speed: float
    applied_seq: int
    command_age_s: float | None
    stale: bool
    faults: tuple[str, ...]
    fault_detail: str
    mode: str

    def encode(self) -> bytes:
        return _STATE.encode({
            "tick": self.tick, "time": self.time, "q": self.q, "dq": self.dq, "tau_ext": self.tau_ext,
            "gripper_width": self.gripper_width, "gripper_speed": self.gripper_speed, "applied_seq": self.applied_seq,
            "command_age_s": self.command_age_s, "stale": self.stale, "arm": self.arm, "faults": self.faults,
            "fault_detail": self.fault_detail, "mode": self.mode})

    @classmethod
    def decode(cls, data: bytes) -> ArmReport:
        b = _STATE.decode(data)
        if not b["arm"]:
            raise CodecError("arm", "must be a non-empty string")
        return cls(b["arm"], b["tick"], b["time"], b["q"], b["dq"], b["tau_ext"], b["gripper_width"],
                   b["gripper_speed"], b["applied_seq"], b["command_age_s"], b["stale"], b["faults"],
                   b["fault_detail"], b["mode"])


def encode_reply(body: dict) -> bytes:
    """A query's answer (recover, info): a flat record of scalars, strings and lists."""
    return encode(REPLY, body)


def decode_reply(data: bytes) -> dict:
    body = decode(data, REPLY).body
    if not isinstance(body, dict):
        raise ValueError("a bridge reply must be a record")
    return body


def encode_frame(frame: Frame) -> bytes:
    k = frame.intrinsics
    return encode(FRAME, {
        "camera": frame.camera, "time": frame.time, "rgb": frame.rgb, "depth": frame.depth.astype(np.float32),
        "intrinsics": [k.width, k.height, k.fx, k.fy, k.cx, k.cy], "X_WC": frame.X_WC,
        "labels": frame.labels, "label_names": {str(i): name for i, name in frame.label_names.items()}})


def decode_frame(data: bytes) -> Frame:
    b = decode(data, FRAME).body
    w, h, fx, fy, cx, cy = fields.value(b, "intrinsics", "")
    labels = fields.value(b, "labels", "")
    return Frame(camera=fields.string(b, "camera", ""), time=fields.number(b, "time", ""),
                 rgb=np.array(fields.array(b, "rgb", "", kind="u", shape=(None, None, 3))),
                 depth=np.array(fields.array(b, "depth", "", kind="f", shape=(None, None), allow_inf=True)),
                 intrinsics=CameraIntrinsics(int(w), int(h), float(fx), float(fy), float(cx), float(cy)),
                 X_WC=fields.pose(b, "X_WC", ""),
                 labels=None if labels is None else np.array(labels),
                 label_names={int(i): str(n) for i, n in fields.value(b, "label_names", "").items()})
