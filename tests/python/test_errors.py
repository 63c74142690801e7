"""Bad input raises a specific Python exception and never crashes the
interpreter: ValueError naming the shapes, FileNotFoundError, and the
zfd.ZfdError tree (ModelError, UrdfError, SimulationError, LogError)."""

import numpy as np
import pytest

import zfd

Z = np.zeros(6)


def test_exception_tree():
    assert issubclass(zfd.ModelError, zfd.ZfdError)
    assert issubclass(zfd.UrdfError, zfd.ModelError)
    assert issubclass(zfd.SimulationError, zfd.ZfdError)
    assert issubclass(zfd.LogError, zfd.ZfdError)
    assert issubclass(zfd.ZfdError, Exception)
    assert zfd.ZfdError.__module__ == "zfd"


def test_wrong_shapes_name_expected_and_given():
    r = zfd.Robot.paper_arm()
    with pytest.raises(ValueError, match=r"q: expected shape \(6,\) or \(N, 6\), got \(5,\)"):
        r.rnea(np.zeros(5), Z, Z)
    with pytest.raises(ValueError, match=r"qd: expected shape \(6,\) \(the shape of q\), got \(7,\)"):
        r.rnea(Z, np.zeros(7), Z)
    with pytest.raises(ValueError, match=r"qd: expected shape \(3, 6\) \(the shape of q\), got \(4, 6\)"):
        r.coriolis_matrix(np.zeros((3, 6)), np.zeros((4, 6)))
    with pytest.raises(ValueError, match=r"got \(2, 3, 6\)"):
        r.mass_matrix(np.zeros((2, 3, 6)))
    with pytest.raises(ValueError, match=r"got \(\)"):
        r.gravity_torque(1.0)
    with pytest.raises(ValueError, match=r"tau: expected shape"):
        r.forward_dynamics(Z, Z, np.zeros(2))
    c = zfd.Compensator(r)
    with pytest.raises(ValueError, match=r"qdd: expected shape \(6,\)"):
        c.motor_torque(Z, Z, np.zeros(3))
    with pytest.raises(ValueError, match=r"q: expected shape \(6,\) or \(N, 6\), got \(6, 5\)"):
        c.terms(np.zeros((6, 5)), np.zeros((6, 5)), np.zeros((6, 5)))


def test_non_finite_and_non_numeric():
    r = zfd.Robot.paper_arm()
    bad = Z.copy()
    bad[2] = np.nan
    with pytest.raises(ValueError, match=r"q\[2\] is not finite"):
        r.rnea(bad, Z, Z)
    Q = np.zeros((10, 6))
    Q[7, 1] = np.inf
    with pytest.raises(ValueError, match=r"state 7: q\[1\] is not finite"):
        r.gravity_torque(Q)
    big = np.zeros((9000, 6))
    big[8500, 0] = np.nan
    with pytest.raises(ValueError, match=r"state 8500"):
        r.rnea(big, big, big)
    with pytest.raises(TypeError):
        r.rnea("abc", Z, Z)
    with pytest.raises(TypeError):
        r.rnea(Z, Z, Z, out=np.zeros(6, dtype=np.float32))
    with pytest.raises(ValueError):
        zfd.Compensator(r).motor_torque(bad, Z, Z)


def test_frames_out_of_range():
    r = zfd.Robot.paper_arm()
    with pytest.raises(IndexError):
        r.fk(Z, frame=99)
    with pytest.raises(IndexError):
        r.jacobian(Z, frame=-7)
    with pytest.raises(ValueError, match="no frame named"):
        r.fk(Z, frame="nope")
    with pytest.raises(TypeError):
        r.fk(Z, frame=1.5)


def test_missing_files(tmp_path):
    missing = tmp_path / "missing"
    with pytest.raises(FileNotFoundError):
        zfd.Robot.from_urdf(str(missing) + ".urdf")
    with pytest.raises(FileNotFoundError):
        zfd.Robot.from_urdf(missing)
    with pytest.raises(FileNotFoundError):
        zfd.Robot.from_json(str(missing) + ".json")
    with pytest.raises(FileNotFoundError):
        zfd.read_mcap(str(missing) + ".mcap")
    with pytest.raises(FileNotFoundError):
        zfd.simulate("hold", duration=0.01, robot=str(missing) + ".urdf")
    # as open() does: a missing directory is FileNotFoundError too
    with pytest.raises(FileNotFoundError):
        zfd.simulate("hold", duration=0.01).to_mcap(tmp_path / "no" / "dir" / "x.mcap")


