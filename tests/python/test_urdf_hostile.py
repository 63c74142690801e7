"""Hostile URDF input from Python: each raises a zfd.ZfdError subclass
(zfd.UrdfError) within 10 s and never crashes the interpreter (13 000
nested elements once killed it with SIGSEGV). The inputs are made here;
each case also runs as text and as a file."""

import time

import pytest

import zfd

LIMIT_S = 10.0


def nested(depth):
    return "<robot name='deep'>" + "<a>" * depth + "</a>" * depth + "</robot>"


def many_links(size):
    parts, n, total = ["<robot name='many'>\n"], 0, 0
    while total < size:
        line = f"<link name='l{n}'/>\n"
        parts.append(line)
        total += len(line)
        n += 1
    parts.append("</robot>\n")
    return "".join(parts), n


def laughs():
    s = "<?xml version='1.0'?>\n<!DOCTYPE robot [\n<!ENTITY l0 'lol'>\n"
    for i in range(1, 10):
        s += f"<!ENTITY l{i} '{('&l%d;' % (i - 1)) * 10}'>\n"
    return s + "]>\n<robot name='&l9;'><link name='&l9;'/></robot>\n"


CASES = {
    "nesting 13 000": lambda: nested(13_000),
    "nesting 1 000 000": lambda: nested(1_000_000),
    "10 MB of unconnected links": lambda: many_links(10_000_000)[0],
    "billion laughs": laughs,
    "over the size limit": lambda: "<robot>" + " " * (33 << 20) + "</robot>",
    "truncated": lambda: zfd.Robot.paper_arm().to_urdf()[:-40],
    "garbage": lambda: "<" + "\x01\u00ff<<&&;;]]>" * 10_000,
}


@pytest.mark.parametrize("name", list(CASES))
def test_hostile_text_raises_quickly(name, tmp_path):
    text = CASES[name]()
    t = time.perf_counter()
    with pytest.raises(zfd.ZfdError) as e:
        zfd.Robot.from_urdf(text)
    assert time.perf_counter() - t < LIMIT_S
    assert isinstance(e.value, zfd.UrdfError)
    assert len(str(e.value)) < 400, len(str(e.value))
    p = tmp_path / "hostile.urdf"
    p.write_text(text, encoding="utf-8")
    t = time.perf_counter()
    with pytest.raises(zfd.UrdfError):
        zfd.Robot.from_urdf(p)
    assert time.perf_counter() - t < LIMIT_S


def test_messages_say_where_and_stay_short():
    text, n = many_links(10_000_000)
    with pytest.raises(zfd.UrdfError, match=f"{n} root links.*l0, l1, l2 and {n - 3} more"):
        zfd.Robot.from_urdf(text)
    with pytest.raises(zfd.UrdfError, match="line 1: elements nested more than 100 deep"):
        zfd.Robot.from_urdf(nested(13_000))


def test_mimic_and_warnings():
    body = ("<inertial><mass value='1'/><inertia ixx='0.01' ixy='0' ixz='0' iyy='0.01'"
            " iyz='0' izz='0.0200004'/></inertial>")
    j = ("<joint name='j{i}' type='continuous'><parent link='l{p}'/><child link='l{i}'/>"
         "<axis xyz='0 1 0'/>{extra}</joint>")
    text = ("<robot name='m'><link name='l0'/>"
            + "".join(f"<link name='l{i}'>{body}</link>" for i in (1, 2, 3))
            + j.format(i=1, p=0, extra="")
            + j.format(i=2, p=1, extra="<mimic joint='j1' multiplier='2'/>")
            + j.format(i=3, p=2, extra="")
            + "</robot>")
    with pytest.raises(zfd.UrdfError, match='joint "j2" mimics joint "j1"'):
        zfd.Robot.from_urdf(text)
    r = zfd.Robot.from_urdf(text, locked_joints={"j1": 0.25})
    assert r.joint_names == ["j3"]
    assert any("j2 mimics the locked joint j1: locked too, at 0.5" in w for w in r.warnings)
    assert sum("rounding tolerance" in w for w in r.warnings) == 3
    assert zfd.Robot.paper_arm().warnings == []
