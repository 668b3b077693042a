"""The GIL is released while computing, and Ctrl-C stops a long solve promptly, writing
nothing."""

import _thread
import threading
import time

import numpy as np
import pytest

import pamip
from conftest import atlas, noise, write_obj, write_png

POS, UV, IX = atlas()
# A solve that runs for several seconds (8.6 s here, uninterrupted): the constrained
# trilinear method at 1024^2 on noise, to a tolerance it needs its whole iteration cap for.
LONG = dict(method="pam-trilinear-constrained", tolerance=1e-15)
TEX = noise((1024, 1024, 3), np.uint8)


def interrupt_after(seconds):
    t = threading.Timer(seconds, _thread.interrupt_main)
    t.start()
    return t


def test_ctrl_c_stops_a_long_solve():
    start = time.monotonic()
    timer = interrupt_after(0.5)
    with pytest.raises(KeyboardInterrupt):
        pamip.mip_chain(POS, UV, TEX, indices=IX, **LONG)
    elapsed = time.monotonic() - start
    timer.join()
    # The solve alone takes far longer (the next test bounds it from below).
    assert elapsed < 2.0, f"the interrupt took {elapsed - 0.5:.2f} s to stop the solve"


def test_the_long_solve_is_long_and_the_gil_is_free():
    """A second Python thread keeps running while a solve runs (and the solve takes more
    than a few seconds, so the interrupt above did stop it)."""
    counter = [0]
    stop = threading.Event()

    def count():
        while not stop.is_set():
            counter[0] += 1

    t = threading.Thread(target=count)
    t.start()
    try:
        start = time.monotonic()
        timer = interrupt_after(3.0)
        try:
            with pytest.raises(KeyboardInterrupt):
                pamip.mip_chain(POS, UV, TEX, indices=IX, **LONG)
        finally:
            timer.cancel()
        during = counter[0]
        elapsed = time.monotonic() - start
    finally:
        stop.set()
        t.join()
    assert elapsed >= 2.9, "the solve ended before the interrupt: it is not long enough for this test"
    # Pure-Python increments run at millions per second; with the GIL held they would not run.
    assert during > 100_000 * elapsed, f"{during} increments in {elapsed:.1f} s"


def test_ctrl_c_during_generate_writes_nothing(tmp_path):
    write_png(tmp_path / "t.png", TEX)
    write_obj(tmp_path / "m.obj", POS, UV, IX, "t.png")
    out = tmp_path / "out"
    timer = interrupt_after(0.5)
    start = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        pamip.generate(tmp_path / "m.obj", out=out, methods=["box", LONG["method"]],
                       tolerance=LONG["tolerance"])
    timer.join()
    assert time.monotonic() - start < 2.0
    assert not out.exists() or not any(out.iterdir()), "an interrupted run left files"


def test_concurrent_calls_from_threads_agree():
    tex = noise((64, 64, 3), np.uint8)
    want = pamip.mip_chain(POS, UV, tex, indices=IX, method="pam-bilinear")
    results = [None] * 4

    def work(k):
        results[k] = pamip.mip_chain(POS, UV, tex, indices=IX, method="pam-bilinear")

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for r in results:
        assert all(np.array_equal(a, b) for a, b in zip(want, r))
