"""`phasma.run`: the summary of a run, its errors, Ctrl-C."""

import _thread
import json
import threading

import pytest

import phasma


def test_run_returns_the_summary_it_wrote(tmp_path):
    s = phasma.run("sod", out=tmp_path, set={"time.t_end": 0.05, "setup.nx_left": 64,
                                              "output.movie": False})
    assert s == json.loads((tmp_path / "summary.json").read_text())
    assert s["ending"] == "finished" and s["steps"] > 0
    assert abs(s["time"] - 0.05) < 1e-12
    # The Sod tube against its exact solution, as the CLI reports it.
    assert s["against_analytic"]["L1_density"] < 0.02
    assert abs(s["conservation"]["mass_change_over_initial"]) < 1e-14


def test_scenes_lists_the_built_in_scenes():
    names = phasma.scenes()
    assert {"sod", "sedov", "planet-disc", "polytrope"} <= set(names)


@pytest.mark.parametrize(
    "kwargs, error, words",
    [
        (dict(scene="no-such-scene"), ValueError, "no-such-scene"),
        (dict(scene="sod", set={"time.t_ending": 1.0}), ValueError, "t_ending"),
        (dict(scene="sod", set={"time.t_end": -1.0}), ValueError, "t_end"),
        (dict(scene="sod", set={"time.t_end": object()}), TypeError, "object"),
        (dict(scene="missing.toml"), FileNotFoundError, "missing.toml"),
        (dict(restart="missing_00001.h5"), FileNotFoundError, "missing_00001.h5"),
        (dict(), ValueError, "give a scene"),
    ],
)
def test_bad_requests_raise_with_the_cli_message(tmp_path, kwargs, error, words):
    with pytest.raises(error, match=words):
        phasma.run(out=tmp_path, **kwargs)


def test_values_of_every_type_reach_the_scene(tmp_path):
    s = phasma.run("sod", out=tmp_path, set={
        "time.t_end": 0.01, "setup.nx_left": 32, "shock.switch": False,
        "hydro.kernel": "cubic", "output.movie": False, "output.render_every": 0.0})
    text = (tmp_path / "sod.toml").read_text()
    assert 'kernel = "cubic"' in text and "switch = false" in text and "nx_left = 32" in text
    assert s["particles"] > 0


def test_ctrl_c_stops_after_a_final_snapshot(tmp_path):
    # A run of many seconds, interrupted after half a second.
    timer = threading.Timer(0.5, _thread.interrupt_main)
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        phasma.run("sod", out=tmp_path, set={"setup.nx_left": 2000, "time.t_end": 10.0,
                                              "output.movie": False})
    timer.cancel()
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["ending"] == "interrupted"
    assert summary["time"] < 10.0
    assert list(tmp_path.glob("sod_*.h5"))
