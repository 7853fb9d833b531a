"""Bad options and files raise the documented exceptions with the library's message; the GIL is
released during a full-frame correlation; Ctrl-C interrupts it within 1 s."""

import _thread
import threading
import time

import numpy as np
import pytest

import dicurve


def test_bad_options_are_value_errors_with_the_library_message(pair14, cli, tmp_path):
    a = pair14 / "asis"
    with pytest.raises(dicurve.DicurveValueError) as e:
        dicurve.correlate(a / "ref.tif", a / "def.tif", subset=14)
    assert isinstance(e.value, ValueError) and isinstance(e.value, dicurve.DicurveError)
    p = cli("correlate", a / "ref.tif", a / "def.tif", "--subset", 14, "-o", tmp_path / "x", check=False)
    assert p.returncode == 2
    reason = str(e.value).split("invalid parameter: ")[1]
    assert reason in p.stderr, (reason, p.stderr)
    with pytest.raises(ValueError, match="unknown field `subsett`"):
        dicurve.correlate(a / "ref.tif", a / "def.tif", subsett=15)
    with pytest.raises(ValueError, match="strain_measure|unknown variant"):
        dicurve.correlate(a / "ref.tif", a / "def.tif", strain_measure="cauchy")
    with pytest.raises(ValueError, match="reference mode|unknown variant"):
        dicurve.Correlator(a / "ref.tif", reference="sideways")
    with pytest.raises(ValueError, match="bit depth"):
        dicurve.read_frame(a / "ref.tif", bit_depth="17")
    with pytest.raises(ValueError, match="threshold|unknown field"):
        dicurve.curvature(a / "ref.tif", threshhold=0.5)
    with pytest.raises(ValueError, match="2-D array"):
        dicurve.correlate(np.zeros((3, 4, 5), np.float32), np.zeros((3, 4, 5), np.float32))
    with pytest.raises(ValueError, match="fraction of full scale"):
        dicurve.correlate(np.full((50, 50), 2.0, np.float32), np.zeros((50, 50), np.float32))
    with pytest.raises(ValueError, match="mismatched"):
        dicurve.correlate(np.zeros((60, 50), np.float32), np.zeros((50, 60), np.float32))


def test_files(tmp_path):
    with pytest.raises(FileNotFoundError) as e:
        dicurve.read_frame(tmp_path / "missing.tif")
    assert isinstance(e.value, dicurve.DicurveFileNotFoundError)
    assert str(tmp_path / "missing.tif") in str(e.value)
    bad = tmp_path / "bad.tif"
    bad.write_bytes(b"II*\x00 not a tiff at all")
    with pytest.raises(OSError) as e:
        dicurve.correlate(bad, bad)
    assert isinstance(e.value, dicurve.DicurveError) and "bad.tif" in str(e.value)
    # a capture folder that is not there is the library's capture error (not an OSError)
    with pytest.raises(dicurve.DicurveError, match="no-capture: not a folder"):
        dicurve.process(tmp_path / "no-capture", tmp_path / "out")


@pytest.fixture(scope="module")
def full_frame():
    s = dicurve.synth(1624, 1224, deformation={"kind": "affine", "u0": 2.3, "v0": -1.1, "ux": 0.004,
                      "uy": 0.0, "vx": 0.0, "vy": 0.006, "cx": 812, "cy": 612}, noise=0.004, supersample=1)
    return s["reference"], s["deformed"]


def test_another_thread_runs_during_a_full_frame_correlation(full_frame):
    ticks, stop = [0], threading.Event()

    def count():
        while not stop.is_set():
            ticks[0] += 1
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    t0 = time.perf_counter()
    f = dicurve.correlate(*full_frame)
    elapsed = time.perf_counter() - t0
    stop.set()
    t.join()
    assert f.valid > 0.9 * f.status.size
    # the counter thread woke up at least once every 20 ms of the correlation
    assert ticks[0] > elapsed / 0.02, (ticks[0], elapsed)


def test_ctrl_c_interrupts_within_a_second(full_frame):
    fired = []

    def interrupt():
        fired.append(time.perf_counter())
        _thread.interrupt_main()

    # one thread: the correlation takes seconds, the interrupt comes 0.2 s into it
    timer = threading.Timer(0.2, interrupt)
    t0 = time.perf_counter()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        dicurve.correlate(*full_frame, threads=1)
    late = time.perf_counter() - fired[0]
    assert late < 1.0, late
    assert time.perf_counter() - t0 < 0.2 + 1.0


def test_ctrl_c_stops_process_before_its_next_frame(capture6, tmp_path):
    out = tmp_path / "out"
    total = dicurve.process(capture6, tmp_path / "whole")["frames"]
    done = []

    def progress(e):
        # Ctrl-C as the first computed frame finishes (on the worker thread, with the GIL)
        if e["stage"] == "frame" and e["state"] == "done" and e["seconds"] > 0.05 and not done:
            done.append(e["index"])
            _thread.interrupt_main()

    with pytest.raises(KeyboardInterrupt):
        dicurve.process(capture6, out, progress=progress, threads=1)
    # the run stops before its next frame and lets go of the folder; a rerun then computes
    # what the interrupted one left
    deadline = time.perf_counter() + 120
    while True:
        try:
            s = dicurve.process(capture6, out)
            break
        except dicurve.DicurveOSError as e:
            assert "is in use by another dicurve run" in str(e), e
            assert time.perf_counter() < deadline, "the interrupted run never let go"
            time.sleep(0.1)
    assert s["failed"] == 0
    assert 1 <= s["recomputed"] < total, (s["recomputed"], total, done)
