"""`correlate` on files and arrays gives exactly what `dicurve correlate` writes."""

import numpy as np
import pytest

import dicurve
from conftest import assert_field_is_cli, same


def words_of(path, bits, msb):
    """The storage words of a synth TIFF, from its normalised pixels (code = pixel * top code)."""
    f = dicurve.read_frame(path)
    assert f.bit_depth == bits
    codes = np.rint(f.image.astype(np.float64) * (2**bits - 1)).astype(np.uint16)
    return codes << (16 - bits) if msb else codes


@pytest.fixture(scope="module")
def cli14(pair14, cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("cli14")
    a = pair14 / "asis"
    cli("correlate", a / "ref.tif", a / "def.tif", "--formats", "csv,npy", "-o", out / "f")
    return out / "f"


def test_paths_give_the_cli_field_bit_for_bit(pair14, cli14):
    a = pair14 / "asis"
    f = dicurve.correlate(a / "ref.tif", str(a / "def.tif"))
    assert f.valid > 0.9 * f.status.size
    assert_field_is_cli(f, cli14)


def test_arrays_give_the_same_field_as_paths(pair14, cli14):
    a, m = pair14 / "asis", pair14 / "msb"
    # uint16 as-is and MSB-aligned words (detected, then given), float32 and float64 pixels
    r14, d14 = words_of(a / "ref.tif", 14, False), words_of(a / "def.tif", 14, False)
    rm, dm = words_of(m / "ref.tif", 14, True), words_of(m / "def.tif", 14, True)
    assert rm.max() % 4 == 0 and r14.max() < 16384
    rf, df = dicurve.read_frame(a / "ref.tif").image, dicurve.read_frame(a / "def.tif").image
    for ref, de, opts in [
        (r14, d14, {}),
        (r14, d14, {"bit_depth": "14"}),
        (rm, dm, {}),
        (rm, dm, {"bit_depth": "14msb"}),
        (rf, df, {}),
        (rf.astype(np.float64), df.astype(np.float64), {}),
        (dicurve.read_frame(a / "ref.tif"), dicurve.read_frame(a / "def.tif"), {}),
    ]:
        assert_field_is_cli(dicurve.correlate(ref, de, **opts), cli14)
    # the MSB-aligned files correlate to the same field too
    assert_field_is_cli(dicurve.correlate(m / "ref.tif", m / "def.tif"), cli14)


def test_uint8_arrays_agree_with_the_cli(pair8, cli, tmp_path):
    cli("correlate", pair8 / "ref.tif", pair8 / "def.tif", "--formats", "csv,npy", "-o", tmp_path / "f")
    r = np.rint(dicurve.read_frame(pair8 / "ref.tif").image * 255).astype(np.uint8)
    d = np.rint(dicurve.read_frame(pair8 / "def.tif").image * 255).astype(np.uint8)
    assert_field_is_cli(dicurve.correlate(r, d), tmp_path / "f")


def test_options_agree_with_the_cli(pair14, cli, tmp_path):
    a = pair14 / "asis"
    cli("correlate", a / "ref.tif", a / "def.tif", "--formats", "csv,npy", "--subset", 21,
        "--step", 5, "--roi", "20,30,300,200", "--strain-window", 7, "--strain-order", 2,
        "--strain-measure", "log", "--prefilter", "auto", "--min-zncc", 0.95, "-o", tmp_path / "f")
    f = dicurve.correlate(a / "ref.tif", a / "def.tif", subset=21, step=5, roi=(20, 30, 300, 200),
                          strain_window=7, strain_order=2, strain_measure="log", prefilter="auto",
                          min_zncc=0.95)
    assert_field_is_cli(f, tmp_path / "f")
    assert f.settings["subset"] == 21 and f.settings["strain_measure"] == "log"


def test_automatic_subset_and_window_agree_with_the_cli(pair14, cli, tmp_path):
    a = pair14 / "asis"
    cli("correlate", a / "ref.tif", a / "def.tif", "--formats", "csv,npy", "--subset", "auto",
        "--target-sigma", 0.02, "--strain-window", "auto", "--target-strain-noise", 0.002,
        "-o", tmp_path / "f")
    f = dicurve.correlate(a / "ref.tif", a / "def.tif", subset="auto", target_sigma=0.02,
                          strain_window="auto", target_strain_noise=0.002)
    assert_field_is_cli(f, tmp_path / "f")
    assert f.settings["subset"] == "auto" and f.settings["max_sigma"] == 0.02
    assert f.settings["strain_window"] == "auto"
    ok = f.status == 0
    assert ok.sum() > 100 and np.all(f.sigma_u[ok] <= 0.02) and np.all(f.sigma_v[ok] <= 0.02)
    assert np.all(f.subset_px[ok] >= 9)


def test_shapes_and_mask_agree_with_the_cli(pair14, cli, tmp_path):
    a = pair14 / "asis"
    roi = tmp_path / "roi.toml"
    roi.write_text('[[shapes]]\nshape = "circle"\ncentre = [160, 120]\nradius = 90\n'
                   '[[shapes]]\nshape = "rectangle"\nmode = "cut"\nrect = [140, 100, 180, 140]\n')
    cli("correlate", a / "ref.tif", a / "def.tif", "--formats", "csv,npy", "--roi-file", roi,
        "-o", tmp_path / "f")
    shapes = [{"shape": "circle", "centre": [160, 120], "radius": 90},
              {"shape": "rectangle", "mode": "cut", "rect": [140, 100, 180, 140]}]
    f = dicurve.correlate(a / "ref.tif", a / "def.tif", shapes=shapes)
    assert_field_is_cli(f, tmp_path / "f")
    assert (f.status == dicurve.STATUS_NAMES.index("outside-mask")).sum() > 0
    # the same region as a bool mask
    yy, xx = np.mgrid[0:240, 0:320]
    inside = ((xx - 160) ** 2 + (yy - 120) ** 2 <= 90**2) & ~((xx >= 140) & (xx < 180) & (yy >= 100) & (yy < 140))
    g = dicurve.correlate(a / "ref.tif", a / "def.tif", mask=inside)
    assert same(g.status, f.status)


def test_field_metadata_and_names(pair14):
    a = pair14 / "asis"
    f = dicurve.correlate(a / "ref.tif", a / "def.tif", threads=1)
    assert f.status_names[0] == "ok" and f.status_names == dicurve.STATUS_NAMES
    assert f.grid["step"] == dicurve.defaults()["step"]
    items = {row["item"] for row in f.specification}
    assert "subset" in items, items
    d = f.to_dict()
    assert same(d["u"], f.u) and d["metadata"]["settings"]["subset"] == dicurve.defaults()["subset"]
    assert f.u.shape == (f.grid["ny"], f.grid["nx"])


def test_synth_arrays_correlate_to_their_truth():
    s = dicurve.synth(240, 180, deformation={"kind": "affine", "u0": 1.25, "v0": -0.5, "ux": 0.0,
                      "uy": 0.0, "vx": 0.0, "vy": 0.0, "cx": 120, "cy": 90}, noise=0.002, bits=16)
    assert s["reference"].dtype == np.float32 and s["reference_words"].dtype == np.uint16
    f = dicurve.correlate(s["reference"], s["deformed"])
    ok = f.status == 0
    assert ok.sum() > 0.9 * ok.size
    assert abs(np.median(f.u[ok]) - 1.25) < 0.01 and abs(np.median(f.v[ok]) + 0.5) < 0.01
    g = dicurve.correlate(s["reference_words"], s["deformed_words"])
    assert g.valid > 0.9 * ok.size


def test_derived_quantities_and_all_columns_agree_with_the_cli(pair14, cli, tmp_path):
    a = pair14 / "asis"
    cli("correlate", a / "ref.tif", a / "def.tif", "--fields", "all", "--px-per-mm", 40,
        "-o", tmp_path / "f")
    f = dicurve.correlate(a / "ref.tif", a / "def.tif", px_per_mm=40)
    text = (tmp_path / "f" / "field.csv").read_text()
    assert f.to_csv("all") == text
    # the derived arrays are the columns written (6 decimals: within half their last digit)
    rows = [l.split(",") for l in text.splitlines()]
    head, body = rows[0], rows[1:]
    d = f.derived
    for name in ["e1", "e2", "angle_deg", "max_shear", "eq_strain", "rotation_deg"]:
        col = np.array([float(r[head.index(name)]) for r in body]).reshape(f.u.shape)
        got = d[name]
        assert same(np.isnan(col), np.isnan(got)), name
        ok = ~np.isnan(col)
        assert ok.sum() > 0.8 * ok.size and np.abs(got[ok] - col[ok]).max() <= 5e-7 + 1e-12, name
