"""Shared fixtures: the `dicurve` binary (built by `cargo build --release`), frames rendered by
the library's analytic synth (`dicurve synth`), and readers of what the CLI writes.

The binary is `$DICURVE_BIN`, else `$CARGO_TARGET_DIR/release/dicurve`, else the workspace's
`target/release/dicurve`; a test fails (never skips) when it is missing.
"""

import json
import os
import pathlib
import shutil
import subprocess

import numpy as np
import pytest

import dicurve

ROOT = pathlib.Path(__file__).resolve().parents[2]

# the per-point arrays of Field and the CLI's .npy export of each
COLUMNS = {
    "x": "x", "y": "y", "u": "u", "v": "v", "exx": "exx", "eyy": "eyy", "exy": "exy",
    "zncc": "zncc", "sigma_u": "sigma_u", "sigma_v": "sigma_v", "sigma_exx": "sigma_exx",
    "sigma_eyy": "sigma_eyy", "sigma_exy": "sigma_exy", "subset_px": "subset",
}


def binary() -> pathlib.Path:
    if os.environ.get("DICURVE_BIN"):
        return pathlib.Path(os.environ["DICURVE_BIN"])
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    if not target.is_absolute():
        target = ROOT / target
    return target / "release" / "dicurve"


@pytest.fixture(scope="session")
def cli():
    b = binary()
    assert b.is_file(), f"{b} missing: run `cargo build --release` first (or set DICURVE_BIN)"

    def run(*args, check=True):
        p = subprocess.run([str(b), *map(str, args)], capture_output=True, text=True)
        if check:
            assert p.returncode == 0, f"dicurve {' '.join(map(str, args))}: {p.stderr}"
        return p

    return run


def same(a, b) -> bool:
    """Equal bit for bit (NaN where the other is NaN)."""
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True)


def assert_field_is_cli(field, out: pathlib.Path):
    """`field` holds exactly the arrays and field.csv `dicurve correlate` wrote into `out`."""
    for name, npy in COLUMNS.items():
        assert same(getattr(field, name), np.load(out / f"{npy}.npy")), name
    assert same(field.status, np.load(out / "status.npy"))
    assert same(field.strain_status, np.load(out / "strain_status.npy"))
    assert field.to_csv() == (out / "field.csv").read_text()


@pytest.fixture(scope="session")
def pair14(tmp_path_factory, cli):
    """A 14-bit as-is and a 14-bit MSB-aligned TIFF pair of the same analytic strain case."""
    d = tmp_path_factory.mktemp("pair14")
    common = ["--case", "strain", "--strain", "0.01,-0.004", "--shift", "1.3,-0.6",
              "--width", 320, "--height", 240, "--noise", 0.004, "--bits", 14]
    cli("synth", *common, "-o", d / "asis")
    cli("synth", *common, "--msb", "-o", d / "msb")
    return d


@pytest.fixture(scope="session")
def pair8(tmp_path_factory, cli):
    d = tmp_path_factory.mktemp("pair8")
    cli("synth", "--case", "strain", "--strain", "0.008,0.003", "--width", 320, "--height", 240,
        "--noise", 0.004, "--bits", 8, "-o", d)
    return d


@pytest.fixture(scope="session")
def capture6(tmp_path_factory, cli):
    """A synthetic 6-frame capture (`dicurve synth --frames 6`) whose front frames also write .npy."""
    d = tmp_path_factory.mktemp("capture") / "cap"
    cli("synth", "--case", "strain", "--strain", "0.01,0.004", "--frames", 6, "--width", 320,
        "--height", 240, "--noise", 0.004, "-o", d)
    m = d / "capture.toml"
    m.write_text(m.read_text() + '\n[dic]\nformats = ["csv", "npy"]\n')
    return d


def fronts(out: pathlib.Path):
    """The front frames of a processed capture in capture order (capture.json), reference first."""
    cap = json.loads((out / "capture.json").read_text())
    return [f for f in cap["frames"] if f["view"] == "front"]


def copy(src: pathlib.Path, dst: pathlib.Path) -> pathlib.Path:
    shutil.copytree(src, dst)
    return dst
