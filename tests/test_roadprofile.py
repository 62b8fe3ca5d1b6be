"""Measured road profiles: reading, driving at a speed, and ISO 8608 classification against
profiles of known PSD (a synthesized ISO 8608 profile, and isdref's own eq. 14 and random-walk
roads, whose sampled PSD is a closed form in :mod:`isdref.road`)."""
import json
from importlib import resources

import numpy as np
import pytest

from isdref import engine, mjengine, roadprofile as rp
from isdref.errors import IsdrefError
from isdref.road import GRADES, Road
from test_cli import run

EXAMPLE = resources.files("isdref.data").joinpath("roads", "iso8608_class_c.csv")


def _from_road(road, length, dt, seed):
    """A profile sampled from one of isdref's random roads at its speed (dx = u dt)."""
    n = int(round(length / (road.speed * dt)))
    z = road.sample(n, dt, np.random.default_rng(seed))
    return rp._profile(np.stack([road.speed * dt * np.arange(z.size), z]), ("z",), "road", "")


@pytest.mark.parametrize("grade", list("ABCDEFGH"))
def test_a_synthesized_profile_is_classified_with_its_class_and_gd(grade):
    gd = GRADES[grade]                             # the class's geometric mean, ISO 8608
    for seed in range(3):
        c = rp.classify_profile(rp.synthesize_profile(gd, 2000.0, 0.1, seed))
        assert c.iso_class == grade
        # one realization of 2 km: exact amplitudes, random phases; measured |error| <= 1.1 %
        # over 10 seeds (the scatter of 23 third-octave bands of a Welch estimate)
        assert abs(c.gd_n0 / gd - 1) < 0.03
        assert abs(c.waviness - 2.0) < 0.03 and abs(c.gd_n0_free / gd - 1) < 0.05
        assert c.road_gq == c.gd_n0 / 2


def test_the_waviness_of_a_profile_is_recovered():
    c = rp.classify_profile(rp.synthesize_profile(1e-4, 2000.0, 0.1, 0, waviness=2.5))
    assert abs(c.waviness - 2.5) < 0.03 and abs(c.gd_n0_free / 1e-4 - 1) < 0.05
    assert c.scatter > 0.1        # a w = 2.5 profile is far from the classes' w = 2 line


@pytest.mark.parametrize("kind", ["white-velocity", "filtered"])
def test_the_psd_of_isdrefs_roads_is_twice_their_gq(kind):
    # an independent closed form: the sampled PSD of the exact OU / Wiener steps
    # (Road.sampled_psd), in space Gd(n) = u G(f = n u); isdref reads Gq two-sided
    road, dt = Road(kind=kind, gq=1e-4, speed=20.0), 1e-3
    for seed in range(2):
        c = rp.classify_profile(_from_road(road, 20000.0, dt, seed))
        model = road.speed * road.sampled_psd(c.centres * road.speed, dt)
        high = c.centres > 0.2
        # above 0.2 cycles/m a band holds >= 38 bins of ~60 half-overlapping segments:
        # ~3 % scatter, 4 SD
        assert np.all(np.abs(c.psd[high] / model[high] - 1) < 0.12)
        if kind == "white-velocity":            # a pure n^-2 road: Gd(n0) = 2 Gq
            assert abs(c.gd_n0 / 2e-4 - 1) < 0.03     # measured <= 0.6 % at 20 km


def test_a_profile_too_short_for_two_octaves_is_refused():
    with pytest.raises(IsdrefError, match="two octaves"):
        rp.classify_profile(rp.synthesize_profile(1e-4, 20.0, 0.1, 0))


def test_iso_classes_have_the_limits_of_the_standard():
    assert [rp.iso_class(g) for g in (31.9e-6, 32e-6, 127e-6, 128e-6, 131072e-6, 1.0)] == \
        ["A", "B", "B", "C", "H", "H"]
    with pytest.raises(IsdrefError):
        rp.iso_class(float("nan"))


def test_the_shipped_example_is_what_synthesize_writes_and_is_class_c(tmp_path):
    made = rp.write_profile(rp.synthesize_profile(GRADES["C"], 1000.0, 0.2, 0), tmp_path / "c.csv")
    assert made.read_bytes() == EXAMPLE.read_bytes()
    c = rp.classify_profile(rp.read_profile(str(EXAMPLE)))
    assert c.iso_class == "C" and abs(c.gd_n0 / GRADES["C"] - 1) < 0.06


def test_write_and_read_round_trip_and_units(tmp_path):
    p = rp.synthesize_profile(1e-4, 200.0, 0.25, 3)
    back = rp.read_profile(rp.write_profile(p, tmp_path / "p.csv"))
    assert np.array_equal(back.distance, np.round(p.distance, 6))
    assert np.max(np.abs(back.elevation - p.elevation)) <= 5e-7
    with pytest.raises(IsdrefError, match="exists"):
        rp.write_profile(p, tmp_path / "p.csv")
    mm = tmp_path / "mm.csv"
    x = np.arange(100) * 0.5
    mm.write_text("distance_m,left_mm,right_mm\n" + "\n".join(
        f"{a},{10 * np.sin(a)},{-3.0}" for a in x))
    two = rp.read_profile(mm)
    assert two.tracks == ("left_mm", "right_mm")
    assert np.allclose(two.elevation[0], 0.01 * np.sin(x)) and np.all(two.elevation[1] == -3e-3)
    assert two.track_index("right_mm") == 1 and not two.resampled


