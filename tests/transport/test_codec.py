from __future__ import annotations

import json
import struct

import numpy as np
import pytest

from transport.codec import SCHEMA_VERSION, CodecError, decode, encode


def test_arrays_and_records_round_trip_exactly():
    body = {"name": "x", "n": 3, "ok": True, "none": None, "v": 0.25,
            "nested": {"list": [1, np.arange(5, dtype=np.int32)], "f4": np.ones((2, 3), np.float32)},
            "f8": np.linspace(0, 1, 7).reshape(7, 1), "u1": np.zeros((4, 4, 3), np.uint8),
            "empty": np.zeros((0, 3)), "big_endian": np.arange(3, dtype=">f8")}
    message = decode(encode("thing", body), "thing")
    assert message.kind == "thing" and message.version == SCHEMA_VERSION
    out = message.body
    assert out["name"] == "x" and out["n"] == 3 and out["ok"] is True and out["none"] is None and out["v"] == 0.25
    np.testing.assert_array_equal(out["nested"]["list"][1], np.arange(5))
    assert out["nested"]["list"][1].dtype == np.int32
    np.testing.assert_array_equal(out["nested"]["f4"], np.ones((2, 3)))
    np.testing.assert_array_equal(out["f8"], body["f8"])
    assert out["u1"].shape == (4, 4, 3) and out["empty"].shape == (0, 3)
    np.testing.assert_array_equal(out["big_endian"], [0, 1, 2])
    assert out["big_endian"].dtype == np.dtype("<f8")


def test_the_wire_layout_is_the_documented_one():
    data = encode("k", {"a": np.array([1.5, 2.5], dtype="<f8")})
    magic, version, header_len = struct.unpack_from("<4sHI", data)
    assert magic == b"BIAS" and version == SCHEMA_VERSION
    header = json.loads(data[10:10 + header_len])
    assert header == {"kind": "k", "body": {"a": {"$array": 0}},
                      "arrays": [{"dtype": "<f8", "shape": [2], "offset": 0, "nbytes": 16}]}
    assert np.frombuffer(data[10 + header_len:], "<f8").tolist() == [1.5, 2.5]


def _with_header(header: dict, data: bytes = b"", version: int = SCHEMA_VERSION) -> bytes:
    raw = json.dumps(header).encode()
    return struct.pack("<4sHI", b"BIAS", version, len(raw)) + raw + data


@pytest.mark.parametrize(("payload", "field", "problem"), [
    (b"", "payload", "empty payload"),
    (b"BIA", "payload", "shorter than"),
    (b"\x80\x04pickle-like-bytes", "payload", "not a BiAssemble message"),
    (struct.pack("<4sHI", b"BIAS", SCHEMA_VERSION, 1000) + b"{}", "header", "runs past the end"),
    (_with_header({"kind": "k", "body": {}, "arrays": []}, version=SCHEMA_VERSION + 1), "version", "not supported"),
    (_with_header({"kind": "k"}), "header", "must be an object"),
    (_with_header({"kind": "k", "body": {"a": {"$array": 0}},
                   "arrays": [{"dtype": "|O", "shape": [1], "offset": 0, "nbytes": 8}]}), "arrays[0]", "not allowed"),
    (_with_header({"kind": "k", "body": {}, "arrays": [{"dtype": "<f8", "shape": [4], "offset": 0, "nbytes": 32}]},
                  b"\0" * 8), "arrays[0]", "outside"),
    (_with_header({"kind": "k", "body": {}, "arrays": [{"dtype": "<f8", "shape": [4], "offset": 0, "nbytes": 8}]},
                  b"\0" * 8), "arrays[0]", "does not match shape"),
    (_with_header({"kind": "k", "body": {"a": {"$array": 3}}, "arrays": []}), "a", "out of range"),
    (_with_header({"kind": "other", "body": {}, "arrays": []}), "kind", "expected a 'k' message"),
    (b"BIAS\x01\x00\x05\x00\x00\x00{nope", "header", "not valid JSON"),
])
def test_bad_payloads_name_what_is_wrong(payload, field, problem):
    with pytest.raises(CodecError, match=problem) as info:
        decode(payload, "k")
    assert info.value.field == field


def test_unsendable_values_are_refused_at_encode():
    with pytest.raises(CodecError, match="not finite") as info:
        encode("k", {"a": {"b": float("nan")}})
    assert info.value.field == "a.b"
    with pytest.raises(CodecError, match="dtype object"):
        encode("k", {"o": np.array([object()])})
    with pytest.raises(CodecError, match="cannot be sent"):
        encode("k", {"s": {1, 2}})
