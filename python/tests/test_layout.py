"""The Python message layouts, constants, service names and QoS are the
Rust ones: compared with what `babblectl protocol` prints from the Rust
types themselves (sizes and offsets by `offset_of!`)."""

import ctypes
import json
import subprocess

import babble
from babble import messages as m
from babble import services as s
from conftest import exe


def rust():
    out = subprocess.run([exe("babblectl"), "protocol"], capture_output=True, check=True)
    return json.loads(out.stdout)


def ctype_name(t):
    """A ctypes field type in the Rust document's notation (u32, f64[16], Text)."""
    if issubclass(t, ctypes.Array):
        return f"{ctype_name(t._type_)}[{t._length_}]"
    if issubclass(t, m._Message):
        return t.__name__
    return {
        ctypes.c_uint8: "u8",
        ctypes.c_uint32: "u32",
        ctypes.c_uint64: "u64",
        ctypes.c_double: "f64",
    }[t]


def test_every_message_has_the_rust_size_alignment_type_name_and_fields():
    doc = rust()["messages"]
    assert sorted(doc) == sorted(m.MESSAGES), "the sets of messages differ"
    for name, cls in m.MESSAGES.items():
        r = doc[name]
        assert cls.type_name() == r["type_name"], name
        assert ctypes.sizeof(cls) == r["size"], name
        assert ctypes.alignment(cls) == r["align"], name
        py = [
            {
                "name": f,
                "offset": getattr(cls, f).offset,
                "size": getattr(cls, f).size,
                "type": ctype_name(t),
            }
            for f, t in cls._fields_
        ]
        assert py == r["fields"], f"{name}: fields differ"


def test_every_constant_and_the_protocol_version_are_the_rust_ones():
    doc = rust()["constants"]
    for key in ("PROTOCOL_VERSION", "MAX_JOINTS", "MAX_DIM", "TEXT_LEN"):
        assert getattr(m, key) == doc[key], key
    codes = {k: v for k, v in doc.items() if isinstance(v, dict)}
    assert sorted(codes) == sorted(m.CODES)
    for group, values in codes.items():
        ns = m.CODES[group]
        py = {k: v for k, v in vars(ns).items() if k.isupper()}
        assert py == values, group


def test_every_service_has_the_rust_name_pattern_payload_and_qos():
    assert s.describe() == rust()["services"]


def test_the_pinned_iceoryx2_is_the_daemons():
    import importlib.metadata

    assert importlib.metadata.version("iceoryx2") == rust()["iceoryx2"]


def test_text_is_cut_at_a_character_boundary_and_read_back():
    t = m.Text.of("a" + "é" * 200)  # 401 bytes of UTF-8
    assert str(t) == "a" + "é" * ((m.TEXT_LEN - 1) // 2)
    assert str(m.Text.of("plain")) == "plain"
    assert babble.__version__