def test_bad_models(tmp_path):
    with pytest.raises(zfd.UrdfError):
        zfd.Robot.from_urdf("<robot name='x'><link name='a'/><joint name='j' type='revolute'>")
    with pytest.raises(zfd.UrdfError):
        zfd.Robot.from_urdf(
            "<robot name='x'><link name='a'/><link name='b'/>"
            "<joint name='j' type='revolute'><parent link='a'/><child link='zzz'/>"
            "<limit lower='-1' upper='1' effort='1' velocity='1'/></joint></robot>"
        )
    with pytest.raises(zfd.ModelError):
        zfd.Robot.from_json('{"not_a_field": 1}')
    p = tmp_path / "bad.json"
    p.write_text("{ this is not json")
    with pytest.raises(zfd.ModelError):
        zfd.Robot.from_json(p)
    text = zfd.Robot.paper_arm().to_json().replace('"mass": ', '"mass": -', 1)
    with pytest.raises(zfd.ModelError, match="negative"):
        zfd.Robot.from_json(text)
    with pytest.raises(ValueError, match='cannot lock joint "nope"'):
        zfd.Robot.from_urdf(zfd.Robot.paper_arm().to_urdf(), locked_joints={"nope": 0.0})
    with pytest.raises(zfd.ModelError):
        zfd.Pmsm(pole_pairs=4, rs=-1.0, ld=1e-3, lq=1e-3, flux_linkage=0.01, rotor_inertia=1e-5)
    with pytest.raises(TypeError):
        zfd.Pmsm(rs=1.0)
    with pytest.raises(ValueError, match="unknown preset"):
        zfd.Pmsm("C")
    with pytest.raises(zfd.LogError):
        bad = tmp_path / "bad.mcap"
        bad.write_bytes(b"not an mcap file at all")
        zfd.read_mcap(bad)
    with pytest.raises(ValueError):
        zfd.simulate("hold", robot=str(tmp_path / "arm.txt"))


def test_bad_options():
    r = zfd.Robot.paper_arm()
    with pytest.raises(ValueError, match="unknown mode"):
        zfd.Compensator(r, "turbo")
    with pytest.raises(ValueError, match="unknown sign"):
        zfd.Compensator(r, sign="cube")
    with pytest.raises(ValueError):
        zfd.Compensator(r, sign="tanh", velocity_scale=0.0)
    with pytest.raises(ValueError):
        zfd.Compensator(r, coulomb_gain=float("nan"))
    with pytest.raises(ValueError, match="unknown scenario"):
        zfd.simulate("fly")
    with pytest.raises(ValueError, match="unknown mode"):
        zfd.simulate("hold", mode="turbo")
    with pytest.raises(ValueError, match="duration"):
        zfd.simulate("hold", duration=-1)
    with pytest.raises(ValueError, match="decimate"):
        zfd.simulate("hold", duration=0.01, decimate=0)
    with pytest.raises(ValueError, match="substeps"):
        zfd.simulate("hold", duration=0.01, substeps=0)
    with pytest.raises(ValueError, match="coulomb_gain must be >= 0"):
        zfd.simulate("hold", duration=0.01, coulomb_gain=-1)
    with pytest.raises(ValueError, match="startup_amplitude needs startup_comp"):
        zfd.simulate("hold", duration=0.01, startup_amplitude=0.5)
    with pytest.raises(ValueError, match="startup_amplitude must be in"):
        zfd.simulate("hold", duration=0.01, startup_comp=True, startup_amplitude=4)
    with pytest.raises(ValueError, match="hand_inertia must be in"):
        zfd.simulate("drag-j2", duration=0.01, hand_inertia=-0.3)
    with pytest.raises(ValueError, match="applies to a hand on joints"):
        zfd.simulate("cartesian-drag", duration=0.01, hand_inertia=0.3)
    with pytest.raises(TypeError):
        zfd.simulate("hold", duration=0.01, no_such_option=1)
    with pytest.raises(OverflowError):
        zfd.simulate("hold", duration=0.01, seed=-1)
    m = zfd.Pmsm("A")
    with pytest.raises(ValueError, match="strictly increasing"):
        m.simulate([0.0, 1e-5, 1e-5], 0.0, 1.0)
    with pytest.raises(ValueError, match=r"uq: expected a scalar or shape \(3,\)"):
        m.simulate([0.0, 1e-5, 2e-5], 0.0, [1.0, 2.0])
    with pytest.raises(ValueError, match="not finite"):
        m.simulate([0.0, 1e-5], [0.0, np.nan], 1.0)
    with pytest.raises(ValueError, match="substeps"):
        m.simulate([0.0, 1e-5], 0.0, 1.0, substeps=0)
    with pytest.raises(ValueError, match="initial_state"):
        m.simulate([0.0, 1e-5], 0.0, 1.0, initial_state={"x": 1.0})


def test_a_trace_too_large_for_memory_is_refused_up_front():
    # 600 s at every tick would be 16 GB of trace: refused before the run,
    # with the decimation that fits; a decimated one of the same run starts
    import time

    t0 = time.perf_counter()
    with pytest.raises(zfd.SimulationError, match=r"decimate=1 would take .* GB .* pass decimate=\d+ or more"):
        zfd.simulate(duration=600)
    assert time.perf_counter() - t0 < 1.0
    tr = zfd.simulate("hold", duration=0.01, decimate=1)
    assert len(tr) == 100