def test_unevenly_spaced_points_are_resampled(tmp_path):
    f = tmp_path / "u.csv"
    x = np.cumsum(np.r_[0.0, np.tile([0.1, 0.3], 50)])
    f.write_text("distance_m,elevation_m\n" + "\n".join(f"{a},{2 * a}" for a in x))
    p = rp.read_profile(f)
    assert p.resampled and np.isclose(p.spacing, 0.2)
    assert np.allclose(p.elevation[0], 2 * p.distance)      # a line stays a line


@pytest.mark.parametrize("text, message", [
    ("", "empty"),
    ("1,2\n3,4\n", "header of column names"),
    ("d,d\n" + "\n".join(f"{i},{i}" for i in range(100)), "a name of its own"),
    ("d_km,z\n" + "\n".join(f"{i},{i}" for i in range(100)), "is in km"),
    ("d,z\n", "no data"),
    ("d,z\n" + "\n".join(f"{i},{1e300 * i}" for i in range(100)), "is no road"),
    ("d,z\n" + "\n".join(f"{i},{i}" for i in range(10)), "at least 64"),
    ("d,z\n" + "\n".join(f"{i % 50},{i}" for i in range(100)), "does not increase"),
    ("d,z\n" + "\n".join(f"{i},{'nan' if i == 7 else i}" for i in range(100)), "finite"),
    ("d,z\n" + "\n".join(f"{i},x" for i in range(100)), "could not convert"),
    ("d,z,a,b\n1,2,3,4\n", "must name"),
])
def test_bad_profiles_get_one_clear_line(tmp_path, text, message):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(IsdrefError, match=message):
        rp.read_profile(f)
    with pytest.raises(IsdrefError, match="no such file"):
        rp.read_profile(tmp_path / "missing.csv")


def test_a_measured_road_is_the_profile_at_the_speed():
    p = rp.synthesize_profile(1e-4, 200.0, 0.25, 1)
    road = rp.MeasuredRoad(p, speed=12.5, start=10.0)
    z = road.path(1000, 1e-3)
    assert np.array_equal(z, np.interp(10.0 + 12.5e-3 * np.arange(1001), p.distance,
                                       p.elevation[0]))
    with pytest.raises(IsdrefError, match="needs 250 m of road"):
        road.path(20000, 1e-3)
    with pytest.raises(IsdrefError, match="no track"):
        rp.MeasuredRoad(p, track="left")
    x = np.arange(-50.0, 50.0, 0.25)              # distances may start below zero
    shifted = rp._profile(np.stack([x, np.sin(x)]), ("z",), "shifted", "")
    far = rp.MeasuredRoad(shifted, speed=10.0).path(9000, 1e-3)
    # linear interpolation between points 0.25 m apart errs by at most h^2 / 8 max|sin''|
    assert np.allclose(far, np.sin(-50.0 + 1e-2 * np.arange(9001)), rtol=0, atol=0.25**2 / 8)
    with pytest.raises(IsdrefError, match="needs 100 m"):
        rp.MeasuredRoad(shifted, speed=10.0).path(10000, 1e-3)


def test_both_engines_drive_a_measured_road_alike():
    road = rp.MeasuredRoad(rp.read_profile(str(EXAMPLE)), speed=20.0)
    fast = engine.simulate("S4", law="pdd", duration=5.0, road=road)
    mj = mjengine.simulate("S4", law="pdd", duration=5.0, road=road)
    # the engines' agreement on any road path (test_engine: RK4 in both, same law code)
    assert np.allclose(fast.J, mj.J, rtol=1e-9, atol=0)
    z = road.path(5000, 1e-3)
    same = engine.simulate("S4", law="pdd", duration=5.0, road_paths=z[None])
    assert np.array_equal(fast.J, same.J)
    with pytest.raises(IsdrefError, match="one seed"):
        engine.simulate("S4", seeds=[0, 1], duration=5.0, road=road)


def test_the_command_line_classifies_makes_and_drives_profiles(tmp_path):
    out = run("road", "classify", str(EXAMPLE), "--json")
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["tracks"][0]["iso_class"] == "C" and res["profile"]["samples"] == 5000
    f = tmp_path / "b.csv"
    assert run("road", "make", "--iso-class", "B", "--length", "500", "--out", str(f)).returncode == 0
    assert "class B" in run("road", "classify", str(f)).stdout
    assert run("road", "make", "--iso-class", "B", "--out", str(f)).returncode == 2
    sim = run("simulate", "S4", "--road-file", str(EXAMPLE), "--duration", "5", "--json")
    assert sim.returncode == 0, sim.stderr
    r = json.loads(sim.stdout)["road"]
    assert r["kind"] == "profile" and r["iso8608"]["iso_class"] == "C" and r["speed"] == 20.0
    text = run("simulate", "S4", "--road-file", str(EXAMPLE), "--duration", "5").stdout
    assert "measured road" in text and "class C" in text
    for bad in (("--grade", "B"), ("--seeds", "2"), ("--duration", "60"), ("--track", "9")):
        res = run("simulate", "S4", "--road-file", str(EXAMPLE), "--duration", "5", *bad)
        assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, bad


