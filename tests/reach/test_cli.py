"""`hybridc verify`: exit codes, text and JSON reports, report folders, plots."""

import json

from hybridc.cli import main

from .models import BRAKING_LEADER, braking_car


def write(tmp_path, text, name="m.ha"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def test_safe_text_report(tmp_path, capsys):
    rc = main(["verify", write(tmp_path, braking_car(9.5)), "--quiet"])
    out = capsys.readouterr().out
    assert rc == 0
    assert ": SAFE" in out and "horizon 5 s" in out and "LPs:" in out and "minimum certified 9.5 - x: " in out


def test_json_report_and_folder(tmp_path, capsys):
    model = write(tmp_path, braking_car(9.5))
    rc = main(["verify", model, "--json", "-o", str(tmp_path / "rep"), "--horizon", "4", "--step", "0.1"])
    d = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert d["verdict"] == "SAFE" and d["horizon"] == 4 and d["step"] == 0.1
    assert d["lps"] > 0 and d["locations_visited"] == 1 and d["min_certified_margin"] > 0
    assert json.loads((tmp_path / "rep" / "report.json").read_text())["verdict"] == "SAFE"
    assert "SAFE" in (tmp_path / "rep" / "report.txt").read_text()


def test_unsafe_writes_the_counterexample(tmp_path, capsys):
    model = write(tmp_path, BRAKING_LEADER)
    rc = main(["verify", model, "-o", str(tmp_path / "rep")])
    out = capsys.readouterr().out
    assert rc == 3
    assert "UNSAFE" in out and "replay:" in out
    rep = tmp_path / "rep"
    assert "a_l," in (rep / "counterexample_inputs.csv").read_text()
    assert "x_l," in (rep / "counterexample_initial.csv").read_text()
    assert (rep / "replay.sh").read_text().startswith("#!/bin/sh\nhybridc simulate")


def test_unknown_exit_code_on_time_limit(tmp_path, capsys):
    rc = main(["verify", write(tmp_path, braking_car(9.5)), "--time-limit", "0.0001"])
    assert rc == 4
    assert "UNKNOWN" in capsys.readouterr().out


def test_plot(tmp_path, capsys):
    png = tmp_path / "reach.png"
    assert main(["verify", write(tmp_path, braking_car(9.5)), "--plot", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_backend_emits_the_report():
    from hybridc.api import loads
    from hybridc.backends.base import EmitOptions
    from hybridc.backends.reach import ReachBackend

    art = ReachBackend().emit(loads(braking_car(9.5)), EmitOptions(settings={"horizon": "4"}))
    assert "report.txt" in art.files and '"verdict": "SAFE"' in art.files["report.json"]


def test_synthesize_finds_the_smallest_safe_obstacle_distance(tmp_path, capsys):
    """The car stops after 9 m: the smallest safe x_obs is just above 9."""
    model = write(tmp_path, braking_car(9.5))
    rc = main(["synthesize", model, "--param", "x_obs", "--range", "8:10", "--tol", "0.05", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert 9.0 < d["smallest"] <= 9.05 + 1e-9
    assert all(p["verdict"] != "SAFE" for p in d["probes"] if p["value"] <= 9.0)
