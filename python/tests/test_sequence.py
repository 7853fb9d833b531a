"""`Correlator` over a 6-frame capture equals `process`; `process` equals `dicurve process`."""

import json
import pathlib

import numpy as np

import dicurve
from conftest import COLUMNS, copy, fronts, same


def test_correlator_equals_process(capture6, tmp_path):
    out = tmp_path / "out"
    s = dicurve.process(capture6, out)
    assert s["frames"] == 6 and s["failed"] == 0
    frames = fronts(out)
    assert len(frames) == 6 and frames[0]["role"] == "reference"
    c = dicurve.Correlator(capture6 / frames[0]["file"])
    for f in frames[1:]:
        field = c.correlate(capture6 / f["file"], field=f["field_mv_per_m"])
        d = out / "front" / f["id"]
        for name, npy in COLUMNS.items():
            assert same(getattr(field, name), np.load(d / f"{npy}.npy")), (f["id"], name)
        assert same(field.status, np.load(d / "status.npy"))
        assert field.to_csv() == (d / "field.csv").read_text()
        assert field.reference_index == 0


def test_incremental_correlator_follows_the_sequence(capture6):
    frames = sorted((capture6 / "front").glob("*.tif"))
    truth = {pathlib.Path(f["file"]).name: f["truth"]["at_centre"]["strain"]
             for f in json.loads((capture6 / "truth.json").read_text())["frames"]}
    c = dicurve.Correlator(frames[0], reference="incremental")
    assert c.settings["reference"] == "incremental"
    for k, f in enumerate(frames[1:], start=1):
        field = c.correlate(f)
        assert field.reference_index == k - 1
        ok = field.strain_status == 0
        assert ok.sum() > 0.8 * ok.size
        # the accumulated uniform strain against the analytic truth (within 5 median sigmas)
        t = truth[f.name]
        for comp in ("exx", "eyy"):
            got = np.median(getattr(field, comp)[ok])
            sigma = np.median(getattr(field, "sigma_" + comp)[ok])
            assert abs(got - t[comp]) < 5 * sigma + 1e-5, (f.name, comp, got, t[comp], sigma)


def test_process_equals_the_cli(capture6, cli, tmp_path):
    a, b = copy(capture6, tmp_path / "a"), copy(capture6, tmp_path / "b")
    events = []
    s = dicurve.process(a, a / "out", progress=events.append)
    cli("process", b, "-o", b / "out", "--quiet")
    assert s["frames"] == 6 and s["summary"].endswith("summary.json")
    assert any(e["stage"] == "correlate" and e["state"] == "done" for e in events)
    for f in fronts(a / "out")[1:]:
        for name in ["field.csv", "u.npy", "v.npy", "eyy.npy", "sigma_u.npy", "status.npy"]:
            pa, pb = a / "out" / "front" / f["id"] / name, b / "out" / "front" / f["id"] / name
            assert pa.read_bytes() == pb.read_bytes(), (f["id"], name)
    ja, jb = (untimed(json.loads((p / "out" / "summary.json").read_text())) for p in (a, b))
    assert ja == jb


def untimed(v):
    """A summary without its timings and the capture folder's name (all else must agree)."""
    if isinstance(v, dict):
        return {k: untimed(x) for k, x in v.items() if k not in ("timings", "capture")}
    if isinstance(v, list):
        return [untimed(x) for x in v]
    return v


def test_curvature_equals_the_cli(cli, tmp_path):
    cli("synth", "--case", "side", "--noise", 0.01, "-o", tmp_path)
    side = tmp_path / "side.tif"
    cli("curvature", side, "--px-per-mm", 40, "-o", tmp_path / "c.csv",
        "--profiles", tmp_path / "prof")
    rows = (tmp_path / "c.csv").read_text().splitlines()
    m = dicurve.curvature(side, px_per_mm=40)
    assert m.csv_row(str(side)) == rows[1]
    assert m.kappa_profile_csv() == (tmp_path / "prof" / "side.kappa_profile.csv").read_text()
    truth = json.loads((tmp_path / "truth.json").read_text())
    assert m.chord_px > 0 and m.centre_line.shape[1] == 2 and m.arc_px.shape == m.kappa_per_px.shape
    assert abs(m.curvature_per_mm - m.curvature_per_px * 40) < 1e-12
    # arrays give the same measurement
    img = dicurve.read_frame(side)
    assert dicurve.curvature(img.image, px_per_mm=40).csv_row(str(side)) == rows[1]
    assert "truth" in truth
    # options are the library's
    n = dicurve.curvature(side, kappa_window_px=80.0, root_side="left")
    assert n.to_dict()["kappa_window_px"] == 80.0
