"""OBJ read by us: each problem of a file as written is one line naming the file, the line and what is wrong."""
import numpy as np
import pytest

from objects import ObjectError
from objects.obj_text import parse_obj

WHERE = "object file /x/box.obj"
SQUARE = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"


def _error(text: str | bytes) -> str:
    with pytest.raises(ObjectError) as error:
        parse_obj(text.encode() if isinstance(text, str) else text, WHERE)
    message = str(error.value)
    assert "\n" not in message and message.startswith(WHERE + ": ")
    return message[len(WHERE) + 2:]


def test_faces_every_index_form_polygons_as_fans_and_what_is_ignored():
    text = ("# a comment\nmtllib a.mtl\no square\n" + SQUARE + "vt 0 0\nvn 0 0 1\ns off\nusemtl m\n"
            "f 1/1/1 2/1/1 3//1 4\nf -4 -3 -2\n")
    vertices, faces = parse_obj(text.encode(), WHERE)
    assert vertices.shape == (4, 3) and faces.tolist() == [[0, 1, 2], [0, 2, 3], [0, 1, 2]]


def test_a_latin1_comment_is_fine_and_binary_junk_is_not():
    vertices, faces = parse_obj(b"# caf\xe9 m\xfcller\n" + SQUARE.encode() + b"f 1 2 3\n", WHERE)
    assert len(vertices) == 4 and len(faces) == 1
    assert _error(bytes(np.random.default_rng(0).integers(0, 256, 2000, dtype=np.uint8))).startswith(
        "not a text OBJ file (binary byte")


@pytest.mark.parametrize("line, message", [
    ("v nan 0 0", "line 5: vertex 5 has a NaN coordinate"),
    ("v 0 -inf 0", "line 5: vertex 5 has an infinite coordinate"),
    ("v 0 1e999 0", "line 5: vertex 5 has an infinite coordinate"),
    ("v 0 abc 0", "line 5: vertex 5: 'abc' is not a number"),
    ("f 1 2 9", "line 5: face 1 refers to vertex 9, but the file has 4 vertices"),
    ("f 0 1 2", "line 5: face 1 refers to vertex 0; OBJ counts vertices from 1"),
    ("f -5 1 2", "line 5: face 1 refers to vertex -5, but only 4 vertices precede it"),
    ("f 1 2 2", "line 5: face 1 uses vertex 2 twice (a degenerate face)"),
    ("f 1 x 2", "line 5: face 1: 'x' is not a vertex index"),
    ("f 1 2", "line 5: face 1 has 2 vertices; a face needs at least 3"),
    ("vx 1 2 3", "line 5: unknown OBJ statement 'vx'"),
])
def test_each_bad_line_is_named(line, message):
    assert _error(SQUARE + line + "\n") == message


def test_a_truncated_last_line_says_so():
    assert _error(SQUARE + "f 1 2 3\nv 0.5 0.5") == (
        "line 6 (the last line, cut off: the file looks truncated): vertex 5 has 2 coordinates; expected x y z")