def test_the_vehicles_drive_a_measured_road_in_both_engines(tmp_path):
    from isdref import vehiclesim
    two = tmp_path / "two.csv"
    p = rp.synthesize_profile(GRADES["C"], 200.0, 0.1, 4)
    q = rp.synthesize_profile(GRADES["C"], 200.0, 0.1, 5)
    two.write_text("distance_m,left_m,right_m\n" + "\n".join(
        f"{x:.3f},{a:.7f},{b:.7f}" for x, a, b in zip(p.distance, p.elevation[0], q.elevation[0])))
    road = rp.MeasuredRoad(rp.read_profile(two), speed=20.0, start=3.0)
    fast = vehiclesim.evaluate("wang2024_full", "pdd", road, duration=3.0, warmup=0.5)
    mj = vehiclesim.evaluate("wang2024_full", "pdd", road, duration=3.0, warmup=0.5,
                             engine="mujoco")
    for c in fast["corners"]:
        for k in ("J1", "J2", "J3"):      # the vehicles' cross-engine threshold: round-off
            assert mj["corners"][c][k]["mean"] == pytest.approx(fast["corners"][c][k]["mean"],
                                                                rel=1e-8)
    assert fast["body"]["roll_acc"]["mean"] > 0.05          # two tracks: the body rolls
    one = rp.MeasuredRoad(rp.read_profile(str(EXAMPLE)), speed=20.0, start=3.0)
    level = vehiclesim.evaluate("wang2024_full", "pdd", one, duration=3.0, warmup=0.5)
    assert level["body"]["roll_acc"]["mean"] < 1e-12         # one track under both sides
    with pytest.raises(IsdrefError, match="rear wheels need"):
        vehiclesim.evaluate("wang2024_half", "pdd", rp.MeasuredRoad(road.profile, 20.0),
                            duration=1.0, warmup=0.0)
    with pytest.raises(IsdrefError, match="one seed"):
        vehiclesim.evaluate("wang2024_half", "pdd", road, seeds=(0, 1), duration=1.0,
                            warmup=0.0)
    out = run("vehicle", "half", "--road-file", str(EXAMPLE), "--duration", "3", "--warmup", "1",
              "--json")
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["input"] == "measured" and res["road"]["start_m"] > 2.6
    assert res["linear_fixed_dampers"]["rms"] is None


def test_writing_a_profile_never_touches_a_file_it_did_not_make(tmp_path):
    import os
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    # the old temporary name, planted as a symlink to someone's file
    (tmp_path / f".race.csv.{os.getpid()}.tmp").symlink_to(victim)
    rp.write_profile(rp.synthesize_profile(1e-4, 100.0, 0.5, 0), tmp_path / "race.csv")
    assert victim.read_text() == "precious" and not (tmp_path / "race.csv").is_symlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [f".race.csv.{os.getpid()}.tmp", "race.csv", "victim.txt"])    # no temporary left
    with pytest.raises(IsdrefError, match="no folder"):
        rp.write_profile(rp.synthesize_profile(1e-4, 100.0, 0.5, 0), tmp_path / "no" / "p.csv")
    with pytest.raises(IsdrefError, match="file name"):
        rp.write_profile(rp.synthesize_profile(1e-4, 100.0, 0.5, 0), "")


@pytest.mark.parametrize("args, error", [
    (dict(gd_n0=1e-3, length=1e9), IsdrefError),                 # 1e10 samples: refused
    (dict(gd_n0=1e-3, waviness=400.0), rp.NumericalError),        # overflows: no profile
    (dict(gd_n0=1e-15), IsdrefError),                             # below the CSV's resolution
    (dict(gd_n0=1e-3, length=1e-2, spacing=1e-7), IsdrefError)])
def test_profiles_that_cannot_be_made_or_written_are_refused(args, error):
    with pytest.raises(error):
        rp.synthesize_profile(**args)


def test_track_options_are_checked_on_the_command_line():
    for bad in (("--road-file", str(EXAMPLE), "--track", "\u00b2"), ("--track", "1"),
                ("--road-start", "5")):
        res = run("simulate", "S4", "--duration", "1", *bad)
        assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, bad
    assert run("road", "classify", str(EXAMPLE), "--track", "\u0661").returncode == 2


def test_a_flat_road_raises_no_growth_warning(tmp_path):
    f = tmp_path / "flat.csv"
    f.write_text("distance_m,elevation_m\n" + "\n".join(f"{0.1 * i:.1f},0.0" for i in range(2000)))
    out = run("simulate", "S4", "--road-file", str(f), "--duration", "5")
    assert out.returncode == 0 and "warning" not in out.stderr
